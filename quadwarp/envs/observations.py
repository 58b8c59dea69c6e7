"""Observation terms, each a pure function ``f(env) -> Tensor (N, D)`` of the env's state tensors.

The env argument is anything carrying the tensors named below (the ``LocomotionEnv``, or a
``types.SimpleNamespace`` in tests); frames: ``_w`` world, otherwise the base (body) frame.
Quaternions are (x, y, z, w), as Newton stores them.
"""

from __future__ import annotations

import math

import torch


def quat_rotate(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """``v`` (..., 3) rotated by unit quaternions ``q`` (..., 4) (x, y, z, w): R(q) v."""
    xyz, w = q[..., :3], q[..., 3:4]
    t = 2.0 * torch.cross(xyz, v, dim=-1)
    return v + w * t + torch.cross(xyz, t, dim=-1)


def quat_rotate_inverse(q: torch.Tensor, v: torch.Tensor) -> torch.Tensor:
    """``v`` (N, 3) expressed in the frame rotated by unit quaternions ``q`` (N, 4) (x, y, z, w): R(q)^T v."""
    xyz, w = q[..., :3], q[..., 3:4]
    t = 2.0 * torch.cross(xyz, v, dim=-1)
    return v - w * t + torch.cross(xyz, t, dim=-1)


def quat_yaw(q: torch.Tensor) -> torch.Tensor:
    """Heading [rad] of the base x axis in the ground plane. Shape: (N,)."""
    x, y, z, w = q.unbind(-1)
    return torch.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def wrap_angle(a: torch.Tensor) -> torch.Tensor:
    """Angles wrapped to [-pi, pi)."""
    return torch.remainder(a + math.pi, 2.0 * math.pi) - math.pi


def base_lin_vel(env) -> torch.Tensor:
    """Base linear velocity, base frame [m/s]. Shape: (N, 3)."""
    return env.base_lin_vel


def base_ang_vel(env) -> torch.Tensor:
    """Base angular velocity, base frame [rad/s]. Shape: (N, 3)."""
    return env.base_ang_vel


def projected_gravity(env) -> torch.Tensor:
    """Unit gravity direction in the base frame ((0, 0, -1) upright). Shape: (N, 3)."""
    return env.projected_gravity


def velocity_command(env) -> torch.Tensor:
    """Commanded (vx, vy) [m/s] in the base frame and yaw rate [rad/s]. Shape: (N, 3)."""
    return env.commands


def joint_pos_rel(env) -> torch.Tensor:
    """Joint positions minus the standing pose [rad]. Shape: (N, 12)."""
    return env.joint_pos - env.default_joint_pos


def joint_vel(env) -> torch.Tensor:
    """Joint velocities [rad/s]. Shape: (N, 12)."""
    return env.joint_vel


def last_action(env) -> torch.Tensor:
    """The policy's previous action (as received, before latency). Shape: (N, 12)."""
    return env.actions


def height_map(env) -> torch.Tensor:
    """Delayed multi-layer elevation map, heights relative to the current base z [m], floored at ``env.map_floor_m``
    when that is set (not None). Shape: (N, L, nx, ny)."""
    rel = env.map_delayed - env.base_pos_w[:, 2, None, None, None]
    floor = getattr(env, "map_floor_m", None)
    return rel if floor is None else rel.clamp(min=floor)


POLICY_TERMS = (base_ang_vel, projected_gravity, velocity_command, joint_pos_rel, joint_vel, last_action)
"""Paper eq. 1b proprioception, in order: 3 + 3 + 3 + 12 + 12 + 12 = 45."""
CRITIC_TERMS = POLICY_TERMS + (base_lin_vel,)
"""Asymmetric critic: the policy terms plus the privileged base linear velocity: 48."""
