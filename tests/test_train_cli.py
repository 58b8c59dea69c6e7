"""``quadwarp train`` and ``quadwarp play`` end to end on the CPU with 2 robots (Newton worlds: slow)."""

from __future__ import annotations

import json

import pytest

from quadwarp.cli import main

TINY = ["env.terrain.rows=2", "env.terrain.cols_per_kind=1", "env.terrain.kinds=[flat,rough]"]


@pytest.mark.slow
def test_train_with_live_viewer_then_play_with_recording(tmp_path, capsys):
    args = ["train", "configs/locomotion/walk.yaml", "--num-envs", "2", "--device", "cpu", "--viewer", "--port", "0",
            "ppo.max_iterations=2", "ppo.num_steps_per_env=6", f"ppo.run_root={tmp_path}", "ppo.tensorboard=false",
            *TINY]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "live viewer at http://127.0.0.1:" in out and "it 2/2" in out
    run = next((tmp_path / "walk").iterdir())
    assert (run / "checkpoints" / "latest.pt").is_file() and (run / "config.yaml").is_file()
    rows = (run / "metrics.csv").read_text().strip().splitlines()
    assert len(rows) == 3 and rows[0].startswith("iteration,")
    rec = tmp_path / "rec" / "play.npz"
    assert main(["play", str(run), "--num-envs", "2", "--steps", "12", "--device", "cpu", "--record", str(rec),
                 *TINY]) == 0
    stats = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert stats["steps"] == 12 and 0.0 <= stats["fall_rate"] <= 1.0 and stats["mean_lin_vel_error_mps"] >= 0
    by_kind = stats["by_kind"]  # the 2 robots start in the first two columns: flat and rough
    assert [k for k, v in by_kind.items() if v["robots"]] == ["flat", "rough"]
    assert sum(v["episodes_ended"] for v in by_kind.values()) == stats["episodes_ended"]
    mean_err = sum(v["mean_lin_vel_error_mps"] * v["robots"] for v in by_kind.values()) / 2
    assert abs(mean_err - stats["mean_lin_vel_error_mps"]) < 1e-4
    from quadwarp.recording import load_recording

    r = load_recording(rec)
    assert r.poses.shape == (12, 2, 7) and r.joint_angles.shape == (12, 2, 12) and r.maps.shape == (12, 1, 3, 20, 10)
    assert r.load_scene().heightfield.shape[0] > 10
