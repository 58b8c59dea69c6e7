"""A run's training segments: ``segments.jsonl`` in the run folder, one line per ``quadwarp train`` call (a fresh start
or a ``--resume``) with its iterations, wall time and the card it ran on, so how long a policy took to train, and
where, is read from the run itself."""

from __future__ import annotations

import json
import math
import time
from pathlib import Path

import torch

from ..fileio import write_bytes_atomic
from .curves import read_metrics

FILE = "segments.jsonl"


def device_name(device: str) -> str:
    """The card's name for a CUDA device ("NVIDIA H100 80GB HBM3"), else the device string ("cpu")."""
    if str(device).startswith("cuda") and torch.cuda.is_available():
        return torch.cuda.get_device_name(torch.device(device))
    return str(device)


def record_segment(run_dir: str | Path, started: float, from_iteration: int, to_iteration: int, env_steps: int,
                   device: str, num_envs: int, world_size: int = 1) -> Path:
    """Append one segment (``started``: its ``time.time()`` at the start) to ``run_dir/segments.jsonl``; the file is
    rewritten atomically, so a segment cut off mid-write leaves the earlier lines whole."""
    path = Path(run_dir) / FILE
    line = {"started": time.strftime("%Y-%m-%dT%H:%M:%S", time.localtime(started)),
            "seconds": round(time.time() - started, 1), "from_iteration": int(from_iteration),
            "to_iteration": int(to_iteration), "env_steps": int(env_steps), "device": str(device),
            "device_name": device_name(device), "num_envs": int(num_envs), "world_size": int(world_size)}
    old = path.read_bytes() if path.is_file() else b""
    return write_bytes_atomic(path, old + (json.dumps(line) + "\n").encode())


def read_segments(run_dir: str | Path) -> list[dict]:
    """The segments of a run folder, oldest first ([] for a run made before segments were recorded)."""
    path = Path(run_dir) / FILE
    if not path.is_file():
        return []
    out = []
    for i, text in enumerate(path.read_text().splitlines(), 1):
        if text.strip():
            try:
                out.append(json.loads(text))
            except json.JSONDecodeError as err:
                raise ValueError(f"{path}, line {i}: not JSON ({err.msg})") from None
    return out


def training_summary(run_dir: str | Path) -> dict:
    """How long a run trained: per card, its segments' wall seconds and iterations (from ``segments.jsonl``), and
    ``metrics_seconds``, the collection + update time of every iteration in ``metrics.csv`` (also for runs older
    than the segment log, whose cards it cannot name)."""
    cols = read_metrics(run_dir)
    pairs = zip(cols.get("collection_s", []), cols.get("learn_s", []))
    per_iter = [c + u for c, u in pairs if not (math.isnan(c) or math.isnan(u))]
    by_device: dict[str, dict] = {}
    segments = read_segments(run_dir)
    for s in segments:
        d = by_device.setdefault(s["device_name"], {"segments": 0, "seconds": 0.0, "iterations": 0})
        d["segments"] += 1
        d["seconds"] = round(d["seconds"] + s["seconds"], 1)
        d["iterations"] += s["to_iteration"] - s["from_iteration"]
    return {"iterations": int(cols["iteration"][-1]), "env_steps": int(cols["env_steps"][-1]),
            "metrics_seconds": round(sum(per_iter), 1), "segments": len(segments), "by_device": by_device}
