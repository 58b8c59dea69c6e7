"""The terrain curriculum (as in legged_gym): a grid of skill tiles, difficulty growing along the rows.

Rows run along world x, columns along y. Tile (row, col) covers x in [x0 + row * T, x0 + (row + 1) * T] and
y in [y0 + col * T, y0 + (col + 1) * T] with (x0, y0) = (border, border) and T the tile size; the height field
starts at (0, 0) and adds a flat border around the grid.
"""

from __future__ import annotations

import inspect
import math
from typing import Any

import numpy as np

from .registry import GENERATORS, TILE_KINDS, generate
from .scene import Boxes, HeightField, Scene


def tile_seed(seed: int, row: int, col: int) -> int:
    """The generator seed of tile (row, col) of a curriculum built with ``seed``."""
    return int(np.random.SeedSequence([int(seed), int(row), int(col)]).generate_state(1)[0])


def curriculum_layout(kinds: list[str], rows: int, cols_per_kind: int = 1, tile_size_m: float = 8.0,
                      resolution: float = 0.1, seed: int = 0, border_m: float = 2.0,
                      tile_params: dict[str, dict[str, Any]] | None = None) -> Scene:
    """One scene of rows x (len(kinds) * cols_per_kind) tiles; row r has difficulty r / (rows - 1) (0 for one row)
    and column c the kind ``kinds[c % len(kinds)]``, built with that kind's keywords in ``tile_params`` (as
    ``{"boxes_climb": {"top_max_m": 0.6}}``; a ValueError names a kind not in ``kinds`` or a keyword its generator
    does not take).

    All tiles are stitched into one height field (neighbours share their edge samples) and their boxes are moved
    into place. ``spawns`` holds each tile's centre start point in row-major order; ``meta["tiles"]`` records
    rows, cols, kinds (per column), tile_size_m, difficulty (per row), border_m, origin_m (corner of tile (0, 0)),
    seeds and each tile's own meta (row-major).
    """
    bad = [k for k in kinds if k not in TILE_KINDS]
    if not kinds or bad:
        raise ValueError(f"curriculum kinds must be a non-empty list of {', '.join(TILE_KINDS)}; got {kinds!r}")
    if rows < 1 or cols_per_kind < 1:
        raise ValueError(f"rows and cols_per_kind must be >= 1, got {rows} and {cols_per_kind}")
    tile_params = dict(tile_params or {})
    for kind, params in tile_params.items():
        if kind not in kinds:
            raise ValueError(f"tile_params names {kind!r}, which is not one of the curriculum kinds {list(kinds)}")
        takes = inspect.signature(GENERATORS[kind]).parameters
        bad = [k for k in params if k not in takes or k in ("difficulty", "seed", "size_m", "resolution")]
        if bad:
            raise ValueError(f"tile_params.{kind}: {GENERATORS[kind].__name__} takes no keyword {bad[0]!r}")
    cols = len(kinds) * cols_per_kind
    r = float(resolution)
    n = 2 * max(1, int(np.floor(tile_size_m / (2 * r) + 0.5)))  # cells a tile, even so the centre is a sample
    b = int(np.ceil(border_m / r - 1e-9))
    size, border = n * r, b * r
    heights = np.zeros((rows * n + 2 * b + 1, cols * n + 2 * b + 1), np.float32)
    difficulty = [row / (rows - 1) if rows > 1 else 0.0 for row in range(rows)]
    col_kinds = [kinds[c % len(kinds)] for c in range(cols)]
    parts, spawns, seeds, metas = [], [], [], []
    for row in range(rows):
        for col in range(cols):
            s = tile_seed(seed, row, col)
            tile = generate(col_kinds[col], difficulty[row], s, size_m=(size, size), resolution=r,
                            **tile_params.get(col_kinds[col], {}))
            i, j = b + row * n, b + col * n
            heights[i:i + n + 1, j:j + n + 1] = tile.heightfield.heights
            offset = np.array([border + (row + 0.5) * size, border + (col + 0.5) * size, 0.0], np.float32)
            if len(tile.boxes):
                t = tile.boxes
                parts.append(Boxes(t.center + offset, t.half_extents, t.quat, t.kind, t.augmentation, t.section))
            spawns.append(tile.spawns[0] + offset)
            seeds.append(s)
            metas.append(tile.meta)
    meta = {"kind": "curriculum", "seed": int(seed), "resolution_m": r,
            "tiles": {"rows": rows, "cols": cols, "kinds": col_kinds, "tile_size_m": size, "difficulty": difficulty,
                      "border_m": border, "origin_m": [border, border], "seeds": seeds, "tile_meta": metas}}
    return Scene(HeightField((0.0, 0.0), r, heights), Boxes.concat(parts), spawns=np.array(spawns), meta=meta)


