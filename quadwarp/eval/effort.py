"""How hard the legs work at a skill trial's obstacle: which joints sit at the action clip or the torque limit.

``eval skills`` counts, over the policy steps where a live trial's base is within ``NEAR_M`` of its obstacle's
near side, how often each joint's raw action (the policy's, before the env clips it) is at ``clip_actions`` and how
often its torque is at ``TORQUE_AT_LIMIT`` of its limit. A joint pinned at the clip wants a target the action range
cannot give (climb's front thighs at 0.45 m, 2026-12-22e); one pinned at the torque limit lacks strength. The
reference is :func:`effort_counts_reference` (NumPy), used by the tests.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import torch

NEAR_M = 0.5
"""Half width of the window around the obstacle's near side (base x) [m]."""
TORQUE_AT_LIMIT = 0.98
"""A torque at this share of its limit or more counts as at the limit."""
LEGS = ("FL", "FR", "RL", "RR")
JOINTS = ("hip", "thigh", "calf")


def effort_counts_reference(near: np.ndarray, actions: np.ndarray, torques: np.ndarray, clip: float,
                            torque_limit: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One step's counts per world and joint: (raw action at the clip, torque at the limit), each where ``near``
    (N,) holds. ``actions``, ``torques``: (N, 12); ``torque_limit``: (12,). Shapes: (N, 12), (N, 12)."""
    m = near[:, None].astype(np.float64)
    at_clip = (np.abs(actions) >= clip * (1.0 - 1e-6)) * m
    at_limit = (np.abs(torques) >= TORQUE_AT_LIMIT * torque_limit) * m
    return at_clip, at_limit


class ObstacleEffort:
    """Per world: the steps near the obstacle and, per joint, those with the action at the clip and the torque at the
    limit (tensors on the env's device, allocated once)."""

    def __init__(self, near_x: torch.Tensor, clip: float, torque_limit: torch.Tensor):
        self.near_x, self.clip, self.torque_limit = near_x, float(clip), torque_limit
        n, nj = near_x.shape[0], torque_limit.shape[0]
        f32 = dict(device=near_x.device, dtype=torch.float32)
        self.steps = torch.zeros(n, **f32)
        self.at_clip = torch.zeros(n, nj, **f32)
        self.at_limit = torch.zeros(n, nj, **f32)

    def update(self, base_x: torch.Tensor, live: torch.Tensor, actions: torch.Tensor, torques: torch.Tensor) -> None:
        """Count one policy step: ``base_x`` (N,), ``live`` (N,) bool, raw ``actions`` and ``torques`` (N, 12)."""
        near = (live & ((base_x - self.near_x).abs() < NEAR_M)).float()
        self.steps += near
        self.at_clip += (actions.abs() >= self.clip * (1.0 - 1e-6)).float() * near[:, None]
        self.at_limit += (torques.abs() >= TORQUE_AT_LIMIT * self.torque_limit).float() * near[:, None]

    def summary(self, worlds: np.ndarray) -> dict[str, Any]:
        """Over the boolean mask ``worlds``: mean steps near the obstacle a trial, and per joint ("FL_thigh") the
        share of those steps at the action clip and at the torque limit."""
        steps = self.steps.cpu().numpy()[worlds]
        total = max(float(steps.sum()), 1.0)
        names = [f"{leg}_{j}" for leg in LEGS for j in JOINTS]

        def shares(counts: torch.Tensor) -> dict[str, float]:
            c = counts.cpu().numpy()[worlds].sum(0) / total
            return {k: round(float(v), 3) for k, v in zip(names, c)}

        return {"near_m": NEAR_M, "steps_per_trial": round(float(steps.mean()), 1) if len(steps) else 0.0,
                "action_at_clip": shares(self.at_clip), "torque_at_limit": shares(self.at_limit)}


def effort_text(effort: dict[str, Any] | None, at_least: float = 0.05) -> str:
    """A table cell: the joints at the clip / the torque limit in ``at_least`` of the steps or more, highest first
    ("FR_thigh 0.67, FL_thigh 0.65 / -")."""
    if not effort:
        return "-"

    def top(d: dict[str, float]) -> str:
        hits = sorted(((v, k) for k, v in d.items() if v >= at_least), reverse=True)
        return ", ".join(f"{k} {v:.2f}" for v, k in hits) or "-"

    return f"{top(effort['action_at_clip'])} / {top(effort['torque_at_limit'])}"


def effort_table(entry: dict[str, Any]) -> list[str]:
    """Markdown lines: per parameter of one skill's results, the steps near the obstacle and :func:`effort_text`."""
    rows = [r for r in entry["results"] if r.get("at_obstacle")]
    if not rows:
        return []
    lines = [f"At the obstacle (base within {NEAR_M} m of its near side), the joints whose raw action sat at the clip "
             f"/ whose torque sat at >= {TORQUE_AT_LIMIT:.0%} of its limit, as a share of those steps (>= 0.05):", "",
             f"| {entry['param_name']} | steps a trial | at the action clip / at the torque limit |",
             "| --- | --- | --- |"]
    lines += [f"| {r['param']:.2f} | {r['at_obstacle']['steps_per_trial']:.0f} | {effort_text(r['at_obstacle'])} |"
              for r in rows]
    return lines + [""]
