"""What ``quadwarp view`` was pointed at: a scene file, a recording, or a run folder."""

from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np


@dataclass
class ViewSource:
    """The files to show; any of them may be missing."""

    scene: Path | None = None
    """Scene JSON file (when none, the recording's own scene is used)."""
    recording: Path | None = None
    """Recording ``.npz`` (the newest one of a run folder)."""
    metrics: Path | None = None
    """A run folder's ``metrics.csv``."""
    run_dir: Path | None = None
    """The run folder, when one was given."""
    recordings: tuple[Path, ...] = ()
    """Every recording of a run folder, oldest first (``recordings/*.npz``, ``recording.npz`` and
    ``*/recording.npz``, e.g. the demo's ``walk/recording.npz``); ``recording`` is the one shown first."""


def resolve_source(path: str | Path) -> ViewSource:
    """Classify ``path`` (scene .json, recording .npz or run folder); raises FileNotFoundError or ValueError."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(2, "No such file or folder", str(path))
    if path.is_dir():
        recs = sorted(path.glob("recordings/*.npz"), key=lambda p: (p.stat().st_mtime, p.name))
        first = recs[-1] if recs else None
        if (path / "recording.npz").is_file():  # the demo's output folder
            first = first or path / "recording.npz"
            recs.append(path / "recording.npz")
        recs += sorted(path.glob("*/recording.npz"))
        scene = path / "scene.json"
        metrics = path / "metrics.csv"
        src = ViewSource(scene=scene if scene.is_file() else None, recording=first or (recs[0] if recs else None),
                         metrics=metrics if metrics.is_file() else None, run_dir=path, recordings=tuple(recs))
        if src.scene is None and src.recording is None and src.metrics is None:
            raise ValueError(f"{path}: a run folder needs metrics.csv, recordings/*.npz, recording.npz or "
                             "scene.json; found none")
        return src
    if path.suffix == ".json":
        return ViewSource(scene=path)
    if path.suffix == ".npz":
        return ViewSource(recording=path)
    raise ValueError(f"{path}: expected a scene (.json), a recording (.npz) or a run folder")


def read_metrics(path: str | Path) -> dict[str, np.ndarray]:
    """Numeric columns of a metrics CSV (``iteration`` first when present); non-numeric cells become NaN."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows:
        raise ValueError(f"{path}: empty metrics file (needs a header row)")
    header, body = rows[0], [r for r in rows[1:] if r]
    cols: dict[str, np.ndarray] = {}
    for k, name in enumerate(header):
        vals = []
        for r in body:
            try:
                vals.append(float(r[k]))
            except (ValueError, IndexError):
                vals.append(np.nan)
        arr = np.array(vals, np.float64)
        if len(arr) and np.isfinite(arr).any():
            cols[name] = arr
        elif not len(arr):
            cols[name] = arr
    if "iteration" not in cols:
        cols = {"iteration": np.arange(len(body), dtype=np.float64), **cols}
    return {"iteration": cols.pop("iteration"), **cols}
