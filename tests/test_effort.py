"""quadwarp.eval.effort: the joints at the action clip / torque limit near a skill trial's obstacle."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from quadwarp.eval.effort import (NEAR_M, ObstacleEffort, effort_counts_reference, effort_table, effort_text)

DEVICES = ["cpu"] + (["cuda:0"] if torch.cuda.is_available() else [])


@pytest.mark.parametrize("device", DEVICES)
def test_counts_match_the_numpy_reference(device):
    rng = np.random.default_rng(0)
    n, clip = 6, 5.0
    limit = np.array([23.7, 23.7, 45.43] * 4, np.float32)
    near_x = np.array([4.0, 4.0, 4.0, 6.0, 6.0, 6.0], np.float32)
    eff = ObstacleEffort(torch.as_tensor(near_x, device=device), clip, torch.as_tensor(limit, device=device))
    want_clip, want_limit, want_steps = np.zeros((n, 12)), np.zeros((n, 12)), np.zeros(n)
    for _ in range(20):
        x = near_x + rng.uniform(-1.0, 1.0, n).astype(np.float32)
        live = rng.random(n) > 0.2
        a = rng.normal(0.0, 4.0, (n, 12)).astype(np.float32)
        a[0, 1] = clip  # exactly at the clip counts
        tau = (limit * rng.uniform(-1.0, 1.0, (n, 12))).astype(np.float32)
        tau[1, 2] = -limit[2]
        eff.update(*(torch.as_tensor(v, device=device) for v in (x, live, a, tau)))
        near = live & (np.abs(x - near_x) < NEAR_M)
        c, lim = effort_counts_reference(near, a, tau, clip, limit)
        want_clip += c
        want_limit += lim
        want_steps += near
    np.testing.assert_array_equal(eff.steps.cpu().numpy(), want_steps)
    np.testing.assert_array_equal(eff.at_clip.cpu().numpy(), want_clip)
    np.testing.assert_array_equal(eff.at_limit.cpu().numpy(), want_limit)
    w = np.array([True, True, True, False, False, False])
    s = eff.summary(w)
    assert s["steps_per_trial"] == pytest.approx(want_steps[w].mean(), abs=0.05)
    assert s["action_at_clip"]["FL_thigh"] == pytest.approx(want_clip[w, 1].sum() / want_steps[w].sum(), abs=1e-3)
    assert list(s["torque_at_limit"])[:3] == ["FL_hip", "FL_thigh", "FL_calf"] and len(s["torque_at_limit"]) == 12


def test_text_and_table_name_the_pinned_joints_highest_first():
    eff = {"near_m": NEAR_M, "steps_per_trial": 120.0,
           "action_at_clip": {"FL_thigh": 0.65, "FR_thigh": 0.67, "RR_calf": 0.02},
           "torque_at_limit": {"FL_thigh": 0.01}}
    assert effort_text(eff) == "FR_thigh 0.67, FL_thigh 0.65 / -"
    assert effort_text(None) == "-"
    lines = effort_table({"param_name": "block_height_m", "results": [{"param": 0.45, "at_obstacle": eff},
                                                                       {"param": 0.5, "at_obstacle": None}]})
    assert "| 0.45 | 120 | FR_thigh 0.67, FL_thigh 0.65 / - |" in lines and not any("| 0.50 |" in x for x in lines)
    assert effort_table({"param_name": "h", "results": [{"param": 0.3}]}) == []
