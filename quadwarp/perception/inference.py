"""The terrain compressor's inference path, shared by ``quadwarp compressor eval`` and the env's perceived map.

``FastCompressor(model, device, precision)`` runs a trained compressor with BatchNorm folded into the convs
(``fold_batchnorm``), channels_last activations, bf16 on request (``precision``), ``cudnn.benchmark``, optionally
``torch.compile`` (``compile``) and, after ``capture(static_input)``, one CUDA graph replay per call for that batch.
On CPU everything runs eagerly.
"""

from __future__ import annotations

import contextlib
import copy
from collections.abc import Callable

import torch
from torch import nn
from torch.nn.utils.fusion import fuse_conv_bn_eval

PRECISIONS = ("auto", "fp32", "bf16")
"""Inference precisions; "auto" is bf16 on CUDA and fp32 elsewhere."""


def resolve_precision(precision: str, device: torch.device) -> str:
    """"fp32" or "bf16" for ``precision`` on ``device`` ("auto": bf16 on CUDA, fp32 elsewhere)."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {PRECISIONS}, got {precision!r}")
    if precision == "auto":
        return "bf16" if device.type == "cuda" else "fp32"
    return precision


def precision_context(device: torch.device, precision: str):
    """Autocast for ``precision`` "bf16" (CUDA or CPU), or nothing for "fp32"."""
    if precision not in ("fp32", "bf16"):
        raise ValueError(f"precision must be fp32 or bf16, got {precision!r}")
    if precision == "fp32":
        return contextlib.nullcontext()
    # no weight-cast cache: cached casts must not outlive a CUDA graph capture
    return torch.autocast(device_type=device.type, dtype=torch.bfloat16, cache_enabled=False)


def fold_batchnorm(model: nn.Module) -> nn.Module:
    """A copy of ``model`` in eval mode where every BatchNorm2d that directly follows a Conv2d in an
    ``nn.Sequential`` is folded into that conv's weight and bias (and replaced by ``nn.Identity``); ``model`` is
    left as it is. The copy computes what ``model.eval()`` does, up to float rounding."""
    fused = copy.deepcopy(model).eval()
    for seq in fused.modules():
        if not isinstance(seq, nn.Sequential):
            continue
        for i in range(len(seq) - 1):
            conv, bn = seq[i], seq[i + 1]
            if isinstance(conv, nn.Conv2d) and isinstance(bn, nn.BatchNorm2d) and bn.track_running_stats:
                seq[i], seq[i + 1] = fuse_conv_bn_eval(conv, bn), nn.Identity()
    return fused


def pad_first_conv(model: nn.Module, multiple: int) -> tuple[int, int]:
    """Give ``model``'s first Conv2d zero weights for extra input channels, up to a multiple of ``multiple`` (tensor
    cores want channel counts in multiples of 8; the 100 height bins are not), in place; its output is unchanged for
    inputs whose extra channels are 0. Returns (input channels, padded input channels)."""
    conv = next((m for m in model.modules() if isinstance(m, nn.Conv2d)), None)
    if conv is None:
        raise ValueError("pad_first_conv: the model has no Conv2d")
    cin = conv.in_channels
    if multiple < 0:
        raise ValueError(f"pad_channels must be >= 0, got {multiple}")
    padded = -(-cin // multiple) * multiple if multiple > 1 else cin
    if padded != cin:
        if conv.groups != 1:
            raise ValueError("pad_first_conv: the first Conv2d is grouped")
        w = conv.weight.data
        conv.weight = nn.Parameter(torch.cat([w, w.new_zeros(w.shape[0], padded - cin, *w.shape[2:])], dim=1))
        conv.in_channels = padded
    return cin, padded


class FastCompressor:
    """A compressor for inference only: called on occupancy (B, bins, nx, ny) (uint8 or float, 0/1), returns the
    layers (B, layers, nx, ny) float32, contiguous. After ``capture`` the batch it was given replays a CUDA graph
    and returns the graph's static output, overwritten by the next call (copy it to keep it). ``pad_channels`` > 1
    zero-pads the input channels to a multiple of it (``pad_first_conv``)."""

    def __init__(self, model: nn.Module, device: str | torch.device, precision: str = "auto",
                 channels_last: bool = True, pad_channels: int = 0, compile: bool = False):
        self.device = torch.device(device)
        if self.device.type == "cuda" and self.device.index is None:
            self.device = torch.device("cuda", torch.cuda.current_device())  # compare equal to tensors' devices
        self.precision = resolve_precision(precision, self.device)
        """"fp32" or "bf16": the dtype of weights and activations."""
        self.dtype = torch.bfloat16 if self.precision == "bf16" else torch.float32
        self.memory_format = torch.channels_last if channels_last else torch.contiguous_format
        m = fold_batchnorm(model).to(self.device)
        self.in_channels, self.padded_channels = pad_first_conv(m, pad_channels)
        self._padded: torch.Tensor | None = None  # zero-padded input buffer when the input channels are padded
        # cast once instead of letting autocast re-cast the weights on every call
        self.model = m.to(dtype=self.dtype, memory_format=self.memory_format)
        for p in self.model.parameters():
            p.requires_grad_(False)
        self.compiled = compile
        """Whether the net runs through ``torch.compile`` (TorchInductor: fused pooling, upsampling, concatenation
        and activations; compiled on the first call)."""
        self._net = torch.compile(self.model, dynamic=False) if compile else self.model
        if self.device.type == "cuda":
            torch.backends.cudnn.benchmark = True  # fixed shapes: let cuDNN time its algorithms once
        self.graph: torch.cuda.CUDAGraph | None = None
        """The captured CUDA graph, or None (eager)."""
        self._static_in: torch.Tensor | None = None
        self._static_out: torch.Tensor | None = None

    def optimizations(self) -> dict:
        """What this path does, for reports."""
        return {"eval_mode": True, "fold_batchnorm": True, "channels_last": self.memory_format == torch.channels_last,
                "input_channels": self.padded_channels, "torch_compile": self.compiled,
                "precision": self.precision, "cudnn_benchmark": bool(torch.backends.cudnn.benchmark),
                "tf32": self.precision == "fp32" and self.device.type == "cuda" and torch.backends.cudnn.allow_tf32,
                "cuda_graph": self.graph is not None,
                "cuda_graph_batch": None if self._static_in is None else int(self._static_in.shape[0])}

    @torch.no_grad()
    def eager(self, occ: torch.Tensor) -> torch.Tensor:
        """The prediction without the CUDA graph."""
        if self.padded_channels != self.in_channels:  # into the zero-padded buffer (its extra channels stay 0)
            b, _, h, w = occ.shape
            if self._padded is None or self._padded.shape != (b, self.padded_channels, h, w):
                self._padded = torch.zeros(b, self.padded_channels, h, w, device=self.device, dtype=self.dtype
                                           ).to(memory_format=self.memory_format)
            self._padded[:, :self.in_channels].copy_(occ)
            x = self._padded
        else:
            x = occ.to(device=self.device, dtype=self.dtype, memory_format=self.memory_format)
        with precision_context(self.device, self.precision):
            y = self._net(x)
        return y.to(dtype=torch.float32, memory_format=torch.contiguous_format)

    @torch.no_grad()
    def capture(self, static_input: torch.Tensor, log: Callable[[str], None] = print) -> bool:
        """Capture one CUDA graph reading ``static_input`` (kept by reference: a caller that refills it in place,
        like the env's occupancy buffer, skips the copy); calls with that shape and dtype then replay it. Returns
        whether capture worked; on CPU, or if capture fails (logged), calls stay eager."""
        if self.device.type != "cuda":
            return False
        if static_input.device != self.device:
            raise ValueError(f"static_input is on {static_input.device}, the model on {self.device}")
        try:
            side = torch.cuda.Stream(self.device)
            side.wait_stream(torch.cuda.current_stream(self.device))
            with torch.cuda.stream(side):  # warm-up (cuDNN benchmarking) off the capture
                for _ in range(3):
                    self.eager(static_input)
            torch.cuda.current_stream(self.device).wait_stream(side)
            graph = torch.cuda.CUDAGraph()
            with torch.cuda.graph(graph):
                out = self.eager(static_input)
        except Exception as e:  # RuntimeError, or a compile error of torch.compile's backend
            log(f"[compressor] CUDA graph capture failed, running eagerly: {e}")
            self.graph = self._static_in = self._static_out = None
            return False
        self.graph, self._static_in, self._static_out = graph, static_input, out
        return True

    def __call__(self, occ: torch.Tensor) -> torch.Tensor:
        s = self._static_in
        if self.graph is None or occ.shape != s.shape or occ.dtype != s.dtype or occ.device != s.device:
            return self.eager(occ)
        if occ.data_ptr() != s.data_ptr() or occ.stride() != s.stride():
            s.copy_(occ)
        self.graph.replay()
        return self._static_out


def inference_ms(predict: Callable[[torch.Tensor], torch.Tensor], x: torch.Tensor, repeats: int = 10,
                 warmup: int = 3) -> float:
    """Mean time [ms] of ``predict(x)`` after ``warmup`` calls (``profiling.Clock``: synchronised on CUDA)."""
    from ..profiling import Clock

    clock = Clock(x.device)
    with torch.no_grad():
        clock(lambda: predict(x), warmup)
        return clock(lambda: predict(x), repeats) / repeats * 1e3
