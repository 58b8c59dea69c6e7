"""The end state of skill trials (``quadwarp.eval.trial_state``): the pose terms on hand-set states against NumPy,
the state kept at the step a trial ends, and the medians reported over the failed trials."""

from __future__ import annotations


import numpy as np
import pytest
import torch

from quadwarp.eval import skills as S
from quadwarp.eval.trial_state import STATE_NAMES, failure_summary, failure_table, trial_state


def _state_np(base_pos, base_height, gravity, feet):
    pitch = np.degrees(np.arcsin(np.clip(-gravity[:, 0], -1.0, 1.0)))
    return np.stack([base_pos[:, 0], base_height, pitch, feet[..., 0].max(1), feet[..., 2].max(1)], 1)


def test_trial_state_matches_numpy_and_pitch_is_nose_up_positive():
    rng = np.random.default_rng(0)
    n = 5
    base = rng.uniform(-1, 1, (n, 3)).astype(np.float32)
    height = rng.uniform(0.1, 0.4, n).astype(np.float32)
    th = np.radians(np.array([10.0, -20.0, 0.0, 45.0, 80.0]))
    gravity = np.stack([-np.sin(th), np.zeros(n), -np.cos(th)], 1).astype(np.float32)  # nose up by th
    feet = rng.uniform(-1, 1, (n, 4, 3)).astype(np.float32)
    got = trial_state(*(torch.as_tensor(a) for a in (base, height, gravity, feet))).numpy()
    assert got.shape == (n, len(STATE_NAMES))
    np.testing.assert_allclose(got, _state_np(base, height, gravity, feet), rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(got[:, 2], np.degrees(th), atol=1e-3)


def test_scripted_commands_keep_the_state_of_the_step_a_trial_ended():
    lane = S.scene_lanes(S.skill_scene([("climb", 0.4)]))[0]
    s = S.ScriptedCommands([lane], np.zeros(2, int), 1.0, 4.0, 0.02, torch.device("cpu"))
    pos = torch.tensor([[lane.near_x - 0.3, lane.y, 0.35]] * 2)
    first = torch.arange(10.0).reshape(2, 5)
    s.update(pos, torch.tensor([True, False]), torch.zeros(2, dtype=torch.bool), state=first)
    assert s.end_state[0].tolist() == first[0].tolist() and torch.isnan(s.end_state[1]).all()
    s.update(pos, torch.tensor([True, True]), torch.zeros(2, dtype=torch.bool), state=first + 100.0)
    assert s.end_state[0].tolist() == first[0].tolist()  # ended before: not overwritten
    assert s.end_state[1].tolist() == (first[1] + 100.0).tolist()


def test_failure_summary_and_table():
    near = 4.0
    states = np.array([[3.6, 0.30, 8.0, 3.8, 0.30], [3.7, 0.34, 12.0, 3.9, 0.50], [3.68, 0.32, 10.0, 3.85, 0.40],
                       [np.nan] * 5])  # a diverged world: left out
    f = failure_summary(states, near)
    assert f["failed"] == 3
    assert f["base_x_m"] == pytest.approx(-0.32) and f["front_foot_x_m"] == pytest.approx(-0.15)
    assert f["base_height_m"] == pytest.approx(0.32) and f["pitch_deg"] == pytest.approx(10.0)
    assert f["top_foot_z_m"] == pytest.approx(0.40)
    assert failure_summary(np.zeros((0, 5)), near) is None
    entry = {"param_name": "block_height_m", "results": [{"param": 0.25, "at_failure": None},
                                                         {"param": 0.40, "at_failure": f}]}
    lines = failure_table(entry)
    assert lines[2].startswith("| block_height_m | failed | base x [m]")
    assert lines[4] == "| 0.40 | 3 | -0.32 | 0.32 | 10.0 | -0.15 | 0.40 |" and len(lines) == 6
    assert failure_table({"param_name": "x", "results": [{"param": 0.2, "at_failure": None}]}) == []
