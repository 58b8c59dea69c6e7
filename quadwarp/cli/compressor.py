"""``quadwarp compressor``: make the terrain-compressor dataset, train the compressor, evaluate a checkpoint."""

from __future__ import annotations

import argparse
import json
import sys

from .common import add_device, check_device, positive_int


def register(sub) -> None:
    """Add ``compressor`` with subcommands ``dataset``, ``train`` and ``eval``."""
    p = sub.add_parser("compressor", help="terrain compressor: LiDAR occupancy grids -> 3-layer maps",
                       description="Simulated-LiDAR dataset, training and evaluation of the terrain compressor.")
    cs = p.add_subparsers(dest="action", metavar="ACTION", required=True)

    d = cs.add_parser("dataset", help="generate (or resume) a dataset of occupancy / 3-layer map pairs")
    d.add_argument("--out", required=True, help="output directory (shards + manifest.json)")
    d.add_argument("--samples", type=positive_int, required=True, help="total pairs, train + test")
    d.add_argument("--robots-per-terrain", type=positive_int, default=32, help="pairs per terrain (default: 32)")
    d.add_argument("--frames", type=positive_int, default=20, help="LiDAR frames accumulated per pair (default: 20)")
    d.add_argument("--points", type=positive_int, default=4000, help="LiDAR rays per frame (default: 4000)")
    d.add_argument("--seed", type=int, default=0, help="seed (default: 0)")
    add_device(d)
    d.set_defaults(run=run_dataset)

    t = cs.add_parser("train", help="train the compressor (runs/compressor/<time>/)")
    t.add_argument("--data", required=True, help="dataset directory")
    t.add_argument("--epochs", type=positive_int, default=30, help="epochs (default: 30)")
    t.add_argument("--batch-size", type=positive_int, default=256, help="batch size (default: 256)")
    t.add_argument("--width", type=positive_int, default=64, help="UNet width (default: 64)")
    t.add_argument("--stem", choices=("none", "1x1"), default="none",
                   help="first layer: none (3x3 block from the height bins, the shipped net) or 1x1 (1x1 conv "
                        "bins -> width first; the fast variant) (default: none)")
    t.add_argument("--device", default="cpu", help="torch device: cpu or cuda (default: cpu)")
    t.add_argument("--out", default="runs/compressor", help="run root (default: runs/compressor)")
    t.add_argument("--seed", type=int, default=0, help="seed (default: 0)")
    t.add_argument("--val-fraction", type=float, default=0.05,
                   help="train terrains held out to pick best.pt (default: 0.05; 0: best.pt is the last epoch)")
    t.set_defaults(run=run_train)

    e = cs.add_parser("eval", help="evaluate a checkpoint; prints JSON")
    e.add_argument("checkpoint", help="checkpoint file (.pt)")
    e.add_argument("--data", required=True, help="dataset directory")
    e.add_argument("--device", default="cpu", help="torch device: cpu or cuda (default: cpu)")
    e.add_argument("--precision", nargs="+", choices=("fp32", "bf16", "auto"), default=None,
                   help="inference precisions, each timed and used for the errors; the first fills the top-level "
                        "keys (default: bf16 fp32 on CUDA, fp32 on CPU; auto: bf16 on CUDA, fp32 on CPU)")
    e.add_argument("--timing-batch", type=positive_int, default=4096, help="grids per timed batch (default: 4096)")
    e.add_argument("--cuda-graph", action=argparse.BooleanOptionalAction, default=True,
                   help="on CUDA, replay a CUDA graph captured for the timing batch (default: on)")
    e.add_argument("--channels-last", action=argparse.BooleanOptionalAction, default=True,
                   help="channels_last activations (default: on)")
    e.add_argument("--pad-channels", type=int, default=0,
                   help="zero-pad the input channels to a multiple of this (tensor cores; 0: none, the default)")
    e.add_argument("--compile", action=argparse.BooleanOptionalAction, default=False,
                   help="run the net through torch.compile (default: off)")
    e.set_defaults(run=run_eval)

    f = cs.add_parser("figure", help="occupancy, prediction and truth on crawl, climb and gap scenes (PNG)",
                      description="A figure like the paper's Fig. 8 on terrains from the test seed range: the "
                                  "occupancy side view with true and predicted layers, and every layer from above.")
    f.add_argument("checkpoint", help="checkpoint file (.pt)")
    f.add_argument("--out", default="docs/compressor_fig8.png", help="output PNG (default: docs/compressor_fig8.png)")
    f.add_argument("--seed", type=int, default=0, help="seed of the figure's terrains (default: 0)")
    f.set_defaults(run=run_figure)


def run_dataset(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Generate the dataset."""
    from ..perception.dataset import DatasetConfig, build_dataset
    from ..perception.lidar import LidarSpec

    device = check_device(parser, args.device)
    cfg = DatasetConfig(out=args.out, samples=args.samples, robots_per_terrain=args.robots_per_terrain,
                        frames=args.frames, device=device, seed=args.seed,
                        lidar=LidarSpec(points_per_frame=args.points))
    m = build_dataset(cfg, log=lambda s: print(s, flush=True))
    print(json.dumps({"written": args.out, "train": m["splits"]["train"]["count"],
                      "test": m["splits"]["test"]["count"]}))
    return 0


def run_train(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Train."""
    from ..perception.compressor import TrainConfig, train

    run = train(TrainConfig(data=args.data, out=args.out, epochs=args.epochs, batch_size=args.batch_size,
                            width=args.width, stem=args.stem, device=args.device, seed=args.seed,
                            val_fraction=args.val_fraction),
                log=lambda s: print(s, flush=True))
    print(json.dumps({"run": str(run), "checkpoint": str(run / "best.pt")}))
    return 0


def run_eval(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Evaluate and print JSON."""
    from ..perception.compressor import evaluate

    result = evaluate(args.checkpoint, args.data, args.device, timing_batch=args.timing_batch,
                      precision=args.precision, cuda_graph=args.cuda_graph, channels_last=args.channels_last,
                      pad_channels=args.pad_channels, compile=args.compile,
                      log=lambda s: print(s, file=sys.stderr, flush=True))
    print(json.dumps(result, indent=1))
    return 0


def run_figure(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Draw the figure."""
    from ..perception.figure import compressor_figure

    print(json.dumps({"written": str(compressor_figure(args.checkpoint, args.out, args.seed))}))
    return 0
