"""experiments/jump_height.py on the CPU (one Newton world per damping: slow)."""

from __future__ import annotations

import json

import pytest


@pytest.mark.slow
def test_less_damping_jumps_higher_and_the_json_is_written(experiment, tmp_path, capsys):
    out = tmp_path / "jump.json"
    r = experiment("jump_height").main(["--damping", "2.0", "0.5", "--out", str(out)])
    hi, lo = r["jumps"]
    assert (hi["joint_damping"], lo["joint_damping"]) == (2.0, 0.5)
    for j in r["jumps"]:  # the robot leaves the ground: the base rises past its standing height (~0.28 m)
        assert j["crouch_base_z_m"] < 0.2 and j["max_base_z_m"] > 0.35 and j["takeoff_vz_m_s"] > 1.0
    assert lo["rise_m"] > hi["rise_m"] + 0.1 and lo["max_joint_speed_rad_s"] > hi["max_joint_speed_rad_s"]
    printed = capsys.readouterr().out  # Warp's own lines may come first
    assert json.loads(out.read_text()) == r == json.loads(printed[printed.index('{\n "device"'):])


def test_negative_damping_is_refused(experiment, capsys):
    with pytest.raises(SystemExit):
        experiment("jump_height").main(["--damping", "-1"])
    assert "--damping values must be >= 0" in capsys.readouterr().err
