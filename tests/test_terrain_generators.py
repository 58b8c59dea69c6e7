"""Terrain generators, augmentation and curriculum: geometry measured from the built scenes, not read from meta."""

from __future__ import annotations

import json
import math
import time
from functools import lru_cache

import numpy as np
import pytest

from quadwarp.terrain.augment import augment
from quadwarp.terrain.curriculum import curriculum_layout, tile_index
from quadwarp.terrain.generators import boxes_crawl
from quadwarp.terrain.registry import GENERATORS, TILE_KINDS, generate
from quadwarp.terrain.scene import ObstacleType, Scene, quat_to_matrix

DIFFICULTIES = (0.0, 0.5, 1.0)
R = 0.1  # default resolution [m]


@lru_cache(maxsize=None)
def scene(kind: str, d: float, seed: int = 3, **kwargs) -> Scene:
    return generate(kind, d, seed, **kwargs)


def profile(s: Scene, angle: float, stop: float, start: float = 0.0, step: float = 0.005):
    """Distances [m] from the spawn along a ray at ``angle`` [rad], and ground heights there."""
    t = np.arange(start, stop, step)
    x0, y0 = s.spawns[0, :2]
    return t, s.heightfield.height_at(x0 + t * np.cos(angle), y0 + t * np.sin(angle))


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """(start, end) index pairs, end exclusive, of the True runs of ``mask``."""
    edges = np.diff(np.r_[0, mask.astype(int), 0])
    return list(zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)))


def merge(spans: list[tuple[int, int]], gap: int) -> list[tuple[int, int]]:
    """``spans`` with those less than ``gap`` indices apart joined."""
    out: list[tuple[int, int]] = []
    for a, b in spans:
        if out and a - out[-1][1] < gap:
            out[-1] = (out[-1][0], b)
        else:
            out.append((a, b))
    return out


def ground_under(s: Scene, xy: np.ndarray) -> np.ndarray:
    return s.heightfield.height_at(xy[:, 0], xy[:, 1])


def rect_distance(lo: np.ndarray, hi: np.ndarray, p: np.ndarray) -> np.ndarray:
    """XY distance from point p to each AABB (lo, hi)."""
    dx = np.maximum(np.maximum(lo[:, 0] - p[0], p[0] - hi[:, 0]), 0)
    dy = np.maximum(np.maximum(lo[:, 1] - p[1], p[1] - hi[:, 1]), 0)
    return np.hypot(dx, dy)


# every tile -------------------------------------------------------------------------------------

@pytest.mark.parametrize("kind", TILE_KINDS)
@pytest.mark.parametrize("d", DIFFICULTIES)
def test_tile_covers_and_spawns_at_centre(kind, d):
    s = scene(kind, d)
    assert s.heightfield.extent == pytest.approx((-4.0, -4.0, 4.0, 4.0))
    assert s.spawns.shape == (1, 3)
    assert s.spawns[0, :2] == pytest.approx([0.0, 0.0])
    assert s.spawns[0, 2] == pytest.approx(float(s.heightfield.height_at(0.0, 0.0)), abs=1e-6)
    assert (s.meta["kind"], s.meta["difficulty"], s.meta["seed"]) == (kind, d, 3)
    if len(s.boxes):  # nothing stands on the start
        lo, hi = s.boxes.aabb()
        assert rect_distance(lo, hi, np.zeros(2)).min() >= 0.5


def test_flat_is_flat():
    assert np.all(scene("flat", 1.0).heightfield.heights == 0)


def test_rough_amplitude_grows():
    peaks = []
    for d in DIFFICULTIES:
        h = scene("rough", d).heightfield.heights
        a = 0.02 + 0.08 * d
        assert 0.8 * a <= np.abs(h).max() <= a + 1e-6
        assert abs(h.mean()) < 0.2 * a  # noise around the ground level
        peaks.append(h.std())
    assert peaks[0] < peaks[1] < peaks[2]


@pytest.mark.parametrize("d", DIFFICULTIES)
def test_slope_gradient(d):
    s = scene("slope", d)
    t, h = profile(s, math.pi, 4.0 + 1e-9, step=R)  # centre to edge along -x, on the samples
    grad = -np.diff(h) / R
    expected = 0.05 + 0.35 * d
    assert grad.max() == pytest.approx(expected, abs=1e-4)
    assert np.all((np.abs(grad) < 1e-4) | (np.abs(grad - expected) < 1e-4))  # platform then one slope
    assert h[-1] == pytest.approx(0.0, abs=1e-6) and h[0] > 2.0 * expected


