"""How a skill trial looked when it ended: the robot's pose and feet at its last step, relative to its obstacle.

``eval skills`` keeps each trial's :func:`trial_state` at the step it ended (``ScriptedCommands.end_state``) and
reports, per parameter, the medians over the failed trials (:func:`failure_summary`, ``skills.md``'s third table):
whether a climb failed with the base short of the face and a front foot still low, a leap with the base over the
pit, a crawl with the trunk pitched under the slab. x is measured from the obstacle's near side.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import torch

STATE_NAMES: tuple[str, ...] = ("base_x_m", "base_height_m", "pitch_deg", "front_foot_x_m", "top_foot_z_m")
"""The columns of :func:`trial_state`: base x [m], base height over the ground under it [m], pitch [deg, nose up
positive], the front-most foot's x [m] and the highest foot's z [m] (world frame)."""


def trial_state(base_pos: torch.Tensor, base_height: torch.Tensor, projected_gravity: torch.Tensor,
                feet_pos: torch.Tensor) -> torch.Tensor:
    """Each world's :data:`STATE_NAMES` from base positions (N, 3), base heights (N,), gravity in the base frame
    (N, 3) and feet positions (N, F, 3). Shape: (N, 5)."""
    pitch = torch.rad2deg(torch.asin((-projected_gravity[:, 0]).clamp(-1.0, 1.0)))
    return torch.stack([base_pos[:, 0], base_height, pitch, feet_pos[..., 0].amax(1), feet_pos[..., 2].amax(1)], 1)


def failure_summary(states: np.ndarray, near_x: float) -> dict[str, Any] | None:
    """Medians of the failed trials' end states (M, 5), x from the obstacle's near side ``near_x``, and how many
    trials they are; None for no failures. Worlds whose state is not finite (diverged) are left out."""
    states = np.asarray(states, dtype=np.float64).reshape(-1, len(STATE_NAMES))
    states = states[np.isfinite(states).all(1)]
    if not len(states):
        return None
    med = np.median(states, 0)
    for k, name in enumerate(STATE_NAMES):
        if name.endswith("_x_m"):
            med[k] -= near_x
    return {"failed": int(len(states)), **{n: round(float(v), 3) for n, v in zip(STATE_NAMES, med)}}


def failure_table(entry: dict[str, Any]) -> list[str]:
    """Markdown lines: per parameter, :func:`failure_summary`'s medians (none when no trial of the skill failed)."""
    rows = [r for r in entry["results"] if r.get("at_failure")]
    if not rows:
        return []
    head = ["failed", "base x [m]", "base height [m]", "pitch [deg]", "front foot x [m]", "top foot z [m]"]
    lines = ["State of the failed trials at their last step (medians; x from the obstacle's near side, pitch nose "
             "up positive):", "", f"| {entry['param_name']} | " + " | ".join(head) + " |",
             "| --- |" + " --- |" * len(head)]
    for r in rows:
        f = r["at_failure"]
        cells = [str(f["failed"])] + [_num(n, f[n]) for n in STATE_NAMES]
        lines.append(f"| {r['param']:.2f} | " + " | ".join(cells) + " |")
    return lines + [""]


def _num(name: str, v: float | None) -> str:
    if v is None or not math.isfinite(v):
        return "-"
    return f"{v:+.2f}" if name.endswith("_x_m") else f"{v:.1f}" if name == "pitch_deg" else f"{v:.2f}"
