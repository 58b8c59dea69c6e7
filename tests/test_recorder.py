"""EpisodeRecorder: each frame keeps the state of its own step (the env overwrites its buffers in place)."""

from types import SimpleNamespace

import numpy as np
import torch

from quadwarp.learn.live import EpisodeRecorder, env_frame


def _fake_env(n=2):
    grid = torch.zeros(n, 3, 4, 2)
    return SimpleNamespace(num_envs=n, base_pos_w=torch.zeros(n, 3), base_quat_w=torch.tensor([[0.0, 0, 0, 1]] * n),
                           joint_pos=torch.zeros(n, 12), map=SimpleNamespace(torch=lambda: grid), grid=grid)


def test_frames_are_copies_of_the_env_buffers():
    env = _fake_env()
    rec = EpisodeRecorder(env)
    reward = torch.zeros(2)
    for step in range(3):  # the env writes its state in place, as LocomotionEnv does
        env.base_pos_w[:, 0] = step
        env.joint_pos.fill_(0.1 * step)
        env.grid.fill_(float(step))
        reward.fill_(step)
        rec.step(reward, torch.zeros(2, dtype=torch.bool), torch.zeros(2, dtype=torch.bool))
    assert [f["poses"][0, 0] for f in rec.frames] == [0.0, 1.0, 2.0]
    assert np.allclose([f["joint_angles"][1, 5] for f in rec.frames], [0.0, 0.1, 0.2])
    assert [float(f["map"].max()) for f in rec.frames] == [0.0, 1.0, 2.0]
    assert [float(r[0]) for r in rec.rewards] == [0.0, 1.0, 2.0]
    frame = env_frame(env, max_robots=1)
    assert frame["poses"].shape == (1, 7) and frame["joint_angles"].shape == (1, 12) and frame["map"].shape == (3, 4, 2)
