"""``quadwarp demo``: the main job of the README, on the CPU by default."""

from __future__ import annotations

import argparse
import json

from .common import add_device, check_device, positive_int, unit_float


def register(sub) -> None:
    """Add ``demo``."""
    p = sub.add_parser("demo", help="robots cross a generated navigation terrain, seen through our kernels",
                       description="Generate a navigation terrain, walk robots to point goals with the best "
                                   "controller the repo ships, computing their 3-layer maps, danger scores and "
                                   "nearest obstacles every step; write scene, recording and summary.")
    p.add_argument("--robots", type=positive_int, default=8, help="number of robots (default: 8)")
    p.add_argument("--steps", type=positive_int, default=1000, help="control steps at 50 Hz (default: 1000)")
    p.add_argument("--seed", type=int, default=0, help="terrain seed (default: 0)")
    p.add_argument("--difficulty", type=unit_float, default=0.5, help="terrain difficulty in [0, 1] (default: 0.5)")
    p.add_argument("--out", default="runs/demo", help="output folder (default: runs/demo)")
    p.add_argument("--walk-robots", type=positive_int, default=4,
                   help="robots of the walking-policy part (default: 4)")
    p.add_argument("--walk-steps", type=int, default=500,
                   help="policy steps of the shipped walking policy in Newton physics; 0 skips it (default: 500)")
    p.add_argument("--headless", action="store_true",
                   help="write the recording and summary only; without it the browser viewer serves them afterwards")
    p.add_argument("--host", default="127.0.0.1", help="viewer address (default: 127.0.0.1, this machine only)")
    p.add_argument("--port", type=int, default=8080, help="viewer port; the next free one if taken (default: 8080)")
    p.add_argument("--exit-after", type=float, default=None, help=argparse.SUPPRESS)  # tests
    add_device(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run the demo and print its summary."""
    device = check_device(parser, args.device)
    from ..demo import DemoConfig, run_demo

    cfg = DemoConfig(robots=args.robots, steps=args.steps, seed=args.seed, difficulty=args.difficulty,
                     device=device, out=args.out, walk_robots=args.walk_robots, walk_steps=args.walk_steps)
    summary = run_demo(cfg)
    print(json.dumps({k: summary[k] for k in ("robots", "steps", "goals_reached", "mean_progress_m",
                                               "perception_steps_per_s", "wall_s", "walk")}), flush=True)
    if args.headless:
        return 0
    from ..viewer.app import Viewer

    viewer = Viewer(host=args.host, port=args.port)
    try:
        viewer.open(args.out)
        print(f"quadwarp demo: viewer at {viewer.url} (Ctrl-C to stop; --headless skips it)", flush=True)
        viewer.serve(exit_after=args.exit_after)
    finally:
        viewer.close()
    return 0
