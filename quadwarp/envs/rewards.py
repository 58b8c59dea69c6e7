"""Reward terms, each a pure function ``f(env, **params) -> Tensor (N,)``; the config lists them with weights.

The env sums ``weight * f(env, **params) * step_dt`` over the terms (as mjlab / legged_gym do), so
weights are per second. Terms read only the env's state tensors (see ``observations`` for frames):

``base_lin_vel``, ``base_ang_vel`` (N, 3) base frame; ``projected_gravity`` (N, 3); ``base_height`` (N,) base
z above the ground under it [m]; ``commands`` (N, 3) (vx, vy, wz); ``heading_error`` (N,) wrapped
yaw - target yaw [rad]; ``direction_aware`` bool; ``joint_pos``, ``joint_vel``, ``joint_acc``,
``torques``, ``actions``, ``prev_actions`` (N, 12); ``soft_joint_limits`` (12, 2);
``contact_force_norm`` (N, S) per robot shape [N]; ``shape_groups`` dict name -> LongTensor of
shape indices ("trunk", "hip", "thigh", "calf", "foot"); ``feet_idx`` (4,) the feet's shape indices;
``feet_pos_w`` (N, 4, 3) foot centres, world frame [m]; ``feet_air_time``, ``feet_first_contact`` (N, 4);
``terminated`` (N,) bool.
"""

from __future__ import annotations

import torch


def track_lin_vel_xy(env, sigma: float = 0.25) -> torch.Tensor:
    """exp(-|v_xy - c_xy|^2 / sigma), times (cos(theta_error) + 1) / 2 when ``env.direction_aware`` (paper eq. 3)."""
    err = torch.sum(torch.square(env.commands[:, :2] - env.base_lin_vel[:, :2]), dim=1)
    r = torch.exp(-err / sigma)
    if env.direction_aware:
        r = r * 0.5 * (torch.cos(env.heading_error) + 1.0)
    return r


def track_ang_vel_z(env, sigma: float = 0.25) -> torch.Tensor:
    """exp(-(c_wz - w_z)^2 / sigma); c_wz is lambda * heading error when direction-aware, else sampled."""
    return torch.exp(-torch.square(env.commands[:, 2] - env.base_ang_vel[:, 2]) / sigma)


def lin_vel_z(env) -> torch.Tensor:
    """Squared vertical base velocity [m^2/s^2]."""
    return torch.square(env.base_lin_vel[:, 2])


def ang_vel_xy(env) -> torch.Tensor:
    """Squared roll and pitch rates [rad^2/s^2]."""
    return torch.sum(torch.square(env.base_ang_vel[:, :2]), dim=1)


def flat_orientation(env) -> torch.Tensor:
    """Squared xy of the projected gravity: 0 upright."""
    return torch.sum(torch.square(env.projected_gravity[:, :2]), dim=1)


def base_height(env, target: float = 0.3) -> torch.Tensor:
    """Squared error of the base height above the ground under it [m^2]."""
    return torch.square(env.base_height - target)


def torques(env) -> torch.Tensor:
    """Sum of squared joint torques [N^2 m^2]."""
    return torch.sum(torch.square(env.torques), dim=1)


def joint_acc(env) -> torch.Tensor:
    """Sum of squared joint accelerations [rad^2/s^4] (finite difference over a policy step)."""
    return torch.sum(torch.square(env.joint_acc), dim=1)


def action_rate(env) -> torch.Tensor:
    """Sum of squared action changes between policy steps."""
    return torch.sum(torch.square(env.actions - env.prev_actions), dim=1)


def joint_pos_limits(env) -> torch.Tensor:
    """Sum of joint-angle excursions beyond the soft limits [rad]."""
    lo, hi = env.soft_joint_limits[:, 0], env.soft_joint_limits[:, 1]
    return torch.sum((lo - env.joint_pos).clamp(min=0.0) + (env.joint_pos - hi).clamp(min=0.0), dim=1)


