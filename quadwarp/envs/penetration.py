"""Soft dynamics (Robot Parkour Learning, paper ref. [5]): how deep sample points of the penetrable bodies
(``sim.penetrable_bodies``, whose shapes collide with nothing) sit inside the terrain, for the penetration rewards.

Points are fixed in their body's frame (``shape_points``): for a box shape a 5 x 2 x 2 grid over its surface
(corners, edge midpoints and the points between), for any other shape its centre. A point's depth is the larger of
how far it lies below the height field (``ground - z``) and how far inside the nearest face of a box it lies (boxes of
any pose; 0 outside). The trunk's clearance (``trunk_clearance`` reward) reads the same points on a colliding trunk:
the height above the height field or the distance to the nearest box, whichever is less, less the shape's
``shape_radius`` (the head's sphere and cylinder count from their surface, not their centre). All functions are pure;
``tests/test_penetration.py`` holds their NumPy references.
"""

from __future__ import annotations

import numpy as np
import torch

from ..terrain.scene import quat_to_matrix
from .observations import quat_rotate, quat_rotate_inverse

TERMS = ("penetration_depth", "penetration_volume")
"""The reward terms (``quadwarp.envs.rewards``) that read these depths: they need penetrable bodies."""

BOX_GRID = (np.linspace(-1.0, 1.0, 5), np.array([-1.0, 1.0]), np.array([-1.0, 1.0]))
"""A box shape's sample points, as fractions of its half extents along x, y and z."""


def shape_points(is_box: bool, half_extents, position, quat_xyzw) -> np.ndarray:
    """Sample points (P, 3) [m] of one shape in its body's frame: the ``BOX_GRID`` of a box (``half_extents`` its
    half sizes; ``position`` and ``quat_xyzw`` its pose in the body), else the shape's centre."""
    pos = np.asarray(position, np.float64)[:3]
    if not is_box:
        return pos[None].astype(np.float32)
    gx, gy, gz = np.meshgrid(*BOX_GRID, indexing="ij")
    local = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], 1) * np.asarray(half_extents, np.float64)[:3]
    return (local @ quat_to_matrix(quat_xyzw).T + pos).astype(np.float32)


ROUND = {"sphere": (0,), "capsule": (0,), "cylinder": (0, 1)}
"""The shapes whose one sample point is their centre, and the size components (radius, half height) whose least
is the distance from that centre to their nearest surface point."""


def shape_radius(kind: str, size) -> float:
    """How far a shape's surface lies at least from its sample points (``shape_points``) [m]: 0 for a box (its points
    lie on its surface) and any shape not in ``ROUND``; a sphere's or capsule's radius; a cylinder's radius or half
    height, whichever is less (the Go2's head: a sphere of 0.047 m and an upright cylinder of 0.05 m by 0.045 m)."""
    comps = ROUND.get(kind)
    return 0.0 if comps is None else float(min(float(size[i]) for i in comps))


def points_world(body_q: torch.Tensor, body_qd: torch.Tensor, local: torch.Tensor, body: torch.Tensor):
    """World positions and speeds of body-fixed points: ``body_q`` (N, B, 7) poses (pos, quat xyzw), ``body_qd``
    (N, B, 6) twists (linear, angular; world frame), ``local`` (P, 3) points in the frames of bodies ``body`` (P,).
    Returns positions (N, P, 3) [m] and speeds (N, P) [m/s], the speed as v + w x r about the body origin (the
    twist's linear part is the COM's: off by |w| times the COM's offset, 2 cm on the Go2's trunk)."""
    q = body_q[:, body]
    r = quat_rotate(q[..., 3:], local.expand(q.shape[0], -1, -1))
    qd = body_qd[:, body]
    vel = qd[..., :3] + torch.cross(qd[..., 3:], r, dim=-1)
    return q[..., :3] + r, torch.linalg.vector_norm(vel, dim=-1)


def _box_local(points: torch.Tensor, center: torch.Tensor, quat: torch.Tensor) -> torch.Tensor:
    """Points (N, P, 3) in the frames of each world's K boxes (centres (N, K, 3), quaternions (N, K, 4) xyzw):
    (N, P, K, 3)."""
    n, p, k = points.shape[0], points.shape[1], center.shape[1]
    d = points[:, :, None, :] - center[:, None]
    return quat_rotate_inverse(quat[:, None].expand(n, p, k, 4).reshape(-1, 4), d.reshape(-1, 3)).view(n, p, k, 3)


def box_depth(points: torch.Tensor, center: torch.Tensor, quat: torch.Tensor, half: torch.Tensor,
              valid: torch.Tensor) -> torch.Tensor:
    """Depth (N, P) [m] of points (N, P, 3) inside the deepest of each world's boxes: ``center`` (N, K, 3), ``quat``
    (N, K, 4) xyzw, ``half`` (N, K, 3) half extents, ``valid`` (N, K) which slots hold a box; 0 outside all."""
    if center.shape[1] == 0:
        return points.new_zeros(points.shape[:2])
    local = _box_local(points, center, quat)
    inside = (half[:, None] - local.abs()).amin(-1)  # distance to the nearest face, > 0 inside
    inside = torch.where(valid[:, None], inside, torch.zeros_like(inside))
    return inside.amax(-1).clamp_min(0.0)


def heightfield_depth(points: torch.Tensor, ground: torch.Tensor) -> torch.Tensor:
    """Depth (N, P) [m] of points (N, P, 3) below the ground ``ground`` (N, P) [m] under them; 0 above it."""
    return (ground - points[..., 2]).clamp_min(0.0)


def box_distance(points: torch.Tensor, center: torch.Tensor, quat: torch.Tensor, half: torch.Tensor,
                 valid: torch.Tensor, far: float = 1.0e3) -> torch.Tensor:
    """Signed distance (N, P) [m] of points (N, P, 3) to the nearest of each world's boxes (as ``box_depth``'s
    arguments): the Euclidean distance to its surface outside, minus the depth inside; ``far`` with no box."""
    if center.shape[1] == 0:
        return points.new_full(points.shape[:2], far)
    excess = _box_local(points, center, quat).abs() - half[:, None]  # > 0 along the axes the point lies beyond the box
    outside = torch.linalg.vector_norm(excess.clamp_min(0.0), dim=-1)
    dist = outside + excess.amax(-1).clamp_max(0.0)  # the second part is minus the depth, for a point inside
    dist = torch.where(valid[:, None], dist, torch.full_like(dist, far))
    return dist.amin(-1)


def clearance(points: torch.Tensor, ground: torch.Tensor, box_dist: torch.Tensor) -> torch.Tensor:
    """Clearance (N, P) [m] of points (N, P, 3): their height above the ground ``ground`` (N, P) under them or their
    distance ``box_dist`` (N, P) to the nearest box, whichever is less (negative inside the terrain)."""
    return torch.minimum(points[..., 2] - ground, box_dist)
