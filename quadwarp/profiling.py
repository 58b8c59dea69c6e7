"""``StageTimer``: wall-clock seconds per named stage of a step loop, free when disabled.

``with timer.stage("physics"): ...`` accumulates the block's seconds and call count under "physics". When the
timer is enabled on a CUDA device it synchronises the device at both edges of a stage, so a stage is charged for
the GPU work it launched (not for what was still queued from before); that serialises the GPU, which is why it
is off by default. Disabled, ``stage`` returns one shared no-op context: no clock read, no sync, no entry.
Stages do not nest: a stage opened inside another is part of the outer one (so stage times add up).
"""

from __future__ import annotations

import contextlib
import sys
import time
from typing import Callable, Iterator

_NO_OP = contextlib.nullcontext()


def device_synchronizer(device) -> Callable[[], None] | None:
    """A function that waits for all work queued on ``device`` (torch and Warp), or None on the CPU (eager)."""
    name = str(device)
    if not name.startswith("cuda"):
        return None
    import torch
    import warp as wp

    # a torch-only caller (the compressor's timing) has not started Warp's runtime yet; init is idempotent, and
    # its banner goes to stderr so that commands printing JSON on stdout stay parseable
    with contextlib.redirect_stdout(sys.stderr):
        wp.init()

    def sync() -> None:
        torch.cuda.synchronize(name)
        wp.synchronize_device(name)

    return sync


class Clock:
    """Seconds of a block, with the device synchronised at both ends (so queued GPU work is counted)."""

    def __init__(self, device):
        self._sync = device_synchronizer(device) or (lambda: None)

    def __call__(self, fn: Callable[[], object], repeat: int) -> float:
        self._sync()
        t0 = time.perf_counter()
        for _ in range(repeat):
            fn()
        self._sync()
        return time.perf_counter() - t0


class StageTimer:
    """Seconds and calls per stage name. ``seconds`` / ``calls``: {stage: total}, in first-seen order."""

    def __init__(self, enabled: bool = False, device=None, clock: Callable[[], float] = time.perf_counter,
                 sync: Callable[[], None] | None = None):
        self.enabled = enabled
        self.clock = clock
        self.sync = sync if sync is not None else (device_synchronizer(device) if device is not None else None)
        self.seconds: dict[str, float] = {}
        self.calls: dict[str, int] = {}
        self._open = False

    def stage(self, name: str):
        """A context manager charging its block to ``name`` (a shared no-op when disabled or nested)."""
        if not self.enabled or self._open:
            return _NO_OP
        return self._timed(name)

    @contextlib.contextmanager
    def _timed(self, name: str) -> Iterator[None]:
        if self.sync is not None:
            self.sync()
        self._open = True
        t0 = self.clock()
        try:
            yield
        finally:
            if self.sync is not None:
                self.sync()
            dt = self.clock() - t0
            self._open = False
            self.seconds[name] = self.seconds.get(name, 0.0) + dt
            self.calls[name] = self.calls.get(name, 0) + 1

    def reset(self) -> None:
        """Forget every stage's totals."""
        self.seconds.clear()
        self.calls.clear()

    @property
    def total_s(self) -> float:
        """Seconds in all stages together."""
        return sum(self.seconds.values())


def top_kernels(fn: Callable[[], object], device, top: int = 15) -> list[dict]:
    """Run ``fn`` once under ``torch.profiler``; its ``top`` most expensive ops by self time on the device (CUDA
    kernels on a GPU, CPU ops elsewhere): rows of {"kernel", "ms", "share", "calls"}."""
    import torch
    from torch.profiler import ProfilerActivity, profile

    cuda = torch.device(device).type == "cuda"
    sync = device_synchronizer(device) or (lambda: None)
    acts = [ProfilerActivity.CPU] + ([ProfilerActivity.CUDA] if cuda else [])
    sync()
    with profile(activities=acts) as prof:
        fn()
        sync()
    key = "self_device_time_total" if cuda else "self_cpu_time_total"
    events = sorted(prof.key_averages(), key=lambda e: getattr(e, key), reverse=True)
    total = sum(getattr(e, key) for e in events) or 1.0
    return [{"kernel": e.key[:120], "ms": round(getattr(e, key) / 1e3, 4), "share": round(getattr(e, key) / total, 4),
             "calls": e.count} for e in events[:top]]


HOST_READS = frozenset({"item", "tolist", "__bool__", "__int__", "__float__", "__index__", "nonzero", "cpu", "numpy",
                        "masked_select", "unique"})
"""Torch calls that copy a tensor's value to the host: a device sync on CUDA, and illegal while a CUDA graph is being
captured."""
HOST_DATA = frozenset({"tensor", "as_tensor"})
"""Torch calls that make a tensor from host data (Python numbers, lists, arrays): on CUDA a blocking copy to the
device, also illegal during capture. Flagged only when given such data (``as_tensor`` of a tensor is no copy)."""


def host_reads(fn: Callable[[], object], allowed: frozenset[str] | set[str] = frozenset()) -> list[str]:
    """Run ``fn`` and list its torch calls of ``HOST_READS``, and of ``HOST_DATA`` on host data (each with the five
    innermost frames that made it), except those made from inside a function named in ``allowed``. Works on the CPU:
    a loop that reads nothing back there reads nothing back on a GPU either (unless it branches on the device), so
    host syncs are found without one."""
    import traceback

    import torch
    from torch.overrides import TorchFunctionMode

    calls: list[str] = []

    class Probe(TorchFunctionMode):
        def __torch_function__(self, func, types, args=(), kwargs=None):
            name = getattr(func, "__name__", "")
            if name in HOST_READS or (name in HOST_DATA and args and not isinstance(args[0], torch.Tensor)):
                frames = traceback.extract_stack()[:-1]
                if not any(f.name in allowed for f in frames):
                    calls.append(f"{func.__name__}: " + " < ".join(
                        f"{f.filename.rsplit('/', 1)[-1]}:{f.lineno}" for f in frames[-1:-6:-1]))
            return func(*args, **(kwargs or {}))

    with Probe():
        fn()
    return calls
