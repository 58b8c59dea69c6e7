"""``quadwarp demo``: robots cross a generated navigation terrain, seeing it through our kernels.

The shipped terrain compressor (``checkpoints/compressor/``) turns each robot's simulated LiDAR occupancy grid
into the 3-layer map a real robot would see; the recording holds grids, predictions and ground truth.
Until a navigation policy is shipped, the robots are driven by a greedy danger-aware walker: each step it
scores a fan of candidate headings with the danger kernel (eq. 6-7) at a look-ahead pose and walks the
safest heading that still makes progress to the goal, at ground height read from the 3-layer map. Each step
also computes every robot's 3-layer policy map and nearest obstacles (KD-tree), as the policies will see them.
Writes ``scene.json``, ``recording.npz`` and ``summary.json`` (all atomically) to the output folder.

Then the shipped walking policy (``checkpoints/walk/``, PPO on the GPU) walks in Newton physics on its training
curriculum (rough ground, slopes, stairs), tracking random velocity commands: ``walk/recording.npz`` beside a
``walk/scene.json``, and its tracking error and fall rate in the summary.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .fileio import write_bytes_atomic


@dataclass
class DemoConfig:
    """Options of the demo."""

    robots: int = 8
    """Number of robots, each with its own start and point goal."""
    steps: int = 1000
    """Control steps at 50 Hz."""
    seed: int = 0
    """Terrain seed."""
    difficulty: float = 0.5
    """Navigation terrain difficulty in [0, 1]."""
    speed: float = 1.0
    """Walking speed of the scripted walker [m/s]."""
    device: str = "cpu"
    """Warp device."""
    out: str = "runs/demo"
    """Output folder."""
    compressor: str | None = "auto"
    """Terrain-compressor checkpoint; "auto" takes the shipped one if present, None turns it off."""
    walk_robots: int = 4
    """Robots of the walking-policy part."""
    walk_steps: int = 500
    """Policy steps (50 Hz) of the walking-policy part; 0 skips it (as does a missing checkpoint)."""


SHIPPED_COMPRESSOR = Path(__file__).resolve().parents[1] / "checkpoints" / "compressor" / "compressor_w32.pt"
SHIPPED_WALK = Path(__file__).resolve().parents[1] / "checkpoints" / "walk" / "policy.pt"
WALK_TERRAIN = ("env.terrain.rows=3", "env.terrain.cols_per_kind=1", "env.curriculum.max_init_level=2")
"""The walking part's terrain: 3 difficulty rows of each training kind (a small height field for the CPU)."""
BASE_ABOVE_GROUND_M = 0.32
HEADINGS = np.deg2rad(np.linspace(-75.0, 75.0, 11)).astype(np.float32)
LOOKAHEAD_M = 0.4
GOAL_RADIUS_M = 0.5
DT = 0.02


