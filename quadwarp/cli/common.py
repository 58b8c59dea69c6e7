"""Argument types and helpers shared by the subcommands."""

from __future__ import annotations

import argparse
import math


def _number(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0."""
    value = _number(text)
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def finite_float(text: str) -> float:
    """argparse type: a finite number."""
    value = _number(text)
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
    return value


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected an integer >= 1, got {text!r}")
    return value


def unit_float(text: str) -> float:
    """argparse type: a number in [0, 1]."""
    value = finite_float(text)
    if not 0.0 <= value <= 1.0:
        raise argparse.ArgumentTypeError(f"expected a number in [0, 1], got {text!r}")
    return value


def add_device(parser: argparse.ArgumentParser, default: str = "cpu") -> None:
    """Add ``--device``: a Warp device name."""
    parser.add_argument("--device", default=default,
                        help=f"Warp device to run kernels on: cpu, cuda or cuda:N (default: {default})")


def check_device(parser: argparse.ArgumentParser, device: str) -> str:
    """The device if Warp has it, else a usage error naming the devices there are."""
    import warp as wp

    names = [d.alias for d in wp.get_devices()]
    if device == "cuda" and any(n.startswith("cuda") for n in names):
        return "cuda:0"
    if device not in names:
        parser.error(f"argument --device: no Warp device {device!r} here (have: {', '.join(names)})")
    return device
