"""``quadwarp bench terrain``: how long an experiment's terrain takes to build, and the enclosure walls' sample mask
(``generators._polyline_mask``: each sample paired only with the segments near it) against the reference
``_polyline_distance`` (every sample against every segment, as the walls were built before) on the same curves.

Lines: ``walls`` (``walls`` random closed curves, as ``enclosure`` draws them, on one tile's grid at the config's
resolution: ms a wall each way, the speedup, and the samples where the two masks differ, 0 when they agree) and
``layout`` (the config's ``curriculum_layout``: seconds, tiles, height-field samples, boxes).
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import Iterator

import numpy as np

CLIMB = Path(__file__).resolve().parents[2] / "configs" / "locomotion" / "climb.yaml"
"""Default experiment file (climb: half its tiles are enclosures)."""


def walls(tile_size_m: float, resolution: float, count: int, seed: int = 0) -> dict:
    """Both wall masks on ``count`` random curves of an enclosure tile's grid: ms a wall, speedup, differences."""
    from ..terrain import generators as gen

    g = gen._grid((tile_size_m, tile_size_m), resolution)
    q = g.points
    rng = np.random.default_rng(seed)
    limit = min(g.half) * g.resolution - 0.3
    ref_s = ours_s = 0.0
    differ = 0
    for _ in range(count):
        _, unit = gen._closed_curve(rng)
        width = rng.uniform(0.25, 0.8)
        pts = rng.uniform(0.8, max(0.8, limit - width)) / np.max(np.linalg.norm(unit, axis=1)) * unit
        t0 = time.perf_counter()
        ref = gen._polyline_distance(pts, q) <= 0.5 * width
        t1 = time.perf_counter()
        ours = gen._polyline_mask(pts, g, 0.5 * width)
        t2 = time.perf_counter()
        ref_s, ours_s, differ = ref_s + t1 - t0, ours_s + t2 - t1, differ + int(np.count_nonzero(ref != ours))
    return {"bench": "terrain", "case": "walls", "walls": count, "samples": int(q.shape[0]),
            "resolution_m": resolution, "reference_ms": round(1e3 * ref_s / count, 3),
            "ours_ms": round(1e3 * ours_s / count, 3), "speedup": round(ref_s / ours_s, 2), "samples_differing": differ}


def run(config: str | Path | None, overrides: list[str], count: int, seed: int = 0) -> Iterator[dict]:
    """The ``walls`` line, then the ``layout`` line of ``config`` (default climb.yaml) with ``overrides``."""
    from ..learn.train import resolve

    t = resolve(config or CLIMB, overrides, device="cpu").env.terrain
    yield walls(t.tile_size_m, t.resolution, count, seed)
    t0 = time.perf_counter()
    scene = t.layout()
    yield {"bench": "terrain", "case": "layout", "config": str(config or CLIMB.relative_to(CLIMB.parents[2])),
           "kinds": list(t.kinds), "tiles": t.rows * len(t.kinds) * t.cols_per_kind, "resolution_m": t.resolution,
           "samples": int(scene.heightfield.heights.size), "boxes": len(scene.boxes),
           "seconds": round(time.perf_counter() - t0, 3)}
