"""Terrain-compressor inference time by architecture: untrained nets (timing does not depend on the weights) of each
stem and width, through ``FastCompressor`` at each precision, eager and as a CUDA graph, against the plain model.

One JSON row per (stem, width, precision): GFLOP per batch (2 x conv multiply-adds), parameters, ms per batch.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterator

import torch
from torch import nn

from ..perception.compressor import TerrainCompressor
from ..perception.inference import FastCompressor, inference_ms


def conv_macs(model: nn.Module, shape: tuple[int, ...]) -> int:
    """Multiply-adds of every Conv2d of ``model`` for one input of ``shape`` (C, H, W)."""
    macs = [0]

    def hook(m: nn.Conv2d, _inp, out: torch.Tensor) -> None:
        macs[0] += out.numel() * (m.in_channels // m.groups) * m.kernel_size[0] * m.kernel_size[1]

    handles = [m.register_forward_hook(hook) for m in model.modules() if isinstance(m, nn.Conv2d)]
    try:
        with torch.no_grad():
            model(torch.zeros(1, *shape, device=next(model.parameters()).device))
    finally:
        for h in handles:
            h.remove()
    return macs[0]


def run(widths: list[int], stems: list[str], precisions: list[str], batch: int, device: str,
        cuda_graph: bool = True, shape: tuple[int, int, int] = (100, 20, 10), log=print,
        pad_channels: tuple[int, ...] = (0,), profile_top: int = 0, compile_modes: tuple[bool, ...] = (False,)
        ) -> Iterator[dict]:
    """Rows of the benchmark, one per (stem, width, pad_channels, precision, compile); ``plain_fp32_ms``: the eval-mode
    model as trained (nothing folded, NCHW; cudnn.benchmark is on from the first ``FastCompressor`` on).
    ``profile_top`` > 0 adds each row's most expensive device kernels of one eager call (``top_kernels``)."""
    from ..profiling import top_kernels

    dev = torch.device(device)
    repeats = 50 if dev.type == "cuda" else 3
    x = (torch.rand(batch, *shape, device=dev) < 0.02).to(torch.uint8)
    name = torch.cuda.get_device_name(dev) if dev.type == "cuda" else "cpu"
    for stem in stems:
        for width in widths:
            torch.manual_seed(0)
            net = TerrainCompressor(bins=shape[0], width=width, stem=stem).to(dev).eval()
            common = {"device": name, "stem": stem, "width": width, "batch": batch,
                      "gflop": round(2 * conv_macs(net, shape) * batch / 1e9, 3),
                      "params": sum(p.numel() for p in net.parameters()),
                      "plain_fp32_ms": inference_ms(net, x, repeats)}
            for pad, precision, compiled in itertools.product(pad_channels, precisions, compile_modes):
                fast = FastCompressor(net, dev, precision, pad_channels=pad, compile=compiled)
                try:
                    row = {**common, "precision": fast.precision, "eager_ms": inference_ms(fast.eager, x, repeats)}
                except Exception as err:  # torch.compile's backend can fail where eager works
                    yield {**common, "precision": fast.precision, "optimizations": fast.optimizations(),
                           "error": f"{type(err).__name__}: {str(err)[:300]}"}
                    continue
                if profile_top > 0:
                    row["top_kernels"] = top_kernels(lambda f=fast: f.eager(x), dev, profile_top)
                if cuda_graph and fast.capture(x, log):
                    row["graph_ms"] = inference_ms(fast, x, repeats)
                row["optimizations"] = fast.optimizations()
                yield row