@pytest.mark.parametrize("kind,sign", [("stairs_up", 1.0), ("stairs_down", -1.0)])
@pytest.mark.parametrize("d", DIFFICULTIES)
def test_stairs_step_height(kind, sign, d):
    s = scene(kind, d)
    for angle in (0.0, math.pi / 2):
        t, h = profile(s, angle, 4.0 + 1e-9, step=R)
        jumps = -np.diff(h) * sign  # positive going outward on stairs up, down-then-up read as steps
        steps = np.flatnonzero(np.abs(jumps) > 1e-4)
        expected = 0.05 + 0.18 * d
        assert len(steps) >= 5
        assert jumps[steps] == pytest.approx(np.full(len(steps), expected), abs=1e-4)
        width = np.diff(steps) * R
        assert np.all((width >= 0.2 - 1e-6) & (width <= 0.4 + 1e-6)) and np.ptp(width) < 1e-6
        assert h[-1] == pytest.approx(0.0, abs=1e-6)
        assert sign * h[0] == pytest.approx(len(steps) * expected, abs=1e-3)


@pytest.mark.parametrize("res", (R, 0.02))
@pytest.mark.parametrize("d", DIFFICULTIES)
def test_gap_width_and_depth(d, res):
    s = scene("gap", d, resolution=res)
    row_width, expected = 0.1 + 0.5 * d, s.meta["gap_width_m"]
    assert s.meta["gap_row_width_m"] == pytest.approx(row_width)
    lowest = row_width if d <= 0.4 else 0.2  # deep rows mix in narrower gaps (test_deep_gap_rows_mix_widths)
    assert lowest - res / 2 - 1e-9 <= expected <= row_width + res / 2 + 1e-9
    depth = min(1.0, 0.05 + 0.15 * d + 2.0 * max(0.0, d - 0.4))  # widened first (shallow to d = 0.4), then deepened
    assert s.meta["pit_depth_m"] == pytest.approx(depth)
    for angle in (0.0, math.pi / 2, math.pi, 3 * math.pi / 2):
        t, h = profile(s, angle, 3.9)
        pits = runs(h < -0.5 * depth)  # the pit at half its depth
        assert len(pits) == 1
        a, b = pits[0]
        width = t[b - 1] - t[a] + 0.005
        assert abs(width - expected) <= 0.006
        assert h[a:b].min() == pytest.approx(-depth, abs=1e-6)
        assert np.all(np.abs(h[: max(a - 40, 1)]) < 1e-6) and np.all(np.abs(h[b + 40:]) < 1e-6)  # ground both sides
        assert 0.7 <= t[a] <= 1.4  # platform around the start
    assert s.meta["gap_width_m"] == pytest.approx(width, abs=0.011)


def test_deep_gap_rows_mix_widths():
    """Shallow rows (d <= 0.4) have the row's width on every tile; on deep rows about half the tiles draw a width
    from [0.2 m, the row's width], so narrow gaps are seen deep too (the skill test's pits are 1 m deep)."""
    for d in (0.0, 0.2, 0.4):
        widths = [generate("gap", d, seed).meta["gap_width_m"] for seed in range(12)]
        assert widths == pytest.approx([round((0.1 + 0.5 * d) / R) * R] * 12)
    widths = np.array([generate("gap", 1.0, seed).meta["gap_width_m"] for seed in range(40)])
    assert 0.25 <= np.mean(np.isclose(widths, 0.6)) <= 0.75
    assert widths.min() <= 0.3 and np.all(widths >= 0.2 - 1e-9) and np.all(widths <= 0.6 + 1e-9)
    assert all(generate("gap", 1.0, seed).meta["pit_depth_m"] == pytest.approx(1.0) for seed in range(3))


@pytest.mark.parametrize("d", DIFFICULTIES)
def test_enclosure_curves_are_closed_walls(d):
    s = scene("enclosure", d)
    heights = s.meta["curve_heights_m"]
    h_max = 0.1 + 0.4 * d
    assert all(0.6 * h_max - 1e-6 <= h <= h_max + 1e-6 for h in heights)
    tallest = 0.0
    for angle in np.linspace(0, 2 * np.pi, 36, endpoint=False):
        t, h = profile(s, angle, 3.95)
        assert h[0] == pytest.approx(0.0)
        walls = merge(runs(h > 0.5 * min(heights)), gap=int(0.15 / 0.005))  # the grid makes wall edges ragged
        assert len(walls) == len(heights)  # every ray crosses every closed curve once
        assert all(t[b - 1] - t[a] >= 0.15 for a, b in walls)
        tallest = max(tallest, h.max())
    assert tallest == pytest.approx(max(heights), abs=0.02)
    assert s.heightfield.heights.max() == pytest.approx(max(heights), abs=1e-5)