def run_demo(cfg: DemoConfig, log=print) -> dict:
    """Run the demo; returns the summary it writes."""
    import warp as wp

    from .kernels.danger import DangerField
    from .kernels.kdtree import KNNQuery, scene_forest
    from .kernels.layers import MultiLayerMap
    from .kernels.scene_buffers import DeviceScene
    from .recording import Recording, save_recording
    from .terrain.navigation import navigation
    from .terrain.obstacles import obstacle_info
    from .terrain.scene import save_scene, yaw_to_quat

    if cfg.robots < 1 or cfg.steps < 1:
        raise ValueError("demo: robots and steps must be >= 1")
    out = Path(cfg.out)
    t_start = time.perf_counter()
    log(f"[demo] generating navigation terrain (difficulty {cfg.difficulty}, seed {cfg.seed})")
    scene = navigation(cfg.difficulty, cfg.seed)
    save_scene(scene, out / "scene.json")
    pairs = np.arange(cfg.robots) % len(scene.spawns)
    pos = scene.spawns[pairs, :2].astype(np.float32).copy()
    goal = scene.goals[pairs, :2].astype(np.float32)
    robot_section = np.array([_section_of(scene.sections, p) for p in pos], np.int32)

    dev = cfg.device
    log(f"[demo] uploading {len(scene.boxes)} boxes and a {scene.heightfield.shape[0]} x "
        f"{scene.heightfield.shape[1]} height field to {dev}; compiling Warp kernels (cached after the first run)")
    ds = DeviceScene.from_scene(scene, dev)
    b, k = cfg.robots, len(HEADINGS)
    maps = MultiLayerMap(ds, b)
    danger = DangerField(ds, b * k)
    forest = scene_forest(scene, dev)
    knn = KNNQuery(forest, b, 8, device=dev, info_table=obstacle_info(scene.boxes))
    compressor = SHIPPED_COMPRESSOR if cfg.compressor == "auto" else cfg.compressor
    perceived = None
    if compressor is not None and Path(compressor).is_file():
        import torch

        from .envs.perceived_map import PerceivedMap

        log(f"[demo] terrain compressor {compressor}: LiDAR -> occupancy -> 3-layer maps")
        perceived = PerceivedMap(ds, 1, compressor, maps.spec, DT)  # robot 0, the one the recording shows
        occ_spec = perceived.spec
    elif cfg.compressor not in (None, "auto"):
        raise FileNotFoundError(compressor)
    pose_buf = wp.zeros(b, dtype=wp.vec3, device=dev)
    cand_buf = wp.zeros(b * k, dtype=wp.vec3, device=dev)
    zref_buf = wp.zeros(b * k, dtype=wp.float32, device=dev)
    speed_buf = wp.full(b * k, cfg.speed, dtype=wp.float32, device=dev)
    xy_buf = wp.zeros(b, dtype=wp.vec2, device=dev)
    tree_buf = wp.array(robot_section, dtype=wp.int32, device=dev)

    traj = np.zeros((cfg.steps, b, 4), np.float32)  # x, y, z, yaw
    map0 = np.zeros((cfg.steps, 3, maps.spec.nx, maps.spec.ny), np.float32)
    occ0 = pred0 = occ_z = None
    if perceived is not None:
        occ0 = np.zeros((cfg.steps, occ_spec.bins, occ_spec.nx, occ_spec.ny), np.uint8)
        pred0 = np.zeros_like(map0)
        occ_z = np.zeros(cfg.steps, np.float32)
    p_danger = np.zeros((cfg.steps, b), np.float32)
    neighbours = np.zeros((cfg.steps, b), np.int32)
    reached = np.zeros(b, bool)
    reached_step = np.full(b, -1)
    start_dist = np.linalg.norm(goal - pos, axis=1)
    z = scene.heightfield.height_at(pos[:, 0], pos[:, 1]).astype(np.float32)
    yaw = np.arctan2(goal[:, 1] - pos[:, 1], goal[:, 0] - pos[:, 0]).astype(np.float32)
    t_loop = None
    for step in range(cfg.steps):
        to_goal = np.arctan2(goal[:, 1] - pos[:, 1], goal[:, 0] - pos[:, 0])
        cand_yaw = (to_goal[:, None] + HEADINGS[None]).astype(np.float32)
        ahead = pos[:, None, :] + LOOKAHEAD_M * np.stack([np.cos(cand_yaw), np.sin(cand_yaw)], -1)
        cand_buf.assign(np.concatenate([ahead, cand_yaw[..., None]], -1).reshape(-1, 3))
        zref_buf.assign(np.repeat(z, k))
        _, _, pd, reward = danger(cand_buf, zref_buf, speed_buf)
        score = reward.numpy().reshape(b, k) - 0.02 * np.abs(HEADINGS)[None]
        best = np.argmax(score, axis=1)
        yaw = cand_yaw[np.arange(b), best]
        move = ~reached & (pd.numpy().reshape(b, k)[np.arange(b), best] < 0.5)
        pos[move] += cfg.speed * DT * np.stack([np.cos(yaw), np.sin(yaw)], -1)[move]
        pose_buf.assign(np.c_[pos, yaw].astype(np.float32))
        m = maps(pose_buf).numpy()
        # ground under the robot: the top layer of the 4 cells around the map centre
        cx, cy = maps.spec.nx // 2, maps.spec.ny // 2
        z = np.median(m[:, 0, cx - 1:cx + 1, cy - 1:cy + 1].reshape(b, -1), axis=1).astype(np.float32)
        xy_buf.assign(pos)
        res = knn(xy_buf, tree_buf, 2.0)
        dist_goal = np.linalg.norm(goal - pos, axis=1)
        newly = ~reached & (dist_goal < GOAL_RADIUS_M)
        reached_step[newly] = step
        reached |= newly
        traj[step] = np.c_[pos, z, yaw]
        map0[step] = m[0]
        if perceived is not None:
            base = torch.from_numpy(np.c_[pos[:1], z[:1] + BASE_ABOVE_GROUND_M].astype(np.float32))
            quat = torch.from_numpy(yaw_to_quat(yaw[:1]))
            pred0[step] = perceived.update(base, quat)[0].cpu().numpy()
            occ0[step] = perceived.occupancy[0]
            occ_z[step] = z[0] + BASE_ABOVE_GROUND_M + occ_spec.z_offset
        p_danger[step] = pd.numpy().reshape(b, k)[np.arange(b), best]
        neighbours[step] = res.count.numpy()
        if step == 0:
            t_loop = time.perf_counter()
            log(f"[demo] first frame after {t_loop - t_start:.1f} s; walking {b} robots for {cfg.steps} steps")
        elif step % 100 == 0 or step == cfg.steps - 1:
            log(f"[demo] step {step + 1}/{cfg.steps}: {int(reached.sum())}/{b} robots at their goals")
    elapsed = time.perf_counter() - (t_loop or t_start)
    progress = start_dist - np.linalg.norm(goal - pos, axis=1)
    warm = 5 if cfg.steps > 5 else 0
    summary = {
        "robots": b, "steps": cfg.steps, "device": dev, "scene": scene.summary()["boxes_by_type"],
        "controller": "greedy danger-aware walker (no navigation policy shipped yet)",
        "goals_reached": int(reached.sum()), "mean_goal_distance_m": float(start_dist.mean()),
        "mean_progress_m": float(progress.mean()),
        "mean_p_danger": float(p_danger.mean()), "mean_neighbours": float(neighbours.mean()),
        "compressor": None if perceived is None else str(compressor),
        # the first frames (the LiDAR map still filling) are left out when there are more
        "compressor_mae_robot0_m": None if perceived is None else float(np.abs(pred0[warm:] - map0[warm:]).mean()),
        "perception_steps_per_s": round((cfg.steps - 1) * b / max(elapsed, 1e-9), 1),
        "wall_s": round(time.perf_counter() - t_start, 2), "config": asdict(cfg),
        "files": ["scene.json", "recording.npz", "summary.json"],
    }
    spec = maps.spec
    events = [{"step": int(s), "robot": int(r), "kind": "goal_reached"} for r, s in enumerate(reached_step) if s >= 0]
    goal_z = scene.heightfield.height_at(goal[:, 0], goal[:, 1])
    save_recording(Recording(
        dt=DT, poses=traj, goals=np.c_[goal, np.nan_to_num(goal_z)], pose_z="ground",
        maps=map0[:, None], map_robots=np.array([0]),
        occupancy=None if occ0 is None else occ0[:, None], predicted_maps=None if pred0 is None else pred0[:, None],
        occupancy_z_ref=None if occ_z is None else occ_z[:, None],
        occupancy_spec=None if perceived is None else {"resolution": occ_spec.resolution, "bins": occ_spec.bins,
                                                        "bin_height": occ_spec.bin_height},
        map_spec={"size": list(spec.size), "resolution": spec.resolution, "layers": spec.layers},
        danger_points=danger.points.numpy(), p_danger=p_danger, events=events, scene_path="scene.json",
        extras={"neighbours": neighbours, "reached_step": reached_step},
        meta={"controller": summary["controller"], "config": asdict(cfg)},
    ), out / "recording.npz")
    summary["walk"] = run_walk(cfg, out / "walk", log)
    if summary["walk"] is not None:
        summary["files"].append("walk/recording.npz")
    write_bytes_atomic(out / "summary.json", json.dumps(summary, indent=2).encode())
    log(f"[demo] wrote {out}/scene.json, recording.npz, summary.json")
    return summary


