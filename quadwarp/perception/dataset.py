"""Compressor dataset: (occupancy, ground-truth 3-layer map, visibility) pairs from robots walking every terrain kind.

Per terrain (kind cycling through all kinds, navigation included; difficulty uniform in [0, 1]) a batch of
robots walks ``frames`` LiDAR frames (10 Hz) ending at random poses near the spawns; each frame is scanned,
jittered and accumulated into the robot's voxel map, and the occupancy grid is cropped at the last pose.
The robot's base rides ``base_height`` above the solid top under it (boxes included). Train and test use
disjoint terrain seeds. On disk (``DIR``):

* ``manifest.json``: spec, shapes, per-split sample counts, terrain seeds and shard files.
* ``{split}_{k:05d}.npz``: ``occupancy`` (N, 100, 20, 10) uint8, ``maps`` (N, 3, 20, 10) float32 heights
  relative to z_ref [m], ``visible`` (N, 20, 10) uint8 (1 where the sensor hit any bin of the column),
  ``poses`` (N, 3) (x, y, yaw), ``z_ref`` (N,) [m], ``terrain_seed`` (N,) int64, ``kind`` (N,) int8.

Shards are written atomically and skipped when already complete, so an interrupted run resumes.
"""

from __future__ import annotations

import json
import os
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from ..fileio import atomic_write
from .lidar import LidarSpec
from .occupancy import OccupancySpec

SPLITS = ("train", "test")
KINDS = ("flat", "rough", "slope", "stairs_up", "stairs_down", "gap", "enclosure", "boxes_climb", "boxes_crawl",
         "navigation")


class DatasetError(ValueError):
    """A dataset directory is malformed; the message names the file and the problem."""


@dataclass
class DatasetConfig:
    """How many pairs to make, and how."""

    out: str = "data/compressor"
    """Output directory."""
    samples: int = 4096
    """Total number of pairs (train + test)."""
    test_fraction: float = 0.2
    """Fraction of terrains (and so of pairs) held out for test."""
    robots_per_terrain: int = 32
    """Robots scanned together on one terrain."""
    terrains_per_shard: int = 8
    """Terrains per shard file."""
    frames: int = 20
    """LiDAR frames accumulated per pair (10 Hz)."""
    max_speed_mps: float = 0.8
    """Largest forward walking speed [m/s]."""
    max_yaw_rate: float = 0.6
    """Largest turning rate [rad/s]."""
    base_height: float = 0.32
    """Base height above the solid under it [m]."""
    device: str = "cpu"
    """Warp device."""
    seed: int = 0
    """Seed of terrains, trajectories and noise."""
    lidar: LidarSpec = field(default_factory=LidarSpec)
    """LiDAR pattern and mounting."""
    occupancy: OccupancySpec = field(default_factory=OccupancySpec)
    """Input grid, voxel map and pose jitter."""