@pytest.mark.parametrize("size, res", [((8.0, 8.0), 0.05), ((4.0, 4.0), 0.1), ((6.0, 3.0), 0.2)])
def test_wall_mask_matches_every_sample_distance(size, res):
    """enclosure's wall mask (samples paired only with the segments near them) is the reference's sample for sample:
    every sample's distance to every segment, on curves of each shape, some crossing the tile's edge."""
    from quadwarp.terrain.generators import _closed_curve, _grid, _polyline_distance, _polyline_mask

    g = _grid(size, res)
    q = g.points
    rng = np.random.default_rng(int(10 * size[1] + 100 * res))
    shapes, walls = set(), 0
    for _ in range(40):
        shape, unit = _closed_curve(rng)
        pts, radius = rng.uniform(0.3, 0.8 * max(size)) * unit, 0.5 * rng.uniform(0.25, 0.8)
        ref = _polyline_distance(pts, q) <= radius
        np.testing.assert_array_equal(_polyline_mask(pts, g, radius), ref)
        shapes.add(shape)
        walls += int(ref.any())
    assert shapes == {"circle", "ellipse", "blob", "polygon"} and walls >= 30


def test_enclosure_height_grows():
    tops = [scene("enclosure", d).heightfield.heights.max() for d in DIFFICULTIES]
    assert tops[0] < tops[1] < tops[2]


@pytest.mark.parametrize("d", DIFFICULTIES)
def test_boxes_climb_heights_and_rest(d):
    s = scene("boxes_climb", d)
    b = s.boxes
    assert len(b) >= 6
    assert set(b.kind.tolist()) <= {ObstacleType.BLOCK, ObstacleType.STEP}
    lo, hi = b.aabb()
    top = hi[:, 2] - ground_under(s, b.center)
    h_max = 0.1 + 0.4 * d
    assert np.all(top >= 0.1 - 1e-4) and np.all(top <= h_max + 1e-4)
    assert top.max() >= 0.85 * h_max
    bottom_face = b.corners()[:, 0::2, 2]  # corners with local z = -half: the bottom face
    assert np.abs(bottom_face.max(1)).max() < 1e-4  # resting: its highest corner is on the ground
    tilt = np.degrees(np.arccos(np.clip(quat_to_matrix(b.quat)[:, 2, 2], -1, 1)))
    assert tilt.max() > 0.5 and tilt.max() < 5.0
    if d > 0:
        assert np.ptp(top) > 0.02  # varied heights


@pytest.mark.parametrize("d", DIFFICULTIES)
@pytest.mark.parametrize("seed", (0, 3, 11))
def test_boxes_climb_ring_closes_every_way_out(d, seed):
    """Every straight line out of the start runs into a box within 3 m (3 cm above the ground, oriented boxes)."""
    s = scene("boxes_climb", d, seed)
    b = s.boxes
    x0, y0, _ = s.spawns[0]
    phi = np.linspace(0.0, 2 * np.pi, 360, endpoint=False)
    r = np.arange(0.0, 3.0, 0.02)
    pts = np.stack([x0 + r[None, :] * np.cos(phi)[:, None], y0 + r[None, :] * np.sin(phi)[:, None],
                    np.full((len(phi), len(r)), 0.03)], -1).reshape(-1, 3)
    rot = quat_to_matrix(b.quat)  # (M, 3, 3) box axes in world
    local = np.einsum("mji,pmj->pmi", rot, pts[:, None, :] - b.center[None])  # R^T (p - c)
    inside = np.all(np.abs(local) <= b.half_extents[None], axis=-1).any(1).reshape(len(phi), len(r))
    assert inside.any(1).all(), f"{(~inside.any(1)).sum()} of 360 directions leave the start without a box"
    assert s.meta["num_ring_boxes"] >= 8 and len(b) <= 16  # all in physics (sim.boxes_per_world 16 nearest)


