"""Learning curves of a run folder (``metrics.csv``) as one PNG."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

DEFAULT_COLUMNS = ("mean_return", "mean_episode_length", "env/episode/rew_track_lin_vel_xy", "env/terrain_level",
                   "steps_per_s")


def robust_limits(values: list[float], q: float = 0.05) -> tuple[float, float] | None:
    """y-limits: the ``q``..``1 - q`` quantiles of the finite values widened by twice their spread, or None when every value
    fits inside them anyway (a few outliers, e.g. an episode whose physics blew up, must not flatten the curve)."""
    v = np.asarray(values, dtype=float)
    v = v[np.isfinite(v)]
    if v.size < 20:
        return None
    lo, hi = np.quantile(v, [q, 1.0 - q])
    pad = 2.0 * (hi - lo) or 1.0
    lo, hi = lo - pad, hi + pad
    return None if v.min() >= lo and v.max() <= hi else (float(lo), float(hi))


def read_metrics(run: str | Path) -> dict[str, list[float]]:
    """The numeric columns of ``run/metrics.csv`` (empty cells as NaN)."""
    path = Path(run) / "metrics.csv" if Path(run).is_dir() else Path(run)
    if not path.is_file():
        raise FileNotFoundError(path)
    with path.open() as f:
        rows = list(csv.DictReader(f))
    if not rows:
        raise ValueError(f"{path}: no rows yet")
    cols: dict[str, list[float]] = {}
    for name in rows[0]:
        try:
            cols[name] = [float(r[name]) if r.get(name) not in (None, "") else float("nan") for r in rows]
        except ValueError:
            continue
    return cols


def plot_curves(run: str | Path, out: str | Path | None = None, columns: tuple[str, ...] = DEFAULT_COLUMNS) -> Path:
    """Plot ``columns`` of a run against env-steps into one PNG (default ``<run>/learning_curve.png``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = read_metrics(run)
    shown = [c for c in columns if c in cols]
    if not shown:
        raise ValueError(f"none of the columns {list(columns)} is in the metrics (have: {', '.join(cols)})")
    x = cols.get("env_steps") or cols["iteration"]
    fig, axes = plt.subplots(1, len(shown), figsize=(4.2 * len(shown), 3.2), squeeze=False)
    for ax, name in zip(axes[0], shown):
        ax.plot(x, cols[name], lw=1.5)
        title = name
        lim = robust_limits(cols[name])
        if lim is not None:  # outliers clipped to the frame, marked and counted in the title
            y = np.asarray(cols[name], dtype=float)
            out_idx = np.flatnonzero((y < lim[0]) | (y > lim[1]))
            ax.plot(np.asarray(x)[out_idx], np.clip(y[out_idx], *lim), "v", color="tab:red", ms=4)
            ax.set_ylim(*lim)
            title = f"{name} ({out_idx.size} outliers clipped)"
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("env steps" if "env_steps" in cols else "iteration")
        ax.grid(alpha=0.3)
    fig.suptitle(str(Path(run).name), fontsize=10)
    fig.tight_layout()
    path = Path(out) if out else (Path(run) if Path(run).is_dir() else Path(run).parent) / "learning_curve.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