ROBOT_RADIUS_M = 0.35
"""Horizontal reach of a standing Go2 from its base (feet, head) [m], for keeping spawns off obstacles."""


DEMOTE_BY = ("path", "net")


def commanded_step(lin_vel_xy, yaw, dt: float):
    """(N, 2) the world-frame displacement that base-frame velocity commands ``lin_vel_xy`` (N, 2) ask for over
    ``dt`` at base yaw ``yaw`` (N,): what ``curriculum.demote_by="net"`` sums over an episode. Torch tensors."""
    import torch

    c, s = torch.cos(yaw), torch.sin(yaw)
    vx, vy = lin_vel_xy[:, 0], lin_vel_xy[:, 1]
    return torch.stack((c * vx - s * vy, s * vx + c * vy), dim=1) * dt


def curriculum_move(dist_m, commanded_m, tile_size_m: float):
    """The row change (+1, 0 or -1, as legged_gym's ``terrain_levels_vel``) of robots ending an episode ``dist_m``
    from their spawn after commands that asked for ``commanded_m`` of travel: up past half a tile, down short of half
    the commanded distance (and not up). Torch tensors, elementwise (no host sync)."""
    up = dist_m > 0.5 * float(tile_size_m)
    down = (dist_m < 0.5 * commanded_m) & ~up
    return up.long() - down.long()


def spawn_jitter(tile_meta: list[dict[str, Any]], jitter_m: float, robot_radius_m: float = ROBOT_RADIUS_M
                 ) -> np.ndarray:
    """Per tile, the spawn jitter [m] (a robot starts uniformly in [-j, j]^2 around the tile centre): ``jitter_m``,
    but no more than keeps a robot of ``robot_radius_m`` inside the tile's obstacle-free disk around the start
    (``spawn_clear_m`` in the tile's meta: the gap's platform, the keep-out of the boxes, the innermost wall), so
    that no robot starts over a pit, inside a box or under a slab. Tiles without ``spawn_clear_m`` (flat, rough,
    slopes, stairs) keep ``jitter_m``. Shape: (len(tile_meta),)."""
    out = np.full(len(tile_meta), float(jitter_m), np.float32)
    for i, m in enumerate(tile_meta):
        clear = m.get("spawn_clear_m")
        if clear is not None:
            out[i] = min(out[i], max(0.0, (float(clear) - robot_radius_m) / math.sqrt(2.0)))
    return out


def tile_index(scene: Scene, x, y) -> tuple:
    """(row, col) of the curriculum tile under world point(s) (x, y) [m]; -1, -1 outside the grid.

    Scalars give ints, arrays give int arrays of their broadcast shape.
    """
    t = scene.meta["tiles"]
    x, y = np.broadcast_arrays(np.asarray(x, np.float64), np.asarray(y, np.float64))
    row = np.floor((x - t["origin_m"][0]) / t["tile_size_m"]).astype(np.int64)
    col = np.floor((y - t["origin_m"][1]) / t["tile_size_m"]).astype(np.int64)
    inside = (row >= 0) & (row < t["rows"]) & (col >= 0) & (col < t["cols"])
    row, col = np.where(inside, row, -1), np.where(inside, col, -1)
    if row.ndim == 0:
        return int(row), int(col)
    return row, col


OBSTACLE_MEASURE = {"gap": "gap_width_m", "enclosure": "curve_heights_m", "boxes_climb": "block_heights_m",
                    "boxes_crawl": "clearances_m", "stairs_up": "step_height_m", "stairs_down": "step_height_m"}
"""Per tile kind, the meta key of what its obstacles measure [m]: gap widths, wall and box tops, slab clearances,
step heights (one value or one per obstacle)."""


def row_obstacle_range(tiles: dict[str, Any]) -> list[list[float] | None]:
    """Per curriculum row of ``tiles`` (a curriculum scene's ``meta["tiles"]``), the [lowest, highest] obstacle
    measure (``OBSTACLE_MEASURE``) over its tiles [m]: what a robot on that row can meet (a climbing row of top 0.49
    m draws each wall and box from 0.6-1 times that); None for a row whose kinds have no measure (flat, rough)."""
    out = []
    for row in range(int(tiles["rows"])):
        values: list[float] = []
        for col in range(int(tiles["cols"])):
            meta = tiles["tile_meta"][row * int(tiles["cols"]) + col]
            v = meta.get(OBSTACLE_MEASURE.get(meta.get("kind", ""), ""))
            values += [float(x) for x in np.atleast_1d(v)] if v is not None else []
        out.append([round(min(values), 4), round(max(values), 4)] if values else None)
    return out
