"""CUDA graphs for the env's torch bookkeeping: a few hundred small tensor ops a step replayed as one launch.

A :class:`Captured` wraps a function of no arguments that reads and writes only tensors whose storage stays
put (the env's state buffers, views of the sim's arrays). On a CUDA device its first ``warmup`` calls run eagerly,
the next one captures it into a ``torch.cuda.CUDAGraph`` and replays it, and every later call replays the graph;
the function's return value (tensors allocated during capture, in the graph's private pool) is what each replay
refills. Elsewhere, or when disabled, it simply calls the function. The function must not synchronise with the
host, draw from a generator, or depend on Python state that changes between calls.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

import torch


class Captured:
    """``fn`` run eagerly, or replayed from a CUDA graph on CUDA devices (see the module docstring)."""

    def __init__(self, fn: Callable[[], Any], device: torch.device | str, enabled: bool = True, warmup: int = 2,
                 name: str = ""):
        self.fn, self.name = fn, name or getattr(fn, "__name__", "fn")
        self.enabled = bool(enabled) and torch.device(device).type == "cuda"
        self.warmup = int(warmup)
        self.graph: torch.cuda.CUDAGraph | None = None
        self._calls = 0
        self._out: Any = None

    def __call__(self) -> Any:
        if not self.enabled:
            return self.fn()
        if self.graph is None:
            if self._calls < self.warmup:  # first calls eagerly: lazy init, allocator warm-up
                self._calls += 1
                return self.fn()
            self._capture()
            if self.graph is None:  # capture failed: eager from now on
                return self.fn()
        self.graph.replay()
        return self._out

    def _capture(self) -> None:
        torch.cuda.synchronize()
        graph = torch.cuda.CUDAGraph()
        try:
            with torch.cuda.graph(graph):
                out = self.fn()  # recorded, not run: replay() below runs this call's work
        except RuntimeError as err:  # e.g. an op that syncs with the host: keep going eagerly, say so once
            print(f"quadwarp: CUDA graph capture of {self.name} failed ({err}); running it eagerly",
                  file=sys.stderr)
            self.enabled = False
            torch.cuda.synchronize()
            return
        self.graph, self._out = graph, out
