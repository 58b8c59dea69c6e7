"""``quadwarp train`` and ``quadwarp play``."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from .common import positive_float, positive_int


def register(sub) -> None:
    """Add ``train``, ``play`` and ``curves``."""
    t = sub.add_parser("train", help="train a locomotion policy with PPO from a YAML experiment file",
                       description="Build the Newton locomotion env and train it with PPO. The run goes to "
                                   "runs/<experiment>/<time>/ (config.yaml, metrics.csv, TensorBoard events, "
                                   "checkpoints/). Several GPUs: torchrun --nproc_per_node=K -m quadwarp train ...",
                       epilog="Every config key can be overridden by dotted path, e.g. ppo.learning_rate=5e-4 "
                              "env.commands.direction_aware=false env.terrain.rows=6")
    t.add_argument("config", help="experiment file, e.g. configs/locomotion/walk.yaml")
    t.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="config overrides by dotted path")
    t.add_argument("--num-envs", type=positive_int, default=None, help="parallel robots (default: the config's)")
    t.add_argument("--device", default=None, help="cpu, cuda or cuda:N (default: cuda:0 if present, else cpu)")
    t.add_argument("--resume", default=None, metavar="RUN_DIR|CHECKPOINT",
                   help="continue a run exactly from its latest (or the given) checkpoint, in its folder")
    t.add_argument("--time-budget", type=positive_float, default=None, metavar="SECONDS",
                   help="stop after the last iteration that fits in this many seconds and save (for segments)")
    t.add_argument("--stop-at", type=positive_float, default=None, metavar="UNIX_TIME",
                   help="as --time-budget, but ending by this wall-clock time (`date +%%s`), building the env and "
                        "compiling its kernels included: a segment with a hard end (a GPU call's limit)")
    _add_viewer(t)
    t.set_defaults(run=run_train)
    p = sub.add_parser("play", help="roll out a trained locomotion policy and print episode statistics",
                       description="Run a run folder's latest checkpoint deterministically (domain randomization "
                                   "off) and print JSON: mean linear velocity tracking error, fall rate, episodes.")
    p.add_argument("run_dir", help="a run folder of quadwarp train")
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="config overrides by dotted path")
    p.add_argument("--checkpoint", default=None, help="checkpoint to play (default: checkpoints/latest.pt)")
    p.add_argument("--num-envs", type=positive_int, default=64, help="robots (default: 64)")
    p.add_argument("--steps", type=positive_int, default=1000, help="policy steps at 50 Hz (default: 1000)")
    p.add_argument("--device", default=None, help="cpu, cuda or cuda:N (default: cuda:0 if present, else cpu)")
    p.add_argument("--record", default=None, metavar="FILE.npz",
                   help="write the rollout as a recording (first 64 robots; the scene beside it)")
    _add_viewer(p)
    p.set_defaults(run=run_play)
    c = sub.add_parser("curves", help="plot a run's learning curves (metrics.csv) as a PNG",
                       description="Plot columns of a run folder's metrics.csv against env-steps into one PNG, and "
                                   "print how long the run trained, per card (its segments.jsonl).")
    c.add_argument("run_dir", help="a run folder of quadwarp train (or its metrics.csv)")
    c.add_argument("--out", default=None, help="output PNG (default: RUN_DIR/learning_curve.png)")
    c.add_argument("--columns", nargs="+", default=None, metavar="COLUMN",
                   help="metrics.csv columns (default: mean_return mean_episode_length steps_per_s env/terrain_level)")
    c.set_defaults(run=run_curves)


def run_curves(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Plot the curves."""
    from ..learn.curves import DEFAULT_COLUMNS, plot_curves
    from ..learn.segments import training_summary

    path = plot_curves(args.run_dir, args.out, tuple(args.columns) if args.columns else DEFAULT_COLUMNS)
    training = training_summary(args.run_dir) if Path(args.run_dir).is_dir() else None
    print(json.dumps({"written": str(path), "training": training}))
    return 0


def _add_viewer(p: argparse.ArgumentParser) -> None:
    p.add_argument("--viewer", action="store_true", help="stream the robots to the browser viewer while running")
    p.add_argument("--host", default="127.0.0.1", help="viewer address (default: 127.0.0.1, this machine only)")
    p.add_argument("--port", type=int, default=8080, help="viewer port; the next free one if taken (default: 8080)")


def _viewer(args: argparse.Namespace) -> dict | None:
    return {"host": args.host, "port": args.port} if args.viewer else None


def run_train(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Resolve the config and train."""
    from ..learn.train import resolve, run_training

    cfg = resolve(args.config, args.overrides, args.num_envs, args.device)
    run_training(cfg, args.resume, args.time_budget, _viewer(args), stop_at=args.stop_at)
    return 0


def run_play(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Play and print the statistics."""
    from ..learn.train import play

    print(json.dumps(play(args.run_dir, args.num_envs, args.steps, args.device, args.checkpoint, args.overrides,
                          args.record, _viewer(args))))
    return 0
