"""Where the PPO update's time goes: one real rollout of the walk env, then ``PPOTrainer.update`` timed and profiled.

    python kernels/bench_ppo_update.py [--num-envs 4096] [--device cuda] [--repeat 3] [KEY=VALUE ...]

Prints JSON lines: the mean update time (device synchronised), then the top device kernels of one profiled update
(``torch.profiler``; CPU ops on the CPU) with their share. Overrides select variants, e.g. ``ppo.cuda_graph=false``
(eager minibatch steps instead of the update's CUDA graph), ``ppo.tf32=false``, ``ppo.model.use_map=false`` (no CNN),
``ppo.num_mini_batches=2``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def main(argv=None) -> None:
    from quadwarp.benchmarks.env import resolve_bench_config
    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.learn.ppo import PPOTrainer
    from quadwarp.profiling import Clock, top_kernels

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--num-envs", type=int, default=None)
    ap.add_argument("--device", default=None)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--top", type=int, default=15)
    ap.add_argument("overrides", nargs="*")
    args = ap.parse_args(argv)
    cfg = resolve_bench_config(None, args.overrides, args.num_envs, args.device)
    env = LocomotionEnv(cfg.env)
    clock = Clock(env.device)
    with tempfile.TemporaryDirectory() as tmp:
        trainer = PPOTrainer(env, cfg.ppo, run_dir=tmp)
        batch, _ = trainer.collect()
        clock(lambda: trainer.update(batch.clone()), 1)  # warm-up: cuDNN autotuning, optimizer state
        ms = clock(lambda: trainer.update(batch.clone()), args.repeat) / args.repeat * 1e3
        c = cfg.ppo
        print(json.dumps({"bench": "ppo_update", "device": str(env.device), "num_envs": env.num_envs,
                          "samples": batch.numel(), "minibatches": c.num_learning_epochs * c.num_mini_batches,
                          "update_ms": round(ms, 2), "overrides": args.overrides}), flush=True)
        for row in top_kernels(lambda: trainer.update(batch.clone()), env.device, args.top):
            print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