@pytest.mark.parametrize("d", DIFFICULTIES)
@pytest.mark.parametrize("seed", (0, 3, 11))
def test_boxes_crawl_ring_covers_every_way_out(d, seed):
    """Every straight line out of the start passes under a slab within 3 m."""
    s = scene("boxes_crawl", d, seed)
    slabs = s.boxes.select(s.boxes.kind == ObstacleType.OVERHANG)
    x0, y0, _ = s.spawns[0]
    phi = np.linspace(0.0, 2 * np.pi, 360, endpoint=False)
    r = np.arange(0.0, 3.0, 0.02)
    pts = np.stack([x0 + r[None, :] * np.cos(phi)[:, None], y0 + r[None, :] * np.sin(phi)[:, None]], -1)
    yaw = 2 * np.arctan2(slabs.quat[:, 2], slabs.quat[:, 3])  # slabs are yawed only
    d_xy = pts.reshape(-1, 1, 2) - slabs.center[None, :, :2]
    along = d_xy[..., 0] * np.cos(yaw) + d_xy[..., 1] * np.sin(yaw)
    across = -d_xy[..., 0] * np.sin(yaw) + d_xy[..., 1] * np.cos(yaw)
    under = ((np.abs(along) <= slabs.half_extents[:, 0]) & (np.abs(across) <= slabs.half_extents[:, 1])).any(1)
    assert under.reshape(len(phi), len(r)).any(1).all()
    assert len(s.boxes) <= 16  # all in physics (sim.boxes_per_world 16 nearest)


def test_boxes_climb_height_grows():
    tops = [scene("boxes_climb", d).boxes.aabb()[1][:, 2].max() for d in DIFFICULTIES]
    assert tops[0] < tops[1] < tops[2] and tops[2] > 0.42


@pytest.mark.parametrize("kind", ("enclosure", "boxes_climb"))
def test_top_max_raises_the_climbing_tops(kind):
    def top(s: Scene) -> float:
        return float(max(s.heightfield.heights.max(), s.boxes.aabb()[1][:, 2].max() if len(s.boxes) else 0.0))

    assert top(scene(kind, 1.0)) <= 0.5 + 1e-4
    high = top(scene(kind, 1.0, top_max_m=0.6))
    assert 0.5 < high <= 0.6 + 1e-4
    assert top(scene(kind, 0.0, top_max_m=0.6)) == pytest.approx(top(scene(kind, 0.0)), abs=1e-6)  # 0.1 m at d = 0
    with pytest.raises(ValueError, match="top_max_m"):
        generate(kind, 0.5, 3, top_max_m=0.05)


@pytest.mark.parametrize("kind", ("enclosure", "boxes_climb"))
def test_top_min_frac_narrows_the_climbing_tops(kind):
    def tops(s: Scene) -> np.ndarray:
        if kind == "enclosure":
            return np.asarray(s.meta["curve_heights_m"])
        return s.boxes.aabb()[1][:, 2] - ground_under(s, s.boxes.center)

    h_max = 0.1 + 0.5 * 0.8  # top_max_m 0.6 at difficulty 0.8
    wide = np.concatenate([tops(scene(kind, 0.8, seed, top_max_m=0.6)) for seed in range(4)])
    narrow = np.concatenate([tops(scene(kind, 0.8, seed, top_max_m=0.6, top_min_frac=0.9)) for seed in range(4)])
    assert wide.min() < 0.85 * h_max and np.all(wide >= 0.6 * h_max - 1e-4)  # the default: 0.6-1 times the top
    assert np.all(narrow >= 0.9 * h_max - 1e-4) and np.all(narrow <= h_max + 1e-4)
    assert np.allclose(tops(scene(kind, 0.8, 3, top_max_m=0.6, top_min_frac=1.0)), h_max, atol=1e-4)
    for bad in (0.0, 1.2):
        with pytest.raises(ValueError, match="top_min_frac"):
            generate(kind, 0.5, 3, top_min_frac=bad)


@pytest.mark.parametrize("d", DIFFICULTIES)
def test_boxes_crawl_clearance(d):
    s = scene("boxes_crawl", d)
    b = s.boxes
    assert np.all(b.kind == ObstacleType.OVERHANG) and len(b) >= 4
    clearance = b.aabb()[0][:, 2] - ground_under(s, b.center)
    expected = 0.40 - 0.22 * d
    assert clearance.min() == pytest.approx(expected, abs=1e-4)
    assert np.all(clearance <= 1.15 * expected + 1e-4)
    assert np.all(2 * b.half_extents[:, :2].max(1) >= 1.0)  # wide enough to matter


