"""``quadwarp train`` and ``quadwarp play`` end to end on the CPU with 2 robots (Newton worlds: slow)."""

from __future__ import annotations

import json
import re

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
    built = re.search(r"run folder: .*\(2 envs x 1 process\(es\) on cpu; env and trainer built in ([0-9.]+) s\)", out)
    assert built and float(built.group(1)) > 0  # what a GPU segment spends before its first iteration
    run = next((tmp_path / "walk").iterdir())
    assert (run / "checkpoints" / "latest.pt").is_file() and (run / "config.yaml").is_file()
    rows = (run / "metrics.csv").read_text().strip().splitlines()
    assert len(rows) == 3 and rows[0].startswith("iteration,")
    # a resumed segment is logged beside the first; curves sums them up per card
    assert main(["train", "configs/locomotion/walk.yaml", "--num-envs", "2", "--device", "cpu", "--resume", str(run),
                 "ppo.max_iterations=3", "ppo.num_steps_per_env=6", "ppo.tensorboard=false", *TINY]) == 0
    segs = [json.loads(x) for x in (run / "segments.jsonl").read_text().splitlines()]
    assert [(g["from_iteration"], g["to_iteration"], g["device_name"], g["num_envs"]) for g in segs] == [
        (0, 2, "cpu", 2), (2, 3, "cpu", 2)]
    assert segs[1]["env_steps"] == 3 * 2 * 6 and all(g["seconds"] > 0 for g in segs)
    capsys.readouterr()
    assert main(["curves", str(run), "--out", str(tmp_path / "c.png")]) == 0
    training = json.loads(capsys.readouterr().out)["training"]
    assert training["iterations"] == 3 and training["segments"] == 2 and training["metrics_seconds"] > 0
    assert training["by_device"]["cpu"]["iterations"] == 3 and training["by_device"]["cpu"]["segments"] == 2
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


def test_segments_log_names_a_bad_line_and_runs_without_one(tmp_path):
    from quadwarp.learn.segments import read_segments, record_segment, training_summary

    (tmp_path / "metrics.csv").write_text("iteration,env_steps,collection_s,learn_s\n1,10,0.5,0.25\n2,20,0.5,0.25\n")
    assert training_summary(tmp_path) == {"iterations": 2, "env_steps": 20, "metrics_seconds": 1.5, "segments": 0,
                                          "by_device": {}}  # a run from before the log
    record_segment(tmp_path, 0.0, 0, 2, 20, "cpu", 4)
    assert training_summary(tmp_path)["by_device"] == {"cpu": {"segments": 1, "seconds": pytest.approx(
        read_segments(tmp_path)[0]["seconds"]), "iterations": 2}}
    with (tmp_path / "segments.jsonl").open("a") as f:
        f.write("{not json\n")
    with pytest.raises(ValueError, match="segments.jsonl, line 2: not JSON"):
        read_segments(tmp_path)


def test_a_resumed_segment_keeps_the_runs_first_init_from(tmp_path):
    from quadwarp.config import save_config
    from quadwarp.learn.train import TrainConfig, config_to_save

    first = TrainConfig()
    first.ppo.init_from = "/somewhere/checkpoints/crawl/policy.pt"
    save_config(first, tmp_path / "config.yaml")
    resumed = TrainConfig()  # the same experiment file, resumed with --resume: no init_from of its own
    saved = config_to_save(resumed, tmp_path)
    assert saved.ppo.init_from == "/somewhere/checkpoints/crawl/policy.pt" and resumed.ppo.init_from is None
    assert saved.env == resumed.env and saved.ppo.learning_rate == resumed.ppo.learning_rate
    resumed.ppo.init_from = "/elsewhere/policy.pt"  # one given on the command line wins
    assert config_to_save(resumed, tmp_path).ppo.init_from == "/elsewhere/policy.pt"
    assert config_to_save(TrainConfig(), None).ppo.init_from is None  # a new run
    assert config_to_save(TrainConfig(), tmp_path / "no_run").ppo.init_from is None
