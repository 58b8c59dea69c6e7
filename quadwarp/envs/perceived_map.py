"""The map a real robot would see: simulated LiDAR -> rolling occupancy map -> terrain compressor, per env world.

``PerceivedMap`` replaces the ground-truth ``MultiLayerMap`` in ``LocomotionEnv`` when ``env.map.source`` is
"compressor". Per policy step (``update``):

1. the world's pose: crop pose (x, y, yaw) and reference height ``z_ref = base z + z_offset`` (-1.3 m, as in the
   compressor's dataset);
2. the world-aligned voxel map of every world is re-centred on its current position (contents shifted by whole
   voxels, what leaves the window is forgotten); worlds in ``reset_mask`` are emptied instead;
3. every ``lidar_every`` policy steps (10 Hz LiDAR at a 50 Hz policy: every 5th step) one LiDAR frame of every world
   is cast, jittered (pose error) and accumulated; worlds in ``reset_mask`` get a frame at once, whatever the
   phase, so a fresh episode never starts on an empty map;
4. the occupancy grid is cropped at the current pose and the compressor predicts the 3 layers relative to
   ``z_ref`` through ``perception.inference.FastCompressor`` (BatchNorm folded, channels_last, bf16 on CUDA by
   default, and on CUDA a CUDA graph reading the crop buffer in place); ``update`` returns them in world z
   (N, layers, nx, ny), like ``MultiLayerMap``, so the env's latency buffer and ``observations.height_map``
   (relative to the base) apply as for the ground truth.

The voxel map is read at the policy rate at the current pose (as an onboard mapping module does with odometry);
only the LiDAR part runs at its own rate. The step counter is global (LiDAR phase is not tied to episodes).
"""

from __future__ import annotations

import math
import os

import numpy as np
import torch
import warp as wp

from ..kernels.layers import MapSpec
from ..kernels.scene_buffers import DeviceScene
from ..perception.inference import PRECISIONS
from ..perception.lidar import Lidar, LidarSpec
from ..perception.occupancy import OccupancyMapper, OccupancySpec, map_origin_kernel, pose_jitter_kernel
from .observations import quat_yaw

SOURCES = ("ground_truth", "compressor")


@wp.kernel
def shift_grid_kernel(
    src: wp.array4d(dtype=wp.uint8),
    old_origin: wp.array(dtype=wp.vec3),
    new_origin: wp.array(dtype=wp.vec3),
    reset: wp.array(dtype=wp.uint8),
    voxel: float,
    dz: float,
    dst: wp.array4d(dtype=wp.uint8),
):
    b, ix, iy, iz = wp.tid()
    if reset[b] != wp.uint8(0):
        dst[b, ix, iy, iz] = wp.uint8(0)
        return
    d = new_origin[b] - old_origin[b]
    jx = ix + int(wp.round(d[0] / voxel))
    jy = iy + int(wp.round(d[1] / voxel))
    jz = iz + int(wp.round(d[2] / dz))
    v = wp.uint8(0)
    if jx >= 0 and jy >= 0 and jz >= 0 and jx < src.shape[1] and jy < src.shape[2] and jz < src.shape[3]:
        v = src[b, jx, jy, jz]
    dst[b, ix, iy, iz] = v


def check_map_config(map_cfg, prefix: str = "env.map") -> None:
    """Raise ValueError (naming the config key) when ``map_cfg.source`` is unknown or "compressor" lacks a usable
    checkpoint."""
    if map_cfg.source not in SOURCES:
        raise ValueError(f"{prefix}.source: expected one of {SOURCES}, got {map_cfg.source!r}")
    if map_cfg.source != "compressor":
        return
    if map_cfg.compressor_precision not in PRECISIONS:
        raise ValueError(f"{prefix}.compressor_precision: expected one of {PRECISIONS}, "
                         f"got {map_cfg.compressor_precision!r}")
    if map_cfg.compressor_pad_channels < 0:
        raise ValueError(f"{prefix}.compressor_pad_channels: expected >= 0, got {map_cfg.compressor_pad_channels}")
    ckpt = map_cfg.compressor_checkpoint
    if not ckpt:
        raise ValueError(f"{prefix}.source is 'compressor' but {prefix}.compressor_checkpoint is not set "
                         f"(pass e.g. {prefix}.compressor_checkpoint=runs/compressor/<time>/best.pt)")
    if not os.path.isfile(ckpt):
        raise ValueError(f"{prefix}.compressor_checkpoint: no such file {str(ckpt)!r}")


