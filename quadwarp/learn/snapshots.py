"""Policy snapshots of a run's full checkpoints, small enough to bring home from the GPU machine and evaluate each.

A run saves ``checkpoints/model_<it>.pt`` every ``ppo.save_interval`` iterations (networks, optimizer, RNG and env
state, ~7 MB), but only its newest policy comes home with a segment. Along one run the skill can come and go (the
climb run of 2026-12-24 crossed 31/100 at 0.45 m with contacts allowed at iteration 8243 and 1/100 at 8750), so
``experiments/gpu/train_segment.sh`` turns the segment's checkpoints into ``policy_<it>.pt`` (the networks, counts,
config and the curriculum rows: what ``policy.pt`` holds, ~2 MB) and brings them home beside the run:

    python -m quadwarp.learn.snapshots --every 100 --out ~/snap/climb/snapshots RUN/checkpoints/model_*.pt

A snapshot evaluates like any policy (``quadwarp eval skills policy_8200.pt``) and is kept with ``python -m
quadwarp.learn.keep RUN checkpoints/climb --policy RUN/snapshots/policy_8200.pt``.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import torch

from ..fileio import atomic_torch_save
from .checkpoint import policy_of, saved_curriculum

_MODEL = re.compile(r"model_(\d+)\.pt")


def model_iteration(path: str | Path) -> int | None:
    """The iteration in a ``model_<it>.pt`` file name; None for any other name (``latest.pt``, ``policy.pt``)."""
    m = _MODEL.fullmatch(Path(path).name)
    return int(m.group(1)) if m else None


def snapshot(path: str | Path) -> dict:
    """The ``policy.pt`` of one full checkpoint: its networks and counts, and the curriculum rows its env saved."""
    ckpt = torch.load(path, map_location="cpu", weights_only=True)
    try:
        return policy_of(ckpt, saved_curriculum(ckpt))
    except ValueError as err:
        raise ValueError(f"{path}: {err}") from None


def write_snapshots(files: list[str | Path], every: int, out: str | Path) -> list[Path]:
    """``policy_<it>.pt`` in ``out`` for each ``model_<it>.pt`` of ``files`` whose iteration is a multiple of
    ``every``, in iteration order (each written atomically; other names are skipped). Returns the files written."""
    if every < 1:
        raise ValueError(f"--every must be a positive number of iterations, got {every}")
    picked = sorted((it, Path(f)) for f in files if (it := model_iteration(f)) is not None and it % every == 0)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    return [atomic_torch_save(snapshot(path), out / f"policy_{it}.pt") for it, path in picked]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m quadwarp.learn.snapshots", description=__doc__.splitlines()[0])
    p.add_argument("files", nargs="*", help="full checkpoints, checkpoints/model_<it>.pt (others are skipped)")
    p.add_argument("--every", type=int, default=100, help="keep iterations that are multiples of this (default 100)")
    p.add_argument("--out", required=True, help="folder for policy_<it>.pt")
    args = p.parse_args(argv)
    try:
        written = write_snapshots(args.files, args.every, args.out)
    except (FileNotFoundError, ValueError) as err:
        print(f"snapshots: {err}", file=sys.stderr)
        return 2
    print(json.dumps({"written": [str(w) for w in written], "every": args.every}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
