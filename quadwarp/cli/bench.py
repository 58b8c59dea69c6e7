"""``quadwarp bench``: benchmarks that print JSON lines."""

from __future__ import annotations

import argparse

from .common import add_device, check_device, positive_int


def register(sub) -> None:
    """Add ``bench maps``, ``bench env``, ``bench compressor`` and ``bench terrain``."""
    p = sub.add_parser("bench", help="benchmarks that print JSON lines",
                       description="Benchmarks of the custom kernels against their baselines; one JSON line per case.")
    bsub = p.add_subparsers(dest="bench_command", metavar="TARGET", required=True)
    m = bsub.add_parser("maps", help="multi-layer map kernel vs wp.mesh_query_ray on a BVH",
                        description="Our height-field + box map kernel against BVH ray queries on the same "
                                    "scene's triangles: same columns, same output; ms per batch, columns/s, "
                                    "speedup and the largest difference between the two outputs.")
    add_device(m)
    m.add_argument("--envs", type=positive_int, default=None,
                   help="robots (maps) per batch (default: 4096 on a GPU, 256 on the CPU)")
    m.add_argument("--boxes", type=positive_int, nargs="+", default=None,
                   help="box counts to sweep at constant density (default: 100 1000 10000 on a GPU, 100 1000 on "
                        "the CPU)")
    m.add_argument("--no-nav", action="store_true", help="skip the 3 x 64 x 64 navigation-size map")
    m.add_argument("--no-baseline", action="store_true", help="time only our kernel")
    m.set_defaults(run=run_maps)
    e = bsub.add_parser("env", help="locomotion env throughput: physics, + maps, env step, training iteration",
                        description="Build the locomotion env once, warm it up (kernel compilation, CUDA-graph "
                                    "capture; reported apart), then time physics only, physics + map, the full env "
                                    "step (step_and_maybe_reset, random actions) and a PPO training iteration "
                                    "(collect + update). One JSON line per stage: seconds and env-steps/s.",
                        epilog="On the CPU the defaults are tiny: 4 envs, 10 steps, env.terrain.rows=2 "
                               "env.terrain.cols_per_kind=1 (KEY=VALUE overrides win).")
    e.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="config overrides by dotted path")
    e.add_argument("--config", default=None,
                   help="experiment file (default: configs/locomotion/walk.yaml)")
    e.add_argument("--device", default=None, help="cpu, cuda or cuda:N (default: cuda:0 if present, else cpu)")
    e.add_argument("--num-envs", type=positive_int, default=None,
                   help="parallel robots (default: 4 on the CPU, the config's on a GPU)")
    e.add_argument("--steps", type=positive_int, default=None,
                   help="timed policy steps per stage (default: 10 on the CPU, 200 on a GPU)")
    e.add_argument("--iterations", type=positive_int, default=None,
                   help="timed training iterations (default: 1 on the CPU, 2 on a GPU)")
    e.set_defaults(run=run_env)
    c = bsub.add_parser("compressor", help="terrain-compressor inference time by stem, width and precision",
                        description="Untrained compressors (timing does not depend on the weights) of each stem and "
                                    "width, through the fast inference path (folded BatchNorm, channels_last, "
                                    "cudnn.benchmark) eager and as a CUDA graph, against the plain fp32 model; "
                                    "one JSON line per stem, width and precision (GFLOP, parameters, ms per batch).")
    c.add_argument("--widths", type=positive_int, nargs="+", default=[32, 48, 64], help="widths (default: 32 48 64)")
    c.add_argument("--stems", nargs="+", choices=("none", "1x1"), default=["1x1"], help="stems (default: 1x1)")
    c.add_argument("--precision", nargs="+", choices=("fp32", "bf16", "auto"), default=["auto"],
                   help="precisions (default: auto, bf16 on CUDA, fp32 on the CPU)")
    c.add_argument("--batch", type=positive_int, default=None, help="grids per batch (default: 4096, 64 on the CPU)")
    c.add_argument("--device", default=None, help="torch device: cpu or cuda (default: cuda if present, else cpu)")
    c.add_argument("--no-cuda-graph", action="store_true", help="time eagerly only")
    c.add_argument("--pad-channels", type=int, nargs="+", default=[0],
                   help="zero-pad the input channels to a multiple of each (0: none; default: 0)")
    c.add_argument("--compile", choices=("off", "on", "both"), default="off",
                   help="also (on: only) run the net through torch.compile (default: off)")
    c.add_argument("--profile", type=int, default=0, metavar="TOP",
                   help="add each row's TOP most expensive device kernels of one eager call (default: 0, off)")
    c.set_defaults(run=run_compressor)
    t = bsub.add_parser("terrain", help="terrain build time; enclosure wall mask vs every-sample distances",
                        description="The enclosure tiles' wall mask (each height-field sample paired only with the "
                                    "wall segments near it) against the reference distance from every sample to "
                                    "every segment, on the same random curves (ms a wall, speedup, samples where "
                                    "the masks differ), then the seconds the config's whole terrain takes to build. "
                                    "On the CPU, as the env builds it.")
    t.add_argument("overrides", nargs="*", metavar="KEY=VALUE", help="config overrides by dotted path")
    t.add_argument("--config", default=None, help="experiment file (default: configs/locomotion/climb.yaml)")
    t.add_argument("--walls", type=positive_int, default=50, help="random walls to time (default: 50)")
    t.set_defaults(run=run_terrain)


def run_maps(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run the map benchmark."""
    device = check_device(parser, args.device)
    from ..benchmarks import maps

    maps.main(device, args.envs, tuple(args.boxes) if args.boxes else None, not args.no_nav, not args.no_baseline)
    return 0


def run_env(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run the env benchmark, one JSON line per stage."""
    import json

    device = check_device(parser, args.device) if args.device else None
    from ..benchmarks import env

    for row in env.run(args.config, args.overrides, args.num_envs, device, args.steps, args.iterations):
        print(json.dumps(row), flush=True)
    return 0


def run_compressor(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run the compressor benchmark, one JSON line per stem, width and precision."""
    import json
    import sys

    import torch

    device = args.device or ("cuda" if torch.cuda.is_available() else "cpu")
    if device.startswith("cuda") and not torch.cuda.is_available():
        parser.error(f"--device {device}: CUDA is not available to torch")
    from ..benchmarks import compressor

    batch = args.batch or (4096 if device.startswith("cuda") else 64)
    for row in compressor.run(args.widths, args.stems, args.precision, batch, device, not args.no_cuda_graph,
                              log=lambda s: print(s, file=sys.stderr, flush=True),
                              pad_channels=tuple(args.pad_channels), profile_top=args.profile,
                              compile_modes={"off": (False,), "on": (True,), "both": (False, True)}[args.compile]):
        print(json.dumps(row), flush=True)
    return 0


def run_terrain(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Run the terrain benchmark: the ``walls`` line, then the ``layout`` line."""
    import json

    from ..benchmarks import terrain

    for row in terrain.run(args.config, args.overrides, args.walls):
        print(json.dumps(row), flush=True)
    return 0