def collision(env, groups: tuple[str, ...] = ("thigh", "calf"), threshold: float = 1.0) -> torch.Tensor:
    """Number of shapes of ``groups`` pressed by more than ``threshold`` [N]."""
    idx = torch.cat([env.shape_groups[g] for g in groups])
    return torch.sum((env.contact_force_norm[:, idx] > threshold).float(), dim=1)


def feet_air_time(env, threshold: float = 0.5, min_command: float = 0.1) -> torch.Tensor:
    """Sum over feet touching down this step of (air time - ``threshold``) [s]; 0 when the xy command is small."""
    r = torch.sum((env.feet_air_time - threshold) * env.feet_first_contact.float(), dim=1)
    return r * (torch.norm(env.commands[:, :2], dim=1) > min_command).float()


def feet_in_pit(env, below_m: float = 0.03, threshold: float = 1.0) -> torch.Tensor:
    """Number of feet pressed (> ``threshold`` [N]) more than ``below_m`` under z = 0: on terrains whose walking
    surface is z = 0 (the gap tiles), feet on a pit's floor or walls."""
    down = env.contact_force_norm[:, env.feet_idx] > threshold
    return torch.sum((down & (env.feet_pos_w[..., 2] < -below_m)).float(), dim=1)


def stall(env, min_command: float = 0.2, ratio: float = 0.25) -> torch.Tensor:
    """1 where the xy command asks for more than ``min_command`` [m/s] and the base moves along it at less than
    ``ratio`` of that speed: standing in front of an obstacle when told to go. With it (a negative weight above the
    yaw-tracking reward's) standing costs more than a failed try, whose episode ends at 0: the specialists' runs
    settled on stopping at every pit, block and slab they could not yet cross."""
    c = env.commands[:, :2]
    speed = torch.norm(c, dim=1)
    along = torch.sum(env.base_lin_vel[:, :2] * c, dim=1) / speed.clamp_min(1e-6)
    return ((speed > min_command) & (along < ratio * speed)).float()


def penetration_depth(env, speed_floor: float = 1e-3) -> torch.Tensor:
    """Sum over the penetrable bodies' sample points of depth in the terrain [m] times (speed + ``speed_floor``)
    [m/s]: Robot Parkour Learning's soft-dynamics penalty (``sim.penetrable_bodies``; 0 without them). Their floor,
    1e-3, lets a body resting in an edge cost almost nothing; a floor of 1 charges resting depth too."""
    return torch.sum(env.penetration * (env.penetration_speed + speed_floor), dim=1)


def penetration_volume(env, speed_floor: float = 1e-3) -> torch.Tensor:
    """Sum over the penetrable bodies' sample points inside the terrain of (speed + ``speed_floor``) [m/s]: how
    much of the body is in, at what speed (Robot Parkour Learning's volume term)."""
    return torch.sum((env.penetration > 0.0) * (env.penetration_speed + speed_floor), dim=1)


def trunk_clearance(env, margin: float = 0.1) -> torch.Tensor:
    """Sum over the trunk's sample points of how much closer than ``margin`` [m] each comes to the terrain (height
    field or box; 0 beyond ``margin``, at most ``margin`` per point) [m]: a penalty (negative weight) that grows as the
    belly nears an edge, before the contact that ends the episode (climbing's misses at 0.45 m: the trunk on the
    block's edge as the rear legs leave the ground; at 0.45 m on a box, the head's sphere on the block).
    ``env.trunk_clearance`` (N, P): the points' clearance, the head's sphere and cylinder from their surface."""
    return torch.sum((margin - env.trunk_clearance).clamp(0.0, margin), dim=1)


def termination(env) -> torch.Tensor:
    """1 where the episode terminated (not truncated) this step."""
    return env.terminated.float()


REWARDS = {f.__name__: f for f in (track_lin_vel_xy, track_ang_vel_z, lin_vel_z, ang_vel_xy, flat_orientation,
                                   base_height, torques, joint_acc, action_rate, joint_pos_limits, collision,
                                   feet_air_time, feet_in_pit, stall, penetration_depth, penetration_volume,
                                   trunk_clearance, termination)}
"""Reward terms by config name."""
