"""How fast policies walk back in the Climb-Back trials of ``quadwarp eval skills``: the base's forward speed
(world frame, the lane's +x) by time since the trial crossed the block, beside the command (-0.75 x the forward
speed). A trial passes when it is 1 m behind its crossing point 3 s after it, so a policy that walks back at half
the command misses on flat ground too; comparing with the walking policy tells a skill lost in training from one
never learnt.

    python experiments/backward_speed.py [--checkpoints checkpoints/climb/policy.pt checkpoints/walk/policy.pt]
        [--params 0.05] [--trials 100] [--seed 0] [--bin 0.5] [--block-boxes] [--device cpu] [--out FILE.json]
        [KEY=VALUE ...]

Prints JSON: per checkpoint, its Climb-Back successes and walked-back distance, per --bin seconds of the backward
phase the mean forward speed of the trials still live and how many there were, and how far the trials that crossed
but missed walked back (``missed_back_m``: how many in each band of ``MISS_EDGES_M``), which tells a policy stuck
at the block's far face (short of ~0.5 m) from one that climbs back too slowly (0.9 m and more), and when the
successes first stood 1 m back (``successes_time_to_back_s``: median and longest, of the 3 s).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
if str(REPO) not in sys.path:
    sys.path.insert(0, str(REPO))


def speed_by_time(back_steps: np.ndarray, vx: np.ndarray, counted: np.ndarray, steps_per_bin: int,
                  bins: int) -> tuple[list[float | None], list[int]]:
    """Mean of ``vx`` (steps, N) over the counted world-steps whose backward-phase step (``back_steps``, 1 at the
    phase's first step, 0 before it) falls in each bin of ``steps_per_bin``; and the worlds in each bin's first
    step. ``counted`` (steps, N): the world-steps to include (the trial live into the step)."""
    total, n = np.zeros(bins), np.zeros(bins)
    m = counted & (back_steps > 0) & (back_steps <= bins * steps_per_bin)
    b = (back_steps[m] - 1) // steps_per_bin
    np.add.at(total, b, vx[m])
    np.add.at(n, b, 1)
    worlds = [int((counted & (back_steps == 1 + k * steps_per_bin)).sum()) for k in range(bins)]
    return [round(float(t / c), 3) if c else None for t, c in zip(total, n)], worlds


MISS_EDGES_M: tuple[float, ...] = (0.25, 0.5, 0.75, 0.9)
"""Band edges [m] of ``missed_back_m``; the last band ends at the ``BACK_DISTANCE_M`` a success needs."""


def miss_bands(back_m: np.ndarray, crossed: np.ndarray, success: np.ndarray,
               edges: tuple[float, ...] = MISS_EDGES_M) -> dict[str, int]:
    """How many trials that crossed and failed walked back (``back_m`` [m], per world) less than ``edges[0]``, in
    each band between edges, and from the last edge on: {"<0.25": n, "0.25-0.5": n, ..., ">=0.9": n}."""
    b = np.asarray(back_m)[np.asarray(crossed, bool) & ~np.asarray(success, bool)]
    b = np.where(np.isfinite(b), b, 0.0)  # crossed, then ended before a backward step: walked back nothing
    k = np.searchsorted(np.asarray(edges), b, side="right")
    names = [f"<{edges[0]:g}"] + [f"{a:g}-{c:g}" for a, c in zip(edges, edges[1:])] + [f">={edges[-1]:g}"]
    return {name: int((k == i).sum()) for i, name in enumerate(names)}


def time_to_back(back_steps: np.ndarray, walked: np.ndarray, success: np.ndarray, dt: float) -> dict | None:
    """How long into the backward phase the successes first stood ``BACK_DISTANCE_M`` behind their crossing point:
    median and longest [s] (the phase lasts ``BACK_TIME_S``), from per-step ``back_steps`` and walked-back distance
    ``walked`` (steps, N) and ``success`` (N,); None without a success."""
    from quadwarp.eval.skills import BACK_DISTANCE_M

    reached = (walked >= BACK_DISTANCE_M) & (back_steps > 0)
    first = np.where(reached.any(0), reached.argmax(0), -1)
    ok = np.asarray(success, bool) & (first >= 0)
    if not ok.any():
        return None
    t = back_steps[first[ok], np.nonzero(ok)[0]] * dt
    return {"median": round(float(np.median(t)), 3), "max": round(float(t.max()), 3)}


def main(argv: list[str] | None = None) -> dict:
    from quadwarp.eval.skills import BACK_TIME_S, evaluate_skills

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkpoints", nargs="+", default=[str(REPO / "checkpoints" / "climb" / "policy.pt"),
                                                          str(REPO / "checkpoints" / "walk" / "policy.pt")])
    ap.add_argument("--params", type=float, nargs="+", default=[0.05], help="block heights [m] (default: 0.05)")
    ap.add_argument("--trials", type=int, default=100)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--speed", type=float, default=0.9, help="forward command [m/s] (default: 0.9)")
    ap.add_argument("--bin", type=float, default=0.5, help="seconds a bin (default: 0.5)")
    ap.add_argument("--block-boxes", action="store_true",
                    help="the blocks as boxes (eval skills --block-boxes: the climb mark's test)")
    ap.add_argument("--device", default="cpu")
    ap.add_argument("--out", default=None, help="also write the JSON here")
    ap.add_argument("overrides", nargs="*", metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    if args.trials < 1 or args.bin <= 0 or args.speed <= 0:
        ap.error("--trials must be at least 1, --bin and --speed positive")

    out = {"params": args.params, "trials": args.trials, "seed": args.seed, "command_mps": -0.75 * args.speed,
           "bin_s": args.bin, "block_boxes": args.block_boxes, "policies": []}
    for ckpt in args.checkpoints:
        rows: dict[str, list] = {"back": [], "vx": [], "done": [], "back_m": []}
        envs, scripts = [], []

        def log(env, script):
            envs[:], scripts[:] = [env], [script]
            rows["back"].append(script.back_steps.cpu().numpy().copy())
            rows["vx"].append(env.sim.base_lin_vel_w[:, 0].cpu().numpy().copy())
            rows["done"].append(script.done.cpu().numpy().copy())
            rows["back_m"].append((script.cross_x - script.min_back_x).cpu().numpy().copy())

        res = evaluate_skills(ckpt, ["climb-back"], trials=args.trials, device=args.device, seed=args.seed,
                              speed=args.speed, params={"climb-back": args.params}, overrides=args.overrides,
                              block_boxes=args.block_boxes, on_step=log)
        dt = envs[0].step_dt  # the policy step [s]
        per_bin = max(1, round(args.bin / dt))
        bins = int(np.ceil(BACK_TIME_S / (per_bin * dt) - 1e-9))
        back, vx, done, walked = (np.stack(rows[k]) for k in ("back", "vx", "done", "back_m"))
        back_m = walked[-1]  # each world's walked-back distance at the end
        crossed, success = scripts[0].crossed.cpu().numpy(), scripts[0].success.cpu().numpy()
        counted = ~np.vstack([np.zeros_like(done[:1]), done[:-1]])  # live into the step: a trial ends at it at most
        by_param = []
        for k, r in enumerate(res["skills"]["climb-back"]["results"]):
            w = slice(k * args.trials, (k + 1) * args.trials)
            speed, worlds = speed_by_time(back[:, w], vx[:, w], counted[:, w], per_bin, bins)
            by_param.append({"param": r["param"], "successes": r["successes"], "trials": r["trials"],
                             "crossed": r["crossed"], "walked_back_m": r["mean_back_m"],
                             "speed_mps_by_bin": speed, "worlds_by_bin": worlds,
                             "missed_back_m": miss_bands(back_m[w], crossed[w], success[w]),
                             "successes_time_to_back_s": time_to_back(back[:, w], walked[:, w], success[w], dt)})
        out["policies"].append({"checkpoint": str(ckpt), "iteration": res["iteration"], "results": by_param})
        print(f"backward_speed: {ckpt} done", file=sys.stderr)
    from quadwarp.fileio import emit_json

    emit_json(out, args.out)
    return out


if __name__ == "__main__":
    main()