def test_boxes_crawl_supports_reach_the_slab():
    s = boxes_crawl(1.0, 4, supports=True)
    legs = s.boxes.select(s.boxes.kind == ObstacleType.POLE)
    scattered = np.arange(len(s.boxes)) >= s.meta["num_ring_boxes"]  # the ring's slabs have no legs (a way under)
    assert not (s.boxes.kind[~scattered] == ObstacleType.POLE).any()
    slabs = s.boxes.select(scattered & (s.boxes.kind == ObstacleType.OVERHANG))
    assert len(slabs) >= 1 and len(legs) == 2 * len(slabs)
    lo, hi = legs.aabb()
    assert np.abs(lo[:, 2]).max() < 1e-5
    assert hi[:, 2] == pytest.approx(np.repeat(slabs.aabb()[0][:, 2], 2), abs=1e-5)


# navigation -------------------------------------------------------------------------------------

def section_of(sections: np.ndarray, xy: np.ndarray, pad: float = 0.0) -> np.ndarray:
    """Index of the section rectangle (grown by ``pad``) holding each point, -1 for none."""
    inside = ((xy[:, None, 0] >= sections[:, 0] - pad) & (xy[:, None, 0] <= sections[:, 2] + pad)
              & (xy[:, None, 1] >= sections[:, 1] - pad) & (xy[:, None, 1] <= sections[:, 3] + pad))
    assert np.all(inside.sum(1) <= 1)
    return np.where(inside.any(1), inside.argmax(1), -1)


@pytest.mark.parametrize("d", DIFFICULTIES)
def test_navigation_pairs_on_free_ground_inside_sections(d):
    s = scene("navigation", d)
    assert s.sections.shape == (3, 4)
    assert np.all(s.sections[:, 2] - s.sections[:, 0] >= 25) and np.all(s.sections[:, 3] - s.sections[:, 1] >= 6)
    assert len(s.spawns) == len(s.goals) >= 6
    dist = np.linalg.norm(s.goals[:, :2] - s.spawns[:, :2], axis=1)
    assert np.all((dist >= 4.0) & (dist <= 20.0))
    sec_a, sec_b = section_of(s.sections, s.spawns[:, :2]), section_of(s.sections, s.goals[:, :2])
    assert np.all(sec_a >= 0) and np.all(sec_a == sec_b)
    lo, hi = s.boxes.aabb()
    for p in np.concatenate([s.spawns, s.goals]):
        assert p[2] == pytest.approx(float(s.heightfield.height_at(p[0], p[1])), abs=1e-5)
        assert abs(p[2]) < 1e-6  # on the ground, not in a pit
        assert rect_distance(lo, hi, p[:2]).min() >= 0.3  # not in, on or under a box


@pytest.mark.parametrize("d", DIFFICULTIES)
def test_navigation_sections_and_walls(d):
    s = scene("navigation", d)
    t = s.meta["wall_thickness_m"]
    b = s.boxes
    assert np.all(b.section >= 0)
    assert np.array_equal(section_of(s.sections, b.center[:, :2], pad=t + 1e-3), b.section)
    walls = b.select(b.kind == ObstacleType.WALL)
    lo, hi = walls.aabb()
    assert np.all(hi[:, 2] - ground_under(s, walls.center) >= 1.0)
    for k, sec in enumerate(s.sections):  # both long sides walled all along
        mine = walls.section == k
        for y in (sec[1] - t / 2, sec[3] + t / 2):
            for x in np.linspace(sec[0], sec[2], 13):
                covered = mine & (lo[:, 0] <= x) & (hi[:, 0] >= x) & (lo[:, 1] <= y) & (hi[:, 1] >= y)
                assert covered.any()