def terrain_plan(cfg: DatasetConfig) -> dict[str, list[int]]:
    """Terrain seeds of each split (disjoint ranges)."""
    n_terrains = max(2, -(-cfg.samples // cfg.robots_per_terrain))
    n_test = min(max(1, round(n_terrains * cfg.test_fraction)), n_terrains - 1)
    base = cfg.seed * 10_000_000
    return {"train": [base + t for t in range(n_terrains - n_test)],
            "test": [base + 5_000_000 + t for t in range(n_test)]}


def _kind_of(seed: int) -> int:
    return seed % len(KINDS)


def _trajectories(rng: np.random.Generator, scene, n: int, cfg: DatasetConfig) -> np.ndarray:
    """Poses (n, frames, 3) (x, y, yaw), ending near the scene's spawns and inside its height field."""
    spawns = scene.spawns[:, :2] if len(scene.spawns) else np.zeros((1, 2), np.float32)
    x0, y0, x1, y1 = scene.heightfield.extent
    spread = 2.0 if scene.meta.get("kind", "") != "navigation" and len(scene.spawns) <= 1 else 1.0
    end = spawns[rng.integers(0, len(spawns), n)] + rng.uniform(-spread, spread, (n, 2))
    yaw = rng.uniform(-np.pi, np.pi, n)
    v = rng.uniform(0.0, cfg.max_speed_mps, n)
    w = rng.uniform(-cfg.max_yaw_rate, cfg.max_yaw_rate, n)
    dt = 1.0 / cfg.lidar.rate_hz
    poses = np.zeros((n, cfg.frames, 3))
    poses[:, -1] = np.c_[end, yaw]
    for f in range(cfg.frames - 2, -1, -1):  # walk back from the final pose
        nxt = poses[:, f + 1]
        yaw_f = nxt[:, 2] - w * dt
        poses[:, f] = np.c_[nxt[:, 0] - v * dt * np.cos(yaw_f), nxt[:, 1] - v * dt * np.sin(yaw_f), yaw_f]
    m = 1.2
    poses[..., 0] = np.clip(poses[..., 0], x0 + m, x1 - m)
    poses[..., 1] = np.clip(poses[..., 1], y0 + m, y1 - m)
    return poses.astype(np.float32)


def generate_terrain_samples(terrain_seed: int, cfg: DatasetConfig, mapper=None) -> dict[str, np.ndarray]:
    """The pairs of one terrain: arrays as stored in a shard, ``robots_per_terrain`` rows each."""
    import warp as wp

    from ..kernels.layers import MapSpec, MultiLayerMap
    from ..kernels.raycast import ColumnCaster, as_vec_array
    from ..kernels.scene_buffers import DeviceScene
    from ..terrain.registry import generate
    from .lidar import Lidar, yaw_poses
    from .occupancy import OccupancyMapper

    rng = np.random.default_rng(terrain_seed)
    kind = _kind_of(terrain_seed)
    scene = generate(KINDS[kind], float(rng.uniform(0.0, 1.0)), terrain_seed)
    dev, n, nf, os_ = cfg.device, cfg.robots_per_terrain, cfg.frames, cfg.occupancy
    ds = DeviceScene.from_scene(scene, dev)
    poses = _trajectories(rng, scene, n, cfg)
    cols = ColumnCaster(ds, n * nf, max_hits=1)
    top, _ = cols(as_vec_array(poses[..., :2].reshape(-1, 2), wp.vec2, dev))
    base_z = top.numpy()[:, 0].reshape(n, nf) + cfg.base_height
    final = poses[:, -1]
    z_ref = (base_z[:, -1] + os_.z_offset).astype(np.float32)
    mapper = mapper if mapper is not None else OccupancyMapper(n, os_, dev)
    mapper.reset(final, z_ref)
    lidar = Lidar(ds, n, cfg.lidar)
    frame0 = int(rng.integers(0, 1 << 20))
    for f in range(nf):
        xyz = np.c_[poses[:, f, :2], base_z[:, f]]
        pts, valid = lidar.scan(yaw_poses(xyz, poses[:, f, 2]), frame0 + f, seed=terrain_seed)
        mapper.integrate(pts, valid, xyz, seed=terrain_seed * 131 + f)
    occ = mapper.crop().numpy().copy()
    mlm = MultiLayerMap(ds, n, MapSpec(size=(os_.nx * os_.resolution, os_.ny * os_.resolution),
                                       resolution=os_.resolution, layers=3))
    maps = mlm(as_vec_array(final, wp.vec3, dev)).numpy() - z_ref[:, None, None, None]
    return {"occupancy": occ, "maps": maps.astype(np.float32), "visible": occ.any(axis=1).astype(np.uint8),
            "poses": final, "z_ref": z_ref, "terrain_seed": np.full(n, terrain_seed, np.int64),
            "kind": np.full(n, kind, np.int8)}


def _shards(seeds: list[int], per: int) -> list[list[int]]:
    return [seeds[i:i + per] for i in range(0, len(seeds), per)]


def _shard_ok(path: Path, rows: int, cfg: DatasetConfig) -> bool:
    try:
        with np.load(path) as z:
            return z["occupancy"].shape == (rows,) + cfg.occupancy.input_shape and z["maps"].shape[0] == rows
    except Exception:
        return False


def _save_npz_atomic(path: Path, arrays: dict[str, np.ndarray]) -> None:
    with atomic_write(path) as f:
        np.savez_compressed(f, **arrays)


def write_json_atomic(path: Path, doc: dict) -> None:
    """Write ``doc`` as JSON to ``path`` atomically."""
    with atomic_write(path, "w") as f:
        json.dump(doc, f, indent=1)


def build_dataset(cfg: DatasetConfig, log=print) -> dict:
    """Write (or finish) the dataset in ``cfg.out``; returns the manifest."""
    from .occupancy import OccupancyMapper

    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    plan = terrain_plan(cfg)
    mapper = OccupancyMapper(cfg.robots_per_terrain, cfg.occupancy, cfg.device)
    manifest = {"format": "quadwarp-compressor-dataset/1", "spec": asdict(cfg), "kinds": list(KINDS),
                "shapes": {"occupancy": list(cfg.occupancy.input_shape), "maps": [3, cfg.occupancy.nx, cfg.occupancy.ny],
                           "visible": [cfg.occupancy.nx, cfg.occupancy.ny]},
                "z_ref": f"base_z + {cfg.occupancy.z_offset} m", "splits": {}}
    total = sum(len(s) for s in plan.values())
    done, t0 = 0, time.time()
    for split in SPLITS:
        shards = []
        for k, seeds in enumerate(_shards(plan[split], cfg.terrains_per_shard)):
            path = out / f"{split}_{k:05d}.npz"
            rows = len(seeds) * cfg.robots_per_terrain
            if _shard_ok(path, rows, cfg):
                log(f"{path.name}: complete, skipped")
            else:
                parts = [generate_terrain_samples(s, cfg, mapper) for s in seeds]
                _save_npz_atomic(path, {key: np.concatenate([p[key] for p in parts]) for key in parts[0]})
                log(f"{path.name}: {rows} pairs ({done + len(seeds)}/{total} terrains, {time.time() - t0:.1f} s)")
            done += len(seeds)
            shards.append({"file": path.name, "count": rows})
        manifest["splits"][split] = {"count": sum(s["count"] for s in shards), "terrain_seeds": plan[split],
                                     "shards": shards}
    write_json_atomic(out / "manifest.json", manifest)
    return manifest


def validation_rows(data_dir: str | os.PathLike, rows: int, fraction: float) -> int:
    """How many trailing rows of the train split (``rows`` of them) to hold out for validation: ``fraction`` of its
    terrains, whole terrains (rows are grouped by terrain, ``robots_per_terrain`` each, and terrain kinds cycle, so
    the tail holds every kind), at least one and leaving at least one to train on; 0 if ``fraction`` is 0 or there
    are fewer than two terrains."""
    if not 0.0 <= fraction < 1.0:
        raise ValueError(f"validation fraction must be in [0, 1), got {fraction}")
    per = int(json.loads((Path(data_dir) / "manifest.json").read_text())["spec"]["robots_per_terrain"])
    terrains = rows // per
    if fraction == 0.0 or terrains < 2:
        return 0
    return min(max(1, round(terrains * fraction)), terrains - 1) * per


def load_split(data_dir: str | os.PathLike, split: str) -> dict[str, np.ndarray]:
    """Arrays (occupancy, maps, visible) of one split, checked against the manifest; raises DatasetError."""
    root = Path(data_dir)
    if not root.is_dir():
        raise DatasetError(f"dataset directory {str(root)!r} does not exist")
    mpath = root / "manifest.json"
    if not mpath.is_file():
        raise DatasetError(f"{mpath}: no manifest.json (not a dataset directory, or generation did not finish)")
    try:
        manifest = json.loads(mpath.read_text())
        info = manifest["splits"][split]
        shapes = {k: tuple(v) for k, v in manifest["shapes"].items()}
    except (json.JSONDecodeError, KeyError, TypeError) as err:
        raise DatasetError(f"{mpath}: malformed manifest ({err!r}; split {split!r})") from None
    parts: dict[str, list[np.ndarray]] = {"occupancy": [], "maps": [], "visible": []}
    for shard in info["shards"]:
        path = root / shard["file"]
        if not path.is_file():
            raise DatasetError(f"{path}: shard listed in the manifest is missing")
        try:
            with np.load(path) as z:
                arrays = {k: z[k] for k in parts}
        except KeyError as err:
            raise DatasetError(f"{path}: shard lacks array {err}") from None
        except Exception as err:
            raise DatasetError(f"{path}: unreadable shard ({err})") from None
        for k, a in arrays.items():
            want = (shard["count"],) + shapes[k]
            if a.shape != want:
                raise DatasetError(f"{path}: {k} has shape {a.shape}, manifest says {want}")
            parts[k].append(a)
    if not parts["occupancy"]:
        raise DatasetError(f"{mpath}: split {split!r} has no shards")
    return {k: np.concatenate(v) for k, v in parts.items()}
