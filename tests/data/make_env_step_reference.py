"""Record the reference rollout of ``tests/test_env_step_equivalence.py`` (run once, on the code to compare against):

    python tests/data/make_env_step_reference.py [out.npz]

A seeded 2-world walk env (2 x 1 curriculum tiles) takes ``STEPS`` seeded random actions through
``step_and_maybe_reset`` (world 0's joint velocity set to NaN before step ``NAN_STEP``); every step's reward, observations and done flags are stored.

Re-recorded on purpose (2026-12-13) when the step and reset lost their host syncs: the curriculum draws its
wrap-around rows and the commands their candidates on every step/reset instead of only when needed, and a
non-finite world is reset by the collector's reset (its step row zeroed) instead of inside ``_step``; both shift
the env's random stream. The CUDA-graph refactor that came first was checked bitwise against the earlier recording.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import torch

ROOT = Path(__file__).resolve().parents[2]
WALK = ROOT / "configs" / "locomotion" / "walk.yaml"
OUT = Path(__file__).resolve().parent / "env_step_reference.npz"
STEPS = 60
NAN_STEP = 40
OVERRIDES = ["env.num_envs=2", "env.terrain.rows=2", "env.terrain.cols_per_kind=1", "env.seed=3"]
KEYS = ("reward", "policy", "critic", "map", "terminated", "truncated", "done")


def rollout(steps: int = STEPS, device: str = "cpu", overrides: tuple[str, ...] = (), env_out: list | None = None,
            nan_step: int = NAN_STEP) -> dict[str, np.ndarray]:
    """The recorded quantities of the seeded rollout (on ``device``, with extra config ``overrides``, world 0 made
    non-finite before step ``nan_step``); the env is appended to ``env_out`` when given."""
    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.learn.train import resolve

    torch.manual_seed(0)
    env = LocomotionEnv(resolve(WALK, [*OVERRIDES, *overrides], device=device).env)
    if env_out is not None:
        env_out.append(env)
    g = torch.Generator().manual_seed(1)
    td = env.reset()
    rec = {k: [] for k in KEYS}
    rec["reset_policy"] = []
    for i in range(steps):
        if i == nan_step:  # a non-finite world: reset inside _step (the NaN path)
            env.sim.joint_vel[0, 3] = float("nan")
        # large actions so that robots fall and worlds reset inside the window
        td.set("action", 3.0 * (2.0 * torch.rand(2, 12, generator=g) - 1.0).to(env.device))
        out, td = env.step_and_maybe_reset(td)
        for k in KEYS:
            rec[k].append(out["next", k].detach().cpu().numpy())
        rec["reset_policy"].append(td["policy"].detach().cpu().numpy())
    data = {k: np.stack(v) for k, v in rec.items()}
    data["nan_resets"] = np.array(env.nan_resets)
    return data


if __name__ == "__main__":
    out = Path(sys.argv[1]) if len(sys.argv) > 1 else OUT
    data = rollout()
    np.savez_compressed(out, **data)
    print(out, {k: v.shape for k, v in data.items()}, "dones:", int(data["done"].sum()))