def run_walk(cfg: DemoConfig, out: Path, log=print) -> dict | None:
    """The shipped walking policy in Newton physics (``quadwarp play`` of ``checkpoints/walk``) with a recording in
    ``out``; its statistics, or None when skipped."""
    if cfg.walk_steps <= 0 or cfg.walk_robots <= 0:
        return None
    if not SHIPPED_WALK.is_file():
        log(f"[demo] no walking policy at {SHIPPED_WALK}: skipping the walking part")
        return None
    from .learn.train import play

    log(f"[demo] walking policy: {cfg.walk_robots} robots, {cfg.walk_steps} steps in Newton physics on "
        f"{cfg.device} (the first run compiles the physics kernels: minutes)")
    t0 = time.perf_counter()
    stats = play(SHIPPED_WALK.parent, num_envs=cfg.walk_robots, steps=cfg.walk_steps, device=cfg.device,
                 checkpoint=SHIPPED_WALK, overrides=list(WALK_TERRAIN), record=out / "recording.npz")
    stats = {k: stats[k] for k in ("mean_lin_vel_error_mps", "fall_rate", "episodes_ended", "by_kind")}
    stats["wall_s"] = round(time.perf_counter() - t0, 2)
    log(f"[demo] walking policy: mean velocity error {stats['mean_lin_vel_error_mps']:.2f} m/s, fall rate "
        f"{stats['fall_rate']:.2f} over {stats['episodes_ended']} finished episodes; replay: quadwarp view "
        f"{out / 'recording.npz'}")
    return stats


def _section_of(sections: np.ndarray, xy: np.ndarray) -> int:
    """Index of the section rectangle holding ``xy``, or -1."""
    inside = (sections[:, 0] <= xy[0]) & (xy[0] <= sections[:, 2]) & (sections[:, 1] <= xy[1]) & (xy[1] <= sections[:, 3])
    return int(np.argmax(inside)) if inside.any() else -1
