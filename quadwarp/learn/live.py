"""Streaming a running env to the browser viewer, and recording its episodes (play, train ``--viewer``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch


def host_copy(t: torch.Tensor) -> np.ndarray:
    """A NumPy copy of ``t``: on the CPU ``.cpu().numpy()`` shares the env's buffer, which the next step overwrites
    (every recorded frame would show the last one)."""
    return t.detach().to("cpu", copy=True).numpy()


def env_frame(env, max_robots: int) -> dict[str, np.ndarray]:
    """The first ``max_robots`` robots' base poses (B, 7) [m, quat xyzw], joint angles (B, 12), and robot 0's
    multi-layer map (L, NX, NY) in world z [m], as NumPy arrays of their own."""
    b = min(max_robots, env.num_envs)
    poses = torch.cat([env.base_pos_w[:b], env.base_quat_w[:b]], dim=1)
    return {"poses": host_copy(poses), "joint_angles": host_copy(env.joint_pos[:b]),
            "map": host_copy(env.map.torch()[0])}


class LiveView:
    """Serves the viewer with the env's terrain and pushes a frame every ``every`` env steps."""

    def __init__(self, env, host: str = "127.0.0.1", port: int = 8080, every: int = 5, max_robots: int = 256):
        from ..viewer.app import Viewer

        self.every, self.max_robots, self._count = max(1, every), max_robots, 0
        self.dt = float(env.step_dt) * self.every
        self.viewer = Viewer(host=host, port=port)
        self.viewer.load_scene(env.scene)
        print(f"live viewer at {self.viewer.url}", flush=True)

    def __call__(self, env) -> None:
        self._count += 1
        if self._count % self.every:
            return
        f = env_frame(env, self.max_robots)
        spec = env.map.spec
        self.viewer.push_frame(f["poses"], map=f["map"], dt=self.dt, pose_z="base",
                               map_spec={"size": list(spec.size), "resolution": spec.resolution,
                                         "layers": spec.layers})

    def close(self) -> None:
        """Stop serving."""
        self.viewer.close()


class EpisodeRecorder:
    """Collects frames of a rollout and writes them as one recording (with the scene beside it)."""

    def __init__(self, env, max_robots: int = 64):
        self.env, self.max_robots = env, max_robots
        self.frames: list[dict[str, np.ndarray]] = []
        self.rewards: list[np.ndarray] = []
        self.events: list[dict] = []

    def step(self, reward: torch.Tensor, terminated: torch.Tensor, truncated: torch.Tensor) -> None:
        """Record the state after one env step and the episode ends it produced."""
        t = len(self.frames)
        self.frames.append(env_frame(self.env, self.max_robots))
        b = self.frames[-1]["poses"].shape[0]
        self.rewards.append(host_copy(reward.reshape(-1)[:b]))
        for kind, mask in (("termination", terminated), ("timeout", truncated & ~terminated)):
            for r in torch.nonzero(mask.reshape(-1)[:b]).reshape(-1).tolist():
                self.events.append({"step": t, "robot": int(r), "kind": kind})

    def save(self, path: str | Path, meta: dict | None = None) -> Path:
        """Write ``path`` (.npz) and ``<path stem>.scene.json`` beside it; returns the recording's path."""
        from ..recording import Recording, save_recording
        from ..terrain.scene import save_scene

        if not self.frames:
            raise ValueError("recording: no frames were recorded")
        path = Path(path)
        scene_file = path.with_name(path.stem + ".scene.json")
        save_scene(self.env.scene, scene_file)
        spec = self.env.map.spec
        b = self.frames[0]["poses"].shape[0]
        rec = Recording(
            dt=float(self.env.step_dt), poses=np.stack([f["poses"] for f in self.frames]),
            goals=np.zeros((b, 3), np.float32), joint_angles=np.stack([f["joint_angles"] for f in self.frames]),
            maps=np.stack([f["map"] for f in self.frames])[:, None], map_robots=np.array([0]),
            map_spec={"size": list(spec.size), "resolution": spec.resolution, "layers": spec.layers},
            rewards=np.stack(self.rewards), events=self.events, pose_z="base", scene_path=scene_file.name,
            meta=meta or {})
        return save_recording(rec, path)