def test_navigation_obstacles_grow_with_difficulty():
    easy, hard = scene("navigation", 0.0), scene("navigation", 1.0)
    kinds = set(hard.boxes.kind.tolist())
    assert {ObstacleType.BLOCK, ObstacleType.OVERHANG, ObstacleType.POLE, ObstacleType.WALL} <= kinds

    def obstacles(s):
        return int(np.sum(s.boxes.kind != ObstacleType.WALL))
    assert obstacles(hard) > 2 * obstacles(easy)
    over = hard.boxes.select(hard.boxes.kind == ObstacleType.OVERHANG)
    clearance = over.aabb()[0][:, 2] - ground_under(hard, over.center)
    assert clearance.min() >= 0.18 - 1e-4 and clearance.min() < 0.3
    climb = hard.boxes.select(hard.boxes.kind == ObstacleType.BLOCK)
    assert 0.3 < climb.aabb()[1][:, 2].max() <= 0.5 + 1e-4
    # pits cut in the height field inside the sections, 0.1-0.6 m wide at half depth
    hf = hard.heightfield
    widths = []
    for sec in hard.sections:
        for y in hf.origin[1] + R * np.round((np.linspace(sec[1], sec[3], 9) - hf.origin[1]) / R):  # sample rows
            x = np.arange(hf.extent[0], hf.extent[2], 0.005)
            h = hf.height_at(x, np.full_like(x, y))
            widths += [(b - a) * 0.005 for a, b in runs(h < -0.5)]
    assert len(widths) > 0
    assert min(widths) >= 0.1 - 0.011 and max(widths) <= 0.6 + 0.011
    assert max(widths) > 0.3


def test_navigation_is_fast():
    t0 = time.perf_counter()
    generate("navigation", 1.0, 123)
    assert time.perf_counter() - t0 < 1.0


# augmentation -----------------------------------------------------------------------------------

def test_augment_marks_only_new_boxes():
    base = scene("boxes_climb", 0.5)
    aug = augment(base, 1.0, 2)
    n = len(base.boxes)
    assert len(aug.boxes) > n + 3
    assert not aug.boxes.augmentation[:n].any() and aug.boxes.augmentation[n:].all()
    new = aug.boxes.select(aug.boxes.augmentation)
    types = set(new.kind.tolist())
    assert types <= {ObstacleType.WALL, ObstacleType.POLE, ObstacleType.OVERHANG} and len(types) >= 2
    teacher = aug.teacher_view()
    for f in ("center", "half_extents", "quat", "kind", "section"):
        assert np.array_equal(getattr(teacher.boxes, f), getattr(base.boxes, f))
    assert len(base.boxes) == n  # the input scene is unchanged
    lo, hi = new.aabb()
    assert rect_distance(lo, hi, base.spawns[0, :2]).min() >= 0.5
    tilt = np.degrees(np.arccos(np.clip(quat_to_matrix(new.quat)[:, 2, 2], -1, 1)))
    assert tilt.max() > 1.0  # postures vary, not only yaw
    poles = new.select(new.kind == ObstacleType.POLE)
    assert np.all(poles.half_extents[:, 2] > 4 * poles.half_extents[:, 0])  # thin and tall
    over = new.select(new.kind == ObstacleType.OVERHANG)
    assert np.all(over.aabb()[0][:, 2] - ground_under(aug, over.center) >= 0.3)
    assert aug.meta["augmentation"]["count"] == len(new)


def test_augment_zero_adds_nothing():
    base = scene("stairs_up", 0.5)
    assert len(augment(base, 0.0, 1, count=0).boxes) == len(base.boxes) == 0
    assert len(augment(base, 0.0, 1).boxes) == 0
    assert len(augment(base, 0.3, 1, count=5).boxes) == 5


def test_augment_navigation_keeps_off_spawns_and_goals():
    base = scene("navigation", 0.5)
    aug = augment(base, 1.0, 7)
    new = aug.boxes.select(aug.boxes.augmentation)
    assert len(new) > 20
    lo, hi = new.aabb()
    for p in np.concatenate([base.spawns, base.goals]):
        assert rect_distance(lo, hi, p[:2]).min() >= 0.5
    assert np.array_equal(section_of(aug.sections, new.center[:, :2]), new.section)
    assert len(aug.teacher_view().boxes) == len(base.boxes)


# seeds, errors, serialisation -------------------------------------------------------------------

def doc(s: Scene) -> str:
    return json.dumps(s.to_dict(), sort_keys=True)


@pytest.mark.parametrize("kind", list(GENERATORS))
def test_same_seed_same_scene_other_seed_other_scene(kind):
    assert doc(generate(kind, 0.6, 11)) == doc(generate(kind, 0.6, 11))
    if kind == "flat":
        return
    layouts = {doc(generate(kind, 0.6, seed)).split('"meta"')[0] for seed in range(6)}
    assert len(layouts) >= (3 if kind in ("slope", "stairs_up", "stairs_down", "gap") else 6)


def test_generate_rejects_bad_kind_and_difficulty():
    with pytest.raises(ValueError, match="unknown terrain kind 'lava'.*flat.*boxes_crawl.*navigation"):
        generate("lava", 0.5, 0)
    for bad in (-0.1, 1.01, float("nan"), "hard", "0.5", None, True):
        with pytest.raises(ValueError, match="difficulty"):
            generate("gap", bad, 0)


