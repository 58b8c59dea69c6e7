"""``quadwarp bench env``: throughput of the locomotion env, stage by stage, on one env built once.

Stages (each JSON line: env-steps/s = num_envs x policy steps / s): ``physics`` (``LocomotionSim.step`` alone:
``decimation`` physics steps, a CUDA graph on GPUs), ``physics_map`` (plus the map kernel and its latency buffer),
``env_step`` (``step_and_maybe_reset`` with random actions, the path PPO collects with), ``train_iteration``
(``PPOTrainer.collect`` + ``update``). A first ``warmup`` line holds the build and first-call seconds (kernel
compilation, CUDA-graph capture), which the timed stages exclude.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Iterator

import torch

from ..profiling import Clock
from .timing import device_name

WALK = Path(__file__).resolve().parents[2] / "configs" / "locomotion" / "walk.yaml"
"""Default experiment file (the walk skill)."""

CPU_OVERRIDES = ("env.terrain.rows=2", "env.terrain.cols_per_kind=1")
"""Prepended on the CPU (user overrides still win): a 2 x 5 tile curriculum instead of 10 x 20."""

CPU_NUM_ENVS, CPU_STEPS = 4, 10
GPU_STEPS = 200


def resolve_bench_config(config: str | Path | None, overrides: list[str], num_envs: int | None,
                         device: str | None):
    """The ``TrainConfig`` to benchmark: tiny defaults on the CPU (4 worlds, a small terrain), the config's on GPUs."""
    from ..learn.train import default_device, resolve

    dev = device or default_device()
    cpu = not dev.startswith("cuda")
    pre = list(CPU_OVERRIDES) if cpu else []
    cfg = resolve(config or WALK, [*pre, *overrides], num_envs or (CPU_NUM_ENVS if cpu else None), dev)
    cfg.ppo.tensorboard = False
    cfg.ppo.log_interval = 10 ** 9
    return cfg


def default_steps(device: str) -> int:
    """Timed policy steps per stage: 10 on the CPU, 200 on GPUs."""
    return GPU_STEPS if str(device).startswith("cuda") else CPU_STEPS


def run(config: str | Path | None = None, overrides: list[str] = (), num_envs: int | None = None,
        device: str | None = None, steps: int | None = None, iterations: int | None = None) -> Iterator[dict]:
    """Yield the ``warmup`` row, then one row per stage (see the module docstring)."""
    from ..envs.locomotion import LocomotionEnv
    from ..learn.ppo import PPOTrainer

    cfg = resolve_bench_config(config, list(overrides), num_envs, device)
    dev = cfg.env.sim.device
    steps = steps or default_steps(dev)
    iterations = iterations or (2 if dev.startswith("cuda") else 1)
    clock = Clock(dev)
    n = cfg.env.num_envs

    t0 = time.perf_counter()
    env = LocomotionEnv(cfg.env)
    build_s = time.perf_counter() - t0
    base = {"bench": "env", "device": dev, "card": device_name(str(env.sim.device)), "num_envs": n}

    action = torch.zeros(n, 12, device=env.device)
    td = {"td": env.reset()}

    def physics():
        env.sim.step()

    def physics_map():
        env.sim.step()
        env._update_map()

    def env_step():
        t = td["td"]
        t.set("action", action.uniform_(-1.0, 1.0))
        _, td["td"] = env.step_and_maybe_reset(t)

    with tempfile.TemporaryDirectory(prefix="quadwarp-bench-") as tmp:
        trainer = PPOTrainer(env, cfg.ppo, run_dir=tmp)

        def train_iteration():
            batch, _ = trainer.collect()
            trainer.update(batch)

        stages = {"physics": (physics, steps), "physics_map": (physics_map, steps), "env_step": (env_step, steps),
                  "train_iteration": (train_iteration, iterations)}
        # first calls: kernel compilation, graph capture, optimizer state; timed apart from the stages
        t0 = time.perf_counter()
        first = {name: clock(fn, 1) for name, (fn, _) in stages.items()}
        warm_s = time.perf_counter() - t0
        yield {**base, "stage": "warmup", "build_s": round(build_s, 3), "warmup_s": round(warm_s, 3),
               "first_call_s": {k: round(v, 3) for k, v in first.items()}}
        for name, (fn, repeat) in stages.items():
            seconds = clock(fn, repeat)
            policy_steps = repeat * (cfg.ppo.num_steps_per_env if name == "train_iteration" else 1)
            row = {**base, "stage": name, "steps": policy_steps, "seconds": round(seconds, 4),
                   "env_steps_per_s": round(n * policy_steps / seconds, 1)}
            if name == "train_iteration":
                row["iterations"] = repeat
            yield row
