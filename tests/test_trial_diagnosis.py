"""experiments/trial_diagnosis.py: its pure parts, and end to end on the CPU with 2 robots (Newton worlds: slow)."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def m(experiment):
    return experiment("trial_diagnosis")


def test_deep_by_outcome_counts_live_steps_only(m):
    deep = np.array([[0, 1, 0], [2, 0, 0], [0, 0, 1]])  # (steps, worlds)
    live = np.array([[True, True, True], [True, True, True], [False, True, True]])
    out = m.deep_by_outcome(deep, live, ["success", "success", "diverged"])
    # world 0's step 2 is after its trial: not counted; world 1 has one deep step of 3
    assert out["success"] == {"worlds": 2, "worlds_with_deep": 1.0, "steps_with_deep": round(2 / 5, 5)}
    assert out["diverged"] == {"worlds": 1, "worlds_with_deep": 1.0, "steps_with_deep": round(1 / 3, 5)}


def test_deep_pairs_by_outcome_groups_live_contacts_by_pair(m):
    live = np.array([[True, True], [True, True], [False, True]])  # (steps, worlds): world 0 ends at step 1
    events = [(0, 0, "FL_foot | terrain", -0.06, 0.40), (1, 0, "FL_foot | terrain", -0.09, 0.45),
              (2, 0, "trunk | terrain", -0.2, 0.3),  # after world 0's trial: not counted
              (2, 1, "FL_foot | terrain", -0.07, 0.02), (2, 1, "trunk | terrain", -0.051, 0.44)]
    out = m.deep_pairs_by_outcome(events, live, ["terminated (tilted)", "success"])
    assert out["terminated (tilted)"] == {"FL_foot | terrain": {"contacts": 2, "worlds": 1, "deepest_m": -0.09,
                                                                "z_m": [0.4, 0.45]}}
    assert list(out["success"]) == ["FL_foot | terrain", "trunk | terrain"]
    assert out["success"]["trunk | terrain"] == {"contacts": 1, "worlds": 1, "deepest_m": -0.051,
                                                 "z_m": [0.44, 0.44]}


def test_contacts_at_end_reads_each_world_at_its_last_live_step(m):
    contacts = np.zeros((3, 2, 2), bool)  # (steps, worlds, shapes)
    contacts[1, 0, 0] = True  # world 0 ends at step 1 on shape "trunk"
    contacts[2, 0, 1] = True  # after its end: not counted
    contacts[2, 1, 1] = True  # world 1 goes to the last step, on "head"
    live = np.array([[True, True], [True, True], [False, True]])
    out = m.contacts_at_end(contacts, live, ["terminated (trunk contact)", "success"], ["trunk", "head"])
    assert out == {"terminated (trunk contact)": {"trunk": 1}, "success": {"head": 1}}


def test_clearance_by_outcome_averages_live_steps_and_each_trial_end(m):
    short = np.array([[0.0, 0.1], [0.2, 0.0], [0.4, 0.3]])  # (steps, worlds)
    live = np.array([[True, True], [True, True], [False, True]])
    out = m.clearance_by_outcome(short, live, ["terminated (trunk contact)", "success"], last_steps=2)
    # world 0 lives steps 0-1 (its step 2 is after its end), world 1 all three
    assert out["terminated (trunk contact)"] == {"worlds": 1, "mean": 0.1, "steps_nonzero": 0.5, "mean_at_end": 0.1}
    assert out["success"] == {"worlds": 1, "mean": round(0.4 / 3, 5), "steps_nonzero": round(2 / 3, 4),
                              "mean_at_end": 0.15}


def test_watch_outside_the_worlds_is_an_error(m, capsys):
    with pytest.raises(SystemExit):
        m.main(["--trials", "2", "--params", "0.3", "0.4", "--watch", "4"])
    assert "--watch: worlds are 0-3" in capsys.readouterr().err


def test_flag_names_reads_the_overflow_bits(m):
    from mujoco_warp import OverflowType

    assert m.flag_names(0) == []
    assert m.flag_names(int(OverflowType.HFIELD | OverflowType.NEFC)) == ["NEFC", "HFIELD"]


@pytest.mark.slow
def test_diverged_trials_reports_each_diverged_world(m, tmp_path):
    # a runaway bound of 1e-4 m/s: both robots "diverge" at their first step, so both are reported
    out = tmp_path / "d.json"
    r = m.main(["--trials", "2", "--params", "0.3", "--time-limit", "0.2", "--last", "2", "--watch", "1",
                "--out", str(out), "env.terminations.diverged_speed=1e-4"])
    assert out.is_file()
    assert r["outcomes"]["0.30"] == {"successes": 0, "diverged": 2}
    assert [w["world"] for w in r["diverged"]] == [0, 1]
    assert all(w["diverged_at_step"] == 0 and len(w["last_steps"]) == 1 for w in r["diverged"])
    assert "contacts_last_steps" in r["diverged"][1] and "contacts_last_steps" not in r["diverged"][0]
    assert r["overflow_share"]["diverged_worlds"]["steps"] == 2  # one live step each
    assert r["overflow_share"]["other_worlds"]["steps"] == 0
    assert sum(v["worlds"] for v in r["deep_contacts"].values()) == 2
    assert set(r["contacts_at_end"]) == {"diverged"}
    assert set(r["deep_pairs"]) <= {"diverged"}  # standing at the spawn: no contact sinks 5 cm
    tc = r["trunk_clearance"]  # standing at the spawn: the belly far above the 0.1 m margin
    assert tc["margin_m"] == 0.1 and tc["by_outcome"]["diverged"]["mean"] == 0.0
