"""What a truncation bootstraps from: at every truncated step of a policy's rollout, gamma * (V(final observation) -
V(s_t)), beside the TD errors of all steps. With ``ppo.timeout_bootstrap=next`` the first is what the step's advantage
gains over rsl_rl's bootstrap (``current``); far from 0 on average, it is a bias at every time-out.

    python experiments/truncation_values.py [--checkpoint checkpoints/walk/policy.pt] [--num-envs 256] [--steps 1100]
        [--device cpu] [--out FILE.json] [KEY=VALUE ...]

Robots start on every curriculum row (``env.curriculum.max_init_level=9``) and act stochastically, as in training.
Prints JSON: steps, truncations (and per 1000 steps), |TD error| mean / median / p99, and the truncations' value gap
mean / std / min / max, overall and by cause (time-out; the terrain's edge or a non-finite state).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def main(argv: list[str] | None = None) -> dict:
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.learn.ppo import load_policy
    from quadwarp.learn.train import resolve

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoint", default=str(REPO / "checkpoints" / "walk" / "policy.pt"))
    ap.add_argument("--config", default=str(REPO / "configs" / "locomotion" / "walk.yaml"))
    ap.add_argument("--num-envs", type=int, default=256)
    ap.add_argument("--steps", type=int, default=1100)
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--gamma", type=float, default=0.99)
    ap.add_argument("--out", default=None, help="also write the JSON here (atomically)")
    ap.add_argument("overrides", nargs="*", metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    cfg = resolve(args.config, ["env.seed=3", "env.curriculum.max_init_level=9", *args.overrides], args.num_envs,
                  args.device)
    env = LocomotionEnv(cfg.env)
    model = load_policy(args.checkpoint, env, args.device)
    g, td_err, gaps, is_timeout = args.gamma, [], [], []
    td = env.reset()
    with torch.no_grad(), set_exploration_type(ExplorationType.RANDOM):
        for t in range(args.steps):
            v = model.critic(td.clone())["state_value"].reshape(-1)
            timing_out = env.episode_length + 1 >= env.max_episode_length
            out, td = env.step_and_maybe_reset(model.actor(td))
            nxt = out["next"]
            v_next = model.critic(nxt.clone())["state_value"].reshape(-1)
            term = nxt["terminated"].reshape(-1)
            trunc = nxt["truncated"].reshape(-1) & ~term
            td_err.append((nxt["reward"].reshape(-1) + g * v_next * (~term).float() - v).abs().cpu())
            gaps.append((g * (v_next - v))[trunc].cpu())
            is_timeout.append(timing_out[trunc].cpu())
            if (t + 1) % 100 == 0:
                print(f"step {t + 1}/{args.steps}: {sum(x.numel() for x in gaps)} truncations", file=sys.stderr,
                      flush=True)
    e, d, k = torch.cat(td_err).numpy(), torch.cat(gaps).numpy(), torch.cat(is_timeout).numpy()

    def gap_stats(x: np.ndarray) -> dict | None:
        return None if not x.size else {"n": int(x.size), "mean": float(x.mean()), "std": float(x.std()),
                                        "min": float(x.min()), "max": float(x.max())}

    result = {"checkpoint": args.checkpoint, "num_envs": args.num_envs, "steps": int(e.size),
              "truncations": int(d.size), "truncations_per_1000": 1000.0 * d.size / e.size,
              "abs_td_error": {"mean": float(e.mean()), "median": float(np.median(e)),
                               "p99": float(np.quantile(e, 0.99))},
              "truncation_value_gap": gap_stats(d),
              "by_cause": {"time_out": gap_stats(d[k]), "terrain_edge_or_non_finite": gap_stats(d[~k])}}
    from quadwarp.fileio import emit_json

    emit_json(result, args.out, indent=2)
    return result


if __name__ == "__main__":
    main()
