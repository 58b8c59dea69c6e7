"""Seeded terrain generators: skill tiles and the navigation terrain, each with a difficulty in [0, 1].

Every generator is a pure function ``f(difficulty, seed, ...) -> Scene``: the same arguments give the same
scene (``np.random.default_rng(seed)`` is the only source of randomness). Skill tiles are centred on the
world origin with the robot start at the tile centre (``scene.spawns[0]``) and a height field covering the
whole tile, its border samples on the ground level 0 except for "rough". ``scene.meta`` records ``kind``,
``difficulty``, ``seed``, ``size_m``, ``resolution_m`` and the parameters the tile was built with [m].

Geometry is built on the sample grid, so the built sizes are multiples of the resolution; ``meta`` gives
the built values, not the requested ones.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

from .scene import Boxes, HeightField, ObstacleType, Scene, quat_to_matrix

PIT_DEPTH_M = 1.0
"""Depth of gaps (pits) below the surrounding ground [m] (the gap tiles' from difficulty 0.86 on, test and
navigation scenes')."""


def check_difficulty(difficulty: Any) -> float:
    """``difficulty`` as a float; raises ValueError naming "difficulty" unless it is a number in [0, 1]."""
    if isinstance(difficulty, bool) or not isinstance(difficulty, numbers.Real):
        raise ValueError(f"difficulty must be a number in [0, 1], got {difficulty!r}")
    d = float(difficulty)
    if not 0.0 <= d <= 1.0:  # also rejects NaN
        raise ValueError(f"difficulty must be in [0, 1], got {difficulty!r}")
    return d


# poses and placement -------------------------------------------------------------------------------

def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product ``a * b`` of quaternions (x, y, z, w). Shape: (..., 4)."""
    a, b = np.asarray(a, np.float64), np.asarray(b, np.float64)
    va, wa, vb, wb = a[..., :3], a[..., 3:], b[..., :3], b[..., 3:]
    return np.concatenate([wa * vb + wb * va + np.cross(va, vb), wa * wb - np.sum(va * vb, -1, keepdims=True)], -1)


def pose_quat(yaw: float, tilt: float = 0.0, tilt_dir: float = 0.0) -> np.ndarray:
    """Quaternion (x, y, z, w): a ``tilt`` [rad] about the box's horizontal axis at angle ``tilt_dir`` [rad], then a
    ``yaw`` [rad] about +z. Shape: (4,)."""
    s = np.sin(0.5 * tilt)
    q_tilt = np.array([np.cos(tilt_dir) * s, np.sin(tilt_dir) * s, 0.0, np.cos(0.5 * tilt)])
    q_yaw = np.array([0.0, 0.0, np.sin(0.5 * yaw), np.cos(0.5 * yaw)])
    return quat_mul(q_yaw, q_tilt)


def rect_free(rect: np.ndarray, occupied: list[np.ndarray], gap: float = 0.0) -> bool:
    """True if ``rect`` (xmin, ymin, xmax, ymax) keeps at least ``gap`` [m] from every rectangle of ``occupied``."""
    for o in occupied:
        if rect[0] < o[2] + gap and o[0] < rect[2] + gap and rect[1] < o[3] + gap and o[1] < rect[3] + gap:
            return False
    return True


def rect_point_distance(rect: np.ndarray, points: np.ndarray) -> np.ndarray:
    """Distance [m] from points (P, 2) to the rectangle (xmin, ymin, xmax, ymax); 0 inside. Shape: (P,)."""
    points = np.atleast_2d(points)
    dx = np.maximum(np.maximum(rect[0] - points[:, 0], points[:, 0] - rect[2]), 0.0)
    dy = np.maximum(np.maximum(rect[1] - points[:, 1], points[:, 1] - rect[3]), 0.0)
    return np.hypot(dx, dy)


# skill tiles ---------------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Grid:
    """A tile's samples, indexed from the centre sample."""

    resolution: float
    half: tuple[int, int]
    """Cells from the centre to the tile edge along x and y."""
    di: np.ndarray
    """Sample offset from the centre along x, in samples. Shape: (nx, ny), int."""
    dj: np.ndarray
    """Sample offset from the centre along y, in samples. Shape: (nx, ny), int."""

    @property
    def points(self) -> np.ndarray:
        """Sample positions (x, y) [m] from the centre, flattened x major (as ``heights.ravel()``). Shape: (Q, 2)."""
        return np.stack([self.di.ravel() * self.resolution, self.dj.ravel() * self.resolution], 1)

    @property
    def edge(self) -> np.ndarray:
        """Samples from each sample to the nearest tile edge. Shape: (nx, ny)."""
        return np.minimum(self.half[0] - np.abs(self.di), self.half[1] - np.abs(self.dj))

    @property
    def ring(self) -> np.ndarray:
        """Chebyshev distance from the centre, in samples. Shape: (nx, ny)."""
        return np.maximum(np.abs(self.di), np.abs(self.dj))

    def cells(self, length_m: float) -> int:
        """``length_m`` as a whole number (>= 1) of cells."""
        return max(1, int(np.floor(length_m / self.resolution + 0.5)))


def _grid(size_m: tuple[float, float], resolution: float) -> _Grid:
    if not resolution > 0:
        raise ValueError(f"resolution must be > 0, got {resolution!r}")
    half = tuple(max(2, int(np.floor(s / (2 * resolution) + 0.5))) for s in size_m)
    di, dj = np.meshgrid(np.arange(-half[0], half[0] + 1), np.arange(-half[1], half[1] + 1), indexing="ij")
    return _Grid(float(resolution), half, di, dj)  # type: ignore[arg-type]


def _tile(kind: str, d: float, seed: int, g: _Grid, heights: np.ndarray, boxes: Boxes | None = None,
          **params: Any) -> Scene:
    """The tile scene: height field centred on the origin, spawn at the centre, meta with ``params`` (tiles with
    obstacles near the start give ``spawn_clear_m``: the radius around it [m] free of them)."""
    r = g.resolution
    hf = HeightField((-g.half[0] * r, -g.half[1] * r), r, heights)
    z = float(hf.height_at(0.0, 0.0))
    meta = {"kind": kind, "difficulty": d, "seed": int(seed),
            "size_m": [2 * g.half[0] * r, 2 * g.half[1] * r], "resolution_m": r}
    meta.update({k: jsonable(v) for k, v in params.items()})
    return Scene(hf, boxes if boxes is not None else Boxes.empty(), spawns=[[0.0, 0.0, z]], meta=meta)


def jsonable(v: Any) -> Any:
    if isinstance(v, (list, tuple, np.ndarray)):
        return [jsonable(x) for x in v]
    if isinstance(v, dict):
        return {k: jsonable(x) for k, x in v.items()}
    if isinstance(v, (bool, np.bool_, str)) or v is None:
        return v if not isinstance(v, np.bool_) else bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    return round(float(v), 6)


def flat(difficulty: float, seed: int, size_m: tuple[float, float] = (8.0, 8.0), resolution: float = 0.1) -> Scene:
    """Flat ground at height 0 (difficulty and seed change nothing)."""
    d, g = check_difficulty(difficulty), _grid(size_m, resolution)
    return _tile("flat", d, seed, g, np.zeros(g.di.shape))


def rough(difficulty: float, seed: int, size_m: tuple[float, float] = (8.0, 8.0), resolution: float = 0.1,
          noise_scale_m: float = 0.2) -> Scene:
    """Uniform random heights in [-a, a], a = 0.02 + 0.08 * difficulty [m], on a grid of ``noise_scale_m``, linearly
    interpolated between."""
    d, g = check_difficulty(difficulty), _grid(size_m, resolution)
    rng = np.random.default_rng(seed)
    amp = 0.02 + 0.08 * d
    k = g.cells(noise_scale_m)
    nx, ny = g.di.shape
    coarse = rng.uniform(-amp, amp, size=((nx - 1) // k + 2, (ny - 1) // k + 2))
    u, v = np.arange(nx) / k, np.arange(ny) / k
    i0, j0 = np.floor(u).astype(int), np.floor(v).astype(int)
    fu, fv = (u - i0)[:, None], (v - j0)[None, :]
    c = coarse
    heights = ((1 - fu) * (1 - fv) * c[np.ix_(i0, j0)] + fu * (1 - fv) * c[np.ix_(i0 + 1, j0)]
               + (1 - fu) * fv * c[np.ix_(i0, j0 + 1)] + fu * fv * c[np.ix_(i0 + 1, j0 + 1)])
    return _tile("rough", d, seed, g, heights, noise_amplitude_m=amp, noise_scale_m=k * g.resolution)


def slope(difficulty: float, seed: int, size_m: tuple[float, float] = (8.0, 8.0), resolution: float = 0.1) -> Scene:
    """A pyramid slope rising from the tile edge to a central platform; slope (rise/run) = 0.05 + 0.35 * difficulty."""
    d, g = check_difficulty(difficulty), _grid(size_m, resolution)
    rng = np.random.default_rng(seed)
    s = 0.05 + 0.35 * d
    top = min(g.half) - g.cells(rng.uniform(0.75, 1.25))  # samples from the edge to the platform
    heights = s * g.resolution * np.minimum(g.edge, top)
    return _tile("slope", d, seed, g, heights, slope=s, slope_deg=np.degrees(np.arctan(s)),
                 top_height_m=s * g.resolution * top, platform_size_m=2 * (min(g.half) - top) * g.resolution)


def _stairs(kind: str, difficulty: float, seed: int, size_m: tuple[float, float], resolution: float,
            sign: float) -> Scene:
    d, g = check_difficulty(difficulty), _grid(size_m, resolution)
    rng = np.random.default_rng(seed)
    step_h = 0.05 + 0.18 * d
    w = g.cells(rng.uniform(0.25, 0.40))
    n = max(1, (min(g.half) - g.cells(rng.uniform(0.75, 1.25))) // w)
    heights = sign * step_h * np.minimum(g.edge // w, n)
    return _tile(kind, d, seed, g, heights, step_height_m=step_h, step_width_m=w * g.resolution, num_steps=n,
                 platform_size_m=2 * (min(g.half) - n * w) * g.resolution)


def stairs_up(difficulty: float, seed: int, size_m: tuple[float, float] = (8.0, 8.0),
              resolution: float = 0.1) -> Scene:
    """Pyramid stairs up to a central platform; step height 0.05 + 0.18 * difficulty [m], step width 0.25-0.4 m."""
    return _stairs("stairs_up", difficulty, seed, size_m, resolution, 1.0)


def stairs_down(difficulty: float, seed: int, size_m: tuple[float, float] = (8.0, 8.0),
                resolution: float = 0.1) -> Scene:
    """Pyramid stairs down to a central platform; step height 0.05 + 0.18 * difficulty [m], step width 0.25-0.4 m."""
    return _stairs("stairs_down", difficulty, seed, size_m, resolution, -1.0)


def gap_depth(difficulty: float) -> float:
    """Pit depth of a gap tile [m]: 0.05 + 0.15 * d while the difficulty d <= 0.4 (gaps to 0.3 m), then 2 m deeper
    per unit of difficulty, at most ``PIT_DEPTH_M`` (from d = 0.86 on).

    A pit is first widened and only then deepened: on the early rows a misstep into it can be walked out of, so a
    policy learns to step across (the ``feet_in_pit`` penalty says where not to put its feet) before a misstep ends
    its episode. Both earlier schedules made leap runs settle on stopping at pits: 1 m on every row (the walking
    policy ended nearly every episode at the pit), and 0.15 + 1.5 d (the walking policy tripped at every 0.15 m
    row-0 pit; the run then crossed rows 0-1 and stopped at the 0.48 m deep row-2 pits and beyond)."""
    d = check_difficulty(difficulty)
    return min(PIT_DEPTH_M, 0.05 + 0.15 * d + 2.0 * max(0.0, d - 0.4))


GAP_NARROW_M = 0.2      # narrowest gap of a deep row's mixed tiles
GAP_MIXED_SHARE = 0.5   # share of a deep row's tiles whose width is drawn from [GAP_NARROW_M, the row's width]


def gap_row_width(difficulty: float) -> float:
    """The widest gap of a curriculum row [m]: 0.1 + 0.5 * difficulty (row 0: 0.1 m .. last row: 0.6 m)."""
    return 0.1 + 0.5 * check_difficulty(difficulty)


def gap(difficulty: float, seed: int, size_m: tuple[float, float] = (8.0, 8.0), resolution: float = 0.1) -> Scene:
    """A central platform ringed by a pit of depth :func:`gap_depth`, then ground at 0.

    The pit is :func:`gap_row_width` wide, except on the deep rows (difficulty > 0.4), where a ``GAP_MIXED_SHARE``
    of the tiles (by seed) draw their width uniformly from [``GAP_NARROW_M``, the row's width]: without them a
    narrow gap is only ever seen shallow, and a policy that steps into narrow shallow pits runs its trunk into the
    edge of a narrow deep one (the skill test's pits are 1 m deep at every width). The width is measured at half the
    pit depth: the number of pit samples along x times the resolution.
    """
    d, g = check_difficulty(difficulty), _grid(size_m, resolution)
    rng = np.random.default_rng(seed)
    p = g.cells(rng.uniform(0.8, 1.25))
    row_width = gap_row_width(d)
    mixed, u = rng.random() < GAP_MIXED_SHARE, rng.random()
    width = GAP_NARROW_M + u * (row_width - GAP_NARROW_M) if mixed and d > 0.4 else row_width
    k = min(g.cells(width), min(g.half) - p - 2)
    depth = gap_depth(d)
    heights = np.where((g.ring > p) & (g.ring <= p + k), -depth, 0.0)
    r = g.resolution
    return _tile("gap", d, seed, g, heights, gap_width_m=k * r, gap_row_width_m=row_width, pit_depth_m=depth,
                 gap_start_m=(p + 0.5) * r, platform_size_m=2 * p * r, spawn_clear_m=p * r)


def _closed_curve(rng: np.random.Generator) -> tuple[str, np.ndarray]:
    """A random closed curve around the origin as a closed polyline (M + 1, 2), scaled to min radius ~1."""
    shape = str(rng.choice(["circle", "ellipse", "blob", "polygon"]))
    if shape == "polygon":
        n = int(rng.integers(4, 9))
        theta = (np.arange(n) + rng.uniform(-0.3, 0.3, n)) * 2 * np.pi / n
        rho = rng.uniform(0.85, 1.15, n)
    else:
        theta = np.linspace(0.0, 2 * np.pi, 97)[:-1]
        if shape == "circle":
            rho = np.ones_like(theta)
        elif shape == "ellipse":
            ax, phi = rng.uniform(1.1, 1.4), rng.uniform(0, np.pi)
            rho = ax / np.sqrt((ax * np.cos(theta - phi)) ** 2 + np.sin(theta - phi) ** 2)
        else:
            rho = 1.0 + sum(rng.uniform(0.0, 0.08) * np.cos(k * theta + rng.uniform(0, 2 * np.pi)) for k in (2, 3, 4))
    pts = np.stack([rho * np.cos(theta), rho * np.sin(theta)], 1)
    pts = np.concatenate([pts, pts[:1]])
    return shape, pts / _polyline_distance(pts, np.zeros((1, 2)))[0]


def _polyline_distance(pts: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Distance [m] from points q (Q, 2) to the polyline pts (M + 1, 2). Shape: (Q,)."""
    a, b = pts[:-1], pts[1:]
    ab = b - a
    t = np.clip(np.einsum("qmk,mk->qm", q[:, None] - a[None], ab) / np.sum(ab * ab, 1), 0.0, 1.0)
    near = a[None] + t[..., None] * ab[None]
    return np.sqrt(np.min(np.sum((q[:, None] - near) ** 2, -1), 1))


def _polyline_mask(pts: np.ndarray, g: _Grid, radius: float) -> np.ndarray:
    """Whether each sample of ``g`` (``g.points``) lies within ``radius`` [m] of the polyline pts (M + 1, 2):
    ``_polyline_distance(pts, g.points) <= radius``, from only the samples in each segment's bounding box grown by
    ``radius`` and 2 samples (the others lie further from it), each pair by the same arithmetic. Shape: (Q,)."""
    r, half = g.resolution, np.asarray(g.half)
    a, ab = pts[:-1], pts[1:] - pts[:-1]
    grow = radius + 2.0 * r
    lo = np.maximum(np.floor((np.minimum(a, pts[1:]) - grow) / r).astype(np.int64), -half)
    hi = np.minimum(np.ceil((np.maximum(a, pts[1:]) + grow) / r).astype(np.int64), half)
    n = np.maximum(hi - lo + 1, 0)
    count = n[:, 0] * n[:, 1]
    seg = np.repeat(np.arange(len(a)), count)  # one (sample, segment) pair per entry
    off = np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)
    i, j = lo[seg, 0] + off // n[seg, 1], lo[seg, 1] + off % n[seg, 1]
    qp = np.stack([i * r, j * r], 1)
    t = np.clip(np.einsum("pk,pk->p", qp - a[seg], ab[seg]) / np.sum(ab * ab, 1)[seg], 0.0, 1.0)
    near = a[seg] + t[:, None] * ab[seg]
    mask = np.zeros(g.di.size, dtype=bool)
    mask[((i + half[0]) * (2 * half[1] + 1) + j + half[1])[np.sqrt(np.sum((qp - near) ** 2, -1)) <= radius]] = True
    return mask


def top_fraction(rng: np.random.Generator, top_min_frac: float) -> float:
    """A climbing obstacle's top as a fraction of :func:`top_height`: uniform in [``top_min_frac``, 1]."""
    if not 0.0 < top_min_frac <= 1.0:
        raise ValueError(f"top_min_frac must lie in (0, 1] (the lowest top over the highest), got {top_min_frac!r}")
    return float(rng.uniform(top_min_frac, 1.0))


def top_height(difficulty: float, top_max_m: float) -> float:
    """The highest top of a climbing tile [m]: 0.1 m at difficulty 0 rising linearly to ``top_max_m`` at 1."""
    if not top_max_m > 0.1:
        raise ValueError(f"top_max_m must be above 0.1 m (the top at difficulty 0), got {top_max_m!r}")
    return 0.1 + (float(top_max_m) - 0.1) * check_difficulty(difficulty)


def enclosure(difficulty: float, seed: int, size_m: tuple[float, float] = (8.0, 8.0),
              resolution: float = 0.1, top_max_m: float = 0.5, top_min_frac: float = 0.6) -> Scene:
    """Nested closed curves (circles, ellipses, blobs, polygons) around the start, raised as walls in the height field.

    Each wall has a random width 0.25-0.8 m and a height of ``top_min_frac``-1 times :func:`top_height` (0.1 + 0.4 *
    difficulty [m] with the default ``top_max_m``); the curves do not touch, so every ray from the start crosses each
    wall once.
    """
    d, g = check_difficulty(difficulty), _grid(size_m, resolution)
    rng = np.random.default_rng(seed)
    r = g.resolution
    limit = min(g.half) * r - 0.3  # keep the tile border on the ground
    heights = np.zeros(g.di.size)
    h_max = top_height(d, top_max_m)
    inner, done, misses = rng.uniform(0.8, 1.3), [], 0
    while misses < 6:  # a few tries at a curve that fits outside the last one
        shape, unit = _closed_curve(rng)
        width = rng.uniform(0.25, 0.8)
        scale = inner + 0.5 * width
        r_max = scale * np.max(np.linalg.norm(unit, axis=1))
        if r_max + 0.5 * width > limit:
            if done:
                misses += 1
                continue
            scale *= (limit - 0.5 * width) / r_max  # tiny tile: shrink the one curve to fit
            r_max = limit - 0.5 * width
        h = h_max * top_fraction(rng, top_min_frac)
        heights[_polyline_mask(scale * unit, g, 0.5 * width)] = h
        done.append((shape, width, h, scale, r_max))
        inner = r_max + 0.5 * width + rng.uniform(0.4, 1.0)
    shapes, widths, hs, r_in, r_out = zip(*done)
    heights = heights.reshape(g.di.shape)
    walls = heights != 0.0
    # a point this close to the start has its 4 height-field corners (within 1.42 cells) off every wall
    clear = float(np.hypot(g.di, g.dj)[walls].min() - 1.5) * r if walls.any() else limit
    return _tile("enclosure", d, seed, g, heights, wall_height_m=max(hs), num_curves=len(done),
                 spawn_clear_m=clear,
                 curve_shapes=list(shapes), curve_heights_m=hs, curve_widths_m=widths, curve_min_radius_m=r_in,
                 curve_max_radius_m=r_out)


def boxes_rect(boxes: Boxes) -> np.ndarray:
    """XY bounds (xmin, ymin, xmax, ymax) [m] of all of ``boxes`` together."""
    lo, hi = boxes.aabb()
    return np.concatenate([lo[:, :2].min(0), hi[:, :2].max(0)]).astype(np.float64)


def _scatter(rng: np.random.Generator, n: int, extent: float, propose, keep_out: float, gap: float) -> Boxes:
    """Up to ``n`` proposals ``propose(rng, xy, k) -> Boxes`` (``k`` the count placed so far) placed by rejection on
    a tile of half size ``extent`` [m]: inside the tile, footprints ``gap`` [m] apart and ``keep_out`` [m] from the
    centre."""
    placed, rects = [], []
    for _ in range(40 * n):
        if len(placed) == n:
            break
        boxes = propose(rng, rng.uniform(-extent, extent, 2), len(placed))
        rect = boxes_rect(boxes)
        if (np.all(np.abs(rect) <= extent) and rect_point_distance(rect, np.zeros(2))[0] >= keep_out
                and rect_free(rect, rects, gap)):
            placed.append(boxes)
            rects.append(rect)
    return Boxes.concat(placed)


def _resting_box(rng: np.random.Generator, xy, half_xy, yaw: float, top: float, max_tilt_rad: float) -> Boxes:
    """A box of footprint half sizes ``half_xy`` [m] at ``xy`` with ``yaw`` [rad], a random tilt up to
    ``max_tilt_rad``, its top ``top`` [m] above the ground and sunk so no gap is left under it; STEP when both sides
    are >= 1 m, else BLOCK."""
    half_xy = np.asarray(half_xy, np.float64)
    q = pose_quat(yaw, rng.uniform(0, max_tilt_rad), rng.uniform(0, 2 * np.pi))
    m = quat_to_matrix(q)[2]  # world z of the box axes
    hz = top / (2 * m[2])  # puts the top at ``top``
    cz = m[2] * hz - abs(m[0]) * half_xy[0] - abs(m[1]) * half_xy[1]  # puts the highest bottom corner at 0
    kind = ObstacleType.STEP if min(half_xy) >= 0.5 else ObstacleType.BLOCK
    return Boxes.make([*xy, cz], [*half_xy, hz], kind=kind, quat=q)


def _clear_radius(lo: np.ndarray, hi: np.ndarray) -> float:
    """Distance [m] from the origin to the nearest of the box bounds ``lo``, ``hi`` (M, >= 2) in XY."""
    dx = np.maximum(np.maximum(lo[:, 0], -hi[:, 0]), 0.0)
    dy = np.maximum(np.maximum(lo[:, 1], -hi[:, 1]), 0.0)
    return float(np.hypot(dx, dy).min())


def _ring(rng: np.random.Generator, make, inner_m: tuple[float, float], half_depth_m: tuple[float, float],
          segments: tuple[int, int] = (2, 4)) -> tuple[Boxes, float]:
    """A closed square ring of boxes around the origin, so that every way out of it crosses one: inner half size
    ``inner_m`` (uniform range) [m]; each side ``segments`` (range, high exclusive) boxes of radial half depth
    ``half_depth_m`` (range, one per side), overlapping by 0.1 m and running past the corners, their yaw along the
    side jittered by up to 0.1 rad. ``make(rng, xy, (half_along, half_depth), yaw, k) -> Boxes`` builds the k-th
    box (its local x along the side). Returns the boxes and the ring's outer half size bound [m]."""
    inner = rng.uniform(*inner_m)
    outer = inner + 2.0 * half_depth_m[1]
    parts = []
    for side in range(4):
        normal = np.array([np.cos(side * np.pi / 2), np.sin(side * np.pi / 2)])
        tangent = np.array([-normal[1], normal[0]])
        depth = rng.uniform(*half_depth_m)
        k = int(rng.integers(*segments))
        cuts = np.concatenate([[-outer], np.sort(rng.uniform(-0.6 * outer, 0.6 * outer, k - 1)), [outer]])
        for a, b in zip(cuts[:-1], cuts[1:]):
            xy = normal * (inner + depth) + tangent * 0.5 * (a + b)
            yaw = side * np.pi / 2 + np.pi / 2 + rng.uniform(-0.1, 0.1)
            parts.append(make(rng, xy, (0.5 * (b - a) + 0.05, depth), yaw, len(parts)))
    return Boxes.concat(parts), outer


def boxes_climb(difficulty: float, seed: int, size_m: tuple[float, float] = (8.0, 8.0), resolution: float = 0.1,
                max_tilt_rad: float = 0.08, top_max_m: float = 0.5, top_min_frac: float = 0.6) -> Scene:
    """Boxes resting on flat ground around the start, to climb: a closed square ring of boxes (every way out of
    the start crosses one) and a few more scattered outside it, tops ``top_min_frac``-1 times :func:`top_height` (0.1
    + 0.4 * difficulty [m] with the default ``top_max_m``) above the ground (at least 0.1 m), random yaw (the ring's
    jittered) and a slight tilt, sunk so no gap is left under them; boxes with both sides >= 1 m are STEP, the
    others BLOCK.

    (Scattered boxes alone left straight paths out between them: a climbing policy walked past them on every row,
    and the curriculum promoted it without a climb; ``quadwarp eval rows`` of climb run 20261213-072601.)"""
    d, g = check_difficulty(difficulty), _grid(size_m, resolution)
    h_max = top_height(d, top_max_m)

    def propose(rng: np.random.Generator, xy: np.ndarray, k: int) -> Boxes:
        top = max(0.1, h_max * top_fraction(rng, top_min_frac))
        return _resting_box(rng, xy, rng.uniform(0.2, 0.8, 2), rng.uniform(0, np.pi), top, max_tilt_rad)

    def ring_box(rng: np.random.Generator, xy: np.ndarray, half: tuple[float, float], yaw: float, k: int) -> Boxes:
        top = max(0.1, h_max * top_fraction(rng, top_min_frac))
        tilt = min(max_tilt_rad, 0.25 * top / half[0])  # a long box's low end stays >= half its height up
        return _resting_box(rng, xy, half, yaw, top, tilt)

    rng = np.random.default_rng(seed)
    ring, outer = _ring(rng, ring_box, (1.0, 1.5), (0.25, 0.5))
    extra = _scatter(rng, int(rng.integers(2, 5)), min(g.half) * g.resolution - 0.2, propose, outer + 0.3, 0.3)
    boxes = Boxes.concat([ring, extra])
    lo, hi = boxes.aabb()
    clear = _clear_radius(lo, hi)
    return _tile("boxes_climb", d, seed, g, np.zeros(g.di.shape), boxes, block_height_m=h_max,
                 spawn_clear_m=clear, block_heights_m=hi[:, 2], num_boxes=len(boxes), num_ring_boxes=len(ring),
                 ring_half_size_m=outer, max_tilt_rad=max_tilt_rad)


def boxes_crawl(difficulty: float, seed: int, size_m: tuple[float, float] = (8.0, 8.0), resolution: float = 0.1,
                supports: bool = False) -> Scene:
    """Overhanging slabs (OVERHANG) over flat ground around the start, to crawl under: a closed square ring of
    slabs 0.8-1.4 m deep (every way out of the start passes under one) and a few more (1-2.6 m x 0.8-2 m, random
    yaw) scattered outside it.

    The lowest lower surface is ``clearance_m`` = 0.40 - 0.22 * difficulty [m] above the ground, the others up to
    15 % higher. ``supports`` adds a thin leg (POLE) under each end of every scattered slab (not the ring's: a leg
    there would block the way under it). (Scattered slabs alone left straight paths out between them: the crawl
    run passed 3 of 4 times on the 0.20 m row without crawling, ``quadwarp eval rows`` of run 20261213-072559.)
    """
    d, g = check_difficulty(difficulty), _grid(size_m, resolution)
    clearance = 0.40 - 0.22 * d

    def propose(rng: np.random.Generator, xy: np.ndarray, k: int) -> Boxes:
        half = np.array([rng.uniform(0.5, 1.3), rng.uniform(0.4, 1.0), rng.uniform(0.05, 0.15)])
        yaw = rng.uniform(0, np.pi)
        c = clearance * (rng.uniform(1.0, 1.15) if k else 1.0)
        slab = Boxes.make([*xy, c + half[2]], half, yaw, ObstacleType.OVERHANG)
        if not supports:
            return slab
        ends = np.array([[np.cos(yaw), np.sin(yaw)]]) * (half[0] - 0.05) * np.array([[1.0], [-1.0]])
        legs = Boxes.make(np.c_[xy + ends, np.full(2, c / 2)], [0.04, 0.04, c / 2], yaw, ObstacleType.POLE)
        return Boxes.concat([slab, legs])

    def ring_slab(rng: np.random.Generator, xy: np.ndarray, half: tuple[float, float], yaw: float, k: int) -> Boxes:
        c = clearance * (rng.uniform(1.0, 1.15) if k else 1.0)
        thick = rng.uniform(0.05, 0.15)
        return Boxes.make([*xy, c + thick], [*half, thick], yaw, ObstacleType.OVERHANG)

    rng = np.random.default_rng(seed)
    ring, outer = _ring(rng, ring_slab, (0.8, 1.2), (0.4, 0.7), segments=(1, 3))
    extra = _scatter(rng, int(rng.integers(2, 5)), min(g.half) * g.resolution - 0.2, lambda r, xy, k: propose(
        r, xy, k + len(ring)), outer + 0.3, 0.2)
    boxes = Boxes.concat([ring, extra])
    slabs = boxes.kind == ObstacleType.OVERHANG
    lo, hi = boxes.aabb()
    clear = _clear_radius(lo, hi)
    return _tile("boxes_crawl", d, seed, g, np.zeros(g.di.shape), boxes, clearance_m=clearance,
                 clearances_m=lo[slabs, 2], num_boxes=int(slabs.sum()), num_ring_boxes=len(ring), supports=supports,
                 ring_half_size_m=outer, spawn_clear_m=clear)


# navigation terrain --------------------------------------------------------------------------------