def lidar_every_steps(rate_hz: float, step_dt: float) -> int:
    """Policy steps between LiDAR frames: round(1 / (rate * dt)), at least 1."""
    if not rate_hz > 0:
        raise ValueError(f"lidar rate must be > 0 Hz, got {rate_hz}")
    return max(1, int(round(1.0 / (rate_hz * step_dt))))


class PerceivedMap:
    """LiDAR, rolling occupancy maps and the terrain compressor for ``num_envs`` robots on one scene; owns its
    buffers (world-z output ``out`` (N, layers, nx, ny) torch float32)."""

    def __init__(self, scene: DeviceScene, num_envs: int, checkpoint: str | os.PathLike, map_spec: MapSpec,
                 step_dt: float, lidar_rate_hz: float = 10.0, lidar: LidarSpec | None = None,
                 occupancy: OccupancySpec | None = None, seed: int = 0, key: str = "env.map",
                 precision: str = "auto", cuda_graph: bool = True, pad_channels: int = 0, compile: bool = False):
        from ..perception.compressor import load_compressor
        from ..perception.inference import FastCompressor

        occ = occupancy or OccupancySpec()
        if (map_spec.nx, map_spec.ny) != (occ.nx, occ.ny) or not math.isclose(map_spec.resolution, occ.resolution,
                                                                                rel_tol=1e-6):
            raise ValueError(
                f"{key}.source 'compressor' needs the policy map to match the occupancy crop: "
                f"{occ.nx} x {occ.ny} cells at {occ.resolution} m (size ({occ.nx * occ.resolution:g}, "
                f"{occ.ny * occ.resolution:g})), got {map_spec.nx} x {map_spec.ny} at {map_spec.resolution} m "
                f"({key}.size={tuple(map_spec.size)}, {key}.resolution={map_spec.resolution})")
        self.num_envs = n = num_envs
        self.spec = occ
        self.device = scene.device
        self.torch_device = torch.device(wp.device_to_torch(scene.device))
        self.lidar_every = lidar_every_steps(lidar_rate_hz, step_dt)
        """Policy steps between LiDAR frames."""
        self.model = load_compressor(checkpoint, str(self.torch_device))
        """The compressor as trained (eval mode, frozen); ``update`` runs ``compressor``, its fast copy."""
        for p in self.model.parameters():
            p.requires_grad_(False)
        bins, layers = self.model.bins, self.model.layers
        if bins != occ.bins or layers != map_spec.layers:
            raise ValueError(f"{key}.compressor_checkpoint: model maps {bins} bins to {layers} layers, the env needs "
                             f"{occ.bins} bins to {map_spec.layers} layers ({key}.layers)")
        self.seed = int(seed)
        self.steps = 0
        """Policy steps taken (``update`` with advance=True)."""
        self.frames = 0
        """LiDAR frames cast (all worlds at once)."""
        self.lidar = Lidar(scene, n, lidar)
        self.mapper = OccupancyMapper(n, occ, scene.device)
        dev, tdev = scene.device, self.torch_device
        self._grid_b = wp.zeros_like(self.mapper.grid)
        self._new_origin = wp.zeros(n, dtype=wp.vec3, device=dev)
        self._reset = wp.zeros(n, dtype=wp.uint8, device=dev)
        self._reset_t = wp.to_torch(self._reset)
        self._base7_t = torch.zeros(n, 7, dtype=torch.float32, device=tdev)
        self._base7 = wp.from_torch(self._base7_t, dtype=wp.transform)
        self._poses_t = wp.to_torch(self.mapper.poses)
        self._z_ref_t = wp.to_torch(self.mapper.z_ref)
        self._pivots_t = wp.to_torch(self.mapper.pivots)
        self._valid_t = wp.to_torch(self.lidar.valid)
        self.occupancy = wp.to_torch(self.mapper.out)
        """The last cropped occupancy grids (a view). Shape: (N, bins, nx, ny) uint8."""
        self.out = torch.zeros(n, layers, occ.nx, occ.ny, dtype=torch.float32, device=tdev)
        """The last predicted layers, world z [m]. Shape: (N, layers, nx, ny)."""
        self.compressor = FastCompressor(self.model, tdev, precision, pad_channels=pad_channels, compile=compile)
        """The inference path (``precision`` "auto": bf16 on CUDA, fp32 on CPU)."""
        if cuda_graph:
            self.compressor.capture(self.occupancy)  # the crop writes this buffer in place: no copy per step
        self._sigma = wp.vec4(occ.jitter_xy_m, occ.jitter_xy_m, occ.jitter_z_m, occ.jitter_yaw_rad)
        self._initialised = False

    @classmethod
    def from_config(cls, map_cfg, scene: DeviceScene, num_envs: int, step_dt: float, seed: int = 0,
                    key: str = "env.map") -> PerceivedMap:
        """A ``PerceivedMap`` from a ``MapConfig`` (checked with ``check_map_config``)."""
        check_map_config(map_cfg, key)
        spec = MapSpec(tuple(map_cfg.size), map_cfg.resolution, map_cfg.layers)
        return cls(scene, num_envs, map_cfg.compressor_checkpoint, spec, step_dt, map_cfg.lidar_rate_hz,
                   LidarSpec(points_per_frame=int(map_cfg.lidar_points_per_frame)), seed=seed, key=key,
                   precision=map_cfg.compressor_precision, cuda_graph=map_cfg.compressor_cuda_graph,
                   pad_channels=map_cfg.compressor_pad_channels, compile=map_cfg.compressor_compile)

    @torch.no_grad()
    def update(self, base_pos: torch.Tensor, base_quat: torch.Tensor, reset_mask: torch.Tensor | None = None,
               advance: bool = True) -> torch.Tensor:
        """Re-centre, scan (every ``lidar_every`` steps, and at once for worlds in ``reset_mask``), crop and compress.

        base_pos (N, 3) [m] and base_quat (N, 4) (x, y, z, w): world-frame base poses. reset_mask (N,) bool: worlds
        whose map is emptied first (new episodes); the first call treats every world as reset. advance: count this
        call as a policy step (False for the reset-only refresh of ``LocomotionEnv._reset``). Returns ``out``.
        """
        s, n = self.spec, self.num_envs
        if not self._initialised:
            reset_mask = torch.ones(n, dtype=torch.bool, device=self.torch_device)
            self._initialised = True
        any_reset = reset_mask is not None and bool(reset_mask.any())
        if any_reset:
            self._reset_t.copy_(reset_mask.to(torch.uint8))
        else:
            self._reset_t.zero_()
        if advance:
            self.steps += 1
        scan_all = advance and self.steps % self.lidar_every == 0

        # crop pose and reference height
        self._poses_t[:, :2].copy_(base_pos[:, :2])
        self._poses_t[:, 2].copy_(quat_yaw(base_quat))
        torch.add(base_pos[:, 2], s.z_offset, out=self._z_ref_t)
        self._pivots_t.copy_(base_pos)

        # re-centre the rolling maps (reset worlds: emptied)
        m = self.mapper
        wp.launch(map_origin_kernel, dim=n, device=self.device,
                  inputs=[m.poses, m.z_ref, float(s.map_voxel), float(s.bin_height), (s.map_cells - 1) // 2],
                  outputs=[self._new_origin])
        wp.launch(shift_grid_kernel, dim=m.grid.shape, device=self.device,
                  inputs=[m.grid, m.origin, self._new_origin, self._reset, float(s.map_voxel), float(s.bin_height)],
                  outputs=[self._grid_b])
        m.grid, self._grid_b = self._grid_b, m.grid
        wp.copy(m.origin, self._new_origin)

        # LiDAR frame: all worlds on the LiDAR's beat, reset worlds at once
        if scan_all or any_reset:
            self._base7_t[:, :3].copy_(base_pos)
            self._base7_t[:, 3:].copy_(base_quat)
            seed = self.seed * 1_000_003 + self.frames
            points, valid = self.lidar.scan(self._base7, self.frames, seed=seed)
            if not scan_all:
                self._valid_t.mul_(self._reset_t[:, None])
            wp.launch(pose_jitter_kernel, dim=n, device=self.device,
                      inputs=[(seed * 131 + 7) & 0x7FFFFFFF, self._sigma], outputs=[m.jitter])
            m.voxelize(points, valid, m.pivots, m.jitter)
            self.frames += 1

        # crop at the current pose and compress
        m.crop()
        pred = self.compressor(self.occupancy)
        torch.add(pred, self._z_ref_t[:, None, None, None], out=self.out)
        return self.out

    def occupied_voxels(self) -> np.ndarray:
        """Occupied voxels of each world's rolling map (for tests and diagnostics). Shape: (N,) int64."""
        return self.mapper.grid.numpy().reshape(self.num_envs, -1).sum(axis=1, dtype=np.int64)