def round_trip_cases():
    yield from ((k, lambda k=k: generate(k, 0.7, 5)) for k in GENERATORS)
    yield "augmented", lambda: augment(generate("navigation", 0.7, 5), 0.7, 5)
    yield "curriculum", lambda: curriculum_layout(["gap", "boxes_crawl"], 2, tile_size_m=5.0)


@pytest.mark.parametrize("name,make", list(round_trip_cases()))
def test_round_trip(name, make):
    s = make()
    back = Scene.from_dict(json.loads(json.dumps(s.to_dict())))
    assert np.allclose(back.heightfield.heights, s.heightfield.heights, atol=1e-5)
    assert back.heightfield.origin == pytest.approx(s.heightfield.origin)
    for f in ("center", "half_extents", "quat"):
        assert np.allclose(getattr(back.boxes, f), getattr(s.boxes, f), atol=1e-6)
    for f in ("kind", "augmentation", "section"):
        assert np.array_equal(getattr(back.boxes, f), getattr(s.boxes, f))
    for f in ("sections", "spawns", "goals"):
        assert np.allclose(getattr(back, f), getattr(s, f), atol=1e-5)
    assert back.meta == s.meta


# curriculum -------------------------------------------------------------------------------------

@lru_cache(maxsize=None)
def curriculum() -> Scene:
    return curriculum_layout(["stairs_up", "gap", "boxes_crawl"], rows=3, tile_size_m=6.0, seed=4, border_m=1.0)


def test_curriculum_layout_and_tile_index():
    s = curriculum()
    t = s.meta["tiles"]
    assert (t["rows"], t["cols"], t["kinds"]) == (3, 3, ["stairs_up", "gap", "boxes_crawl"])
    assert t["difficulty"] == [0.0, 0.5, 1.0]
    assert s.heightfield.extent == pytest.approx((0.0, 0.0, 20.0, 20.0))
    assert len(s.spawns) == 9
    for k, p in enumerate(s.spawns):
        row, col = divmod(k, 3)
        assert tile_index(s, p[0], p[1]) == (row, col)
        assert p[:2] == pytest.approx([1.0 + 6.0 * (row + 0.5), 1.0 + 6.0 * (col + 0.5)])
        assert p[2] == pytest.approx(float(s.heightfield.height_at(p[0], p[1])), abs=1e-6)
    rows, cols = tile_index(s, s.boxes.center[:, 0], s.boxes.center[:, 1])
    assert np.all(cols == 2) and set(rows.tolist()) == {0, 1, 2}  # boxes moved into the crawl column
    assert tile_index(s, -0.5, 3.0) == (-1, -1) and tile_index(s, 19.5, 19.5) == (-1, -1)
    with pytest.raises(ValueError, match="navigation|kinds"):
        curriculum_layout(["navigation"], 2)


def test_curriculum_tile_params_reach_their_kind_and_bad_ones_are_named():
    kw = dict(rows=2, tile_size_m=5.0, seed=1)
    base = curriculum_layout(["gap", "boxes_climb"], **kw)
    high = curriculum_layout(["gap", "boxes_climb"], tile_params={"boxes_climb": {"top_max_m": 0.7}}, **kw)
    assert np.array_equal(high.heightfield.heights, base.heightfield.heights)  # the gap column is unchanged
    assert high.boxes.aabb()[1][:, 2].max() > base.boxes.aabb()[1][:, 2].max() + 0.1
    assert high.meta["tiles"]["tile_meta"][3]["block_height_m"] == pytest.approx(0.7)
    with pytest.raises(ValueError, match="'flat'.*curriculum kinds"):
        curriculum_layout(["gap"], 2, tile_params={"flat": {}})
    with pytest.raises(ValueError, match="tile_params.gap.*'top_max_m'"):
        curriculum_layout(["gap"], 2, tile_params={"gap": {"top_max_m": 0.6}})


