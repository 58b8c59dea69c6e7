"""Perception: simulated LiDAR, occupancy mapping, augmentation and the terrain compressor (paper III-B).

Flow: ``Lidar`` (rays of a MID360-like pattern, cast on a scene) -> ``OccupancyMapper`` (world-aligned voxel
map around each robot, pose jitter, crop to the robot-centred heading-aligned input grid) -> ``augment``
(random clearing, Gaussian and impulsive noise) -> ``TerrainCompressor`` (UNet-like, occupancy -> 3 layers),
run for inference by ``inference.FastCompressor``. Torch is imported only by ``augment``, ``compressor`` and
``inference``.
"""

from .lidar import Lidar, LidarSpec
from .occupancy import OccupancyMapper, OccupancySpec

__all__ = ["Lidar", "LidarSpec", "OccupancyMapper", "OccupancySpec"]