def test_curriculum_difficulty_increases_along_rows():
    s = curriculum()
    hf = s.heightfield
    steps, gaps, row_widths, clearances = [], [], [], []
    lo = s.boxes.aabb()[0]
    rows, _ = tile_index(s, s.boxes.center[:, 0], s.boxes.center[:, 1])
    for row in range(3):
        sx, sy = s.spawns[3 * row, :2]  # stairs: step height on the samples along +x
        h = hf.height_at(sx + np.arange(0, 3.0 + 1e-9, R), np.full(31, sy))
        steps.append(np.abs(np.diff(h))[np.abs(np.diff(h)) > 1e-4].mean())
        gx, gy = s.spawns[3 * row + 1, :2]  # gap: pit extent at half depth along +y
        t = np.arange(0, 2.9, 0.005)
        meta = s.meta["tiles"]["tile_meta"][3 * row + 1]  # deeper along the rows too
        pit = runs(hf.height_at(np.full_like(t, gx), gy + t) < -0.5 * meta["pit_depth_m"])
        gaps.append(((pit[0][1] - pit[0][0]) * 0.005, meta["gap_width_m"]))
        row_widths.append(meta["gap_row_width_m"])
        clearances.append(lo[rows == row, 2].min())
    assert steps == pytest.approx([0.05, 0.14, 0.23], abs=1e-4)
    assert row_widths == pytest.approx([0.1, 0.35, 0.6]) and all(abs(m - w) <= 0.011 for m, w in gaps)
    assert clearances == pytest.approx([0.40, 0.29, 0.18], abs=1e-4)


# spawn clearance ------------------------------------------------------------------------------------

CLEAR_KINDS = ("gap", "enclosure", "boxes_climb", "boxes_crawl")


@pytest.mark.parametrize("kind", CLEAR_KINDS)
@pytest.mark.parametrize("d", DIFFICULTIES)
@pytest.mark.parametrize("seed", (3, 11))
def test_spawn_clear_disk_is_free(kind, d, seed):
    """``spawn_clear_m`` is measured from the scene: within that radius of the start the ground is as flat as at the
    start (no pit, no wall) and no box footprint reaches in (no block to start in, no slab to start under)."""
    s = scene(kind, d, seed)
    clear = s.meta["spawn_clear_m"]
    assert clear > 0.4, (kind, clear)  # room for a robot at all
    rho, phi = np.meshgrid(np.linspace(0.0, clear, 40), np.linspace(0.0, 2 * np.pi, 72, endpoint=False))
    x0, y0, z0 = s.spawns[0]
    h = s.heightfield.height_at(x0 + (rho * np.cos(phi)).ravel(), y0 + (rho * np.sin(phi)).ravel())
    np.testing.assert_allclose(h, z0, atol=1e-6)
    if len(s.boxes):
        lo, hi = s.boxes.aabb()
        assert rect_distance(lo, hi, np.array([x0, y0])).min() >= clear - 1e-6
    if kind in ("gap", "enclosure"):  # the height-field radius is tight: two cells further the pit or wall begins
        rho_out = clear + 2.0 * R
        h_out = s.heightfield.height_at(x0 + rho_out * np.cos(phi[:, 0]), y0 + rho_out * np.sin(phi[:, 0]))
        assert np.abs(h_out - z0).max() > 1e-3


def test_spawn_jitter_keeps_robots_inside_the_clear_disk():
    from quadwarp.terrain.curriculum import ROBOT_RADIUS_M, spawn_jitter

    metas = [{"kind": "rough"}, {"spawn_clear_m": 0.5}, {"spawn_clear_m": 1.2}, {"spawn_clear_m": 0.2}]
    j = spawn_jitter(metas, 1.0)
    assert j.shape == (4,) and j.dtype == np.float32
    assert j[0] == 1.0  # no obstacle near the start: the configured jitter
    assert j[1] == pytest.approx((0.5 - ROBOT_RADIUS_M) / math.sqrt(2))
    assert j[2] == pytest.approx((1.2 - ROBOT_RADIUS_M) / math.sqrt(2))
    assert j[3] == 0.0  # too little room: the centre exactly
    assert spawn_jitter(metas, 0.1)[2] == pytest.approx(0.1)  # never more than configured
    # the corner of the jitter square plus the robot's reach stays inside the disk
    for m, jj in zip(metas[1:], j[1:]):
        assert jj * math.sqrt(2) + ROBOT_RADIUS_M <= max(m["spawn_clear_m"], ROBOT_RADIUS_M) + 1e-6


def test_curriculum_tiles_carry_spawn_clearance():
    s = curriculum_layout(["gap", "rough"], rows=2, cols_per_kind=1, tile_size_m=8.0)
    metas = s.meta["tiles"]["tile_meta"]
    assert [("spawn_clear_m" in m) for m in metas] == [True, False, True, False]
