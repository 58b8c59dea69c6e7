"""quadwarp.learn.keep: a run's policy and history kept in a committed folder, merged across runs."""

import csv
import json

import pytest
import torch

from quadwarp.learn.keep import keep_run, main


def make_run(path, iterations, cols=("iteration", "env_steps", "mean_return"), segment=None):
    (path / "checkpoints").mkdir(parents=True)
    torch.save({"iteration": iterations[-1], "total_env_steps": 100 * iterations[-1], "model": {"w": torch.ones(2)},
                "config": {}}, path / "checkpoints" / "policy.pt")
    with (path / "metrics.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        for it in iterations:
            w.writerow({c: (it if c == "iteration" else float(it)) for c in cols})
    (path / "config.yaml").write_text(f"last: {iterations[-1]}\n")
    if segment:
        (path / "segments.jsonl").write_text(json.dumps(segment) + "\n")
    return path


def rows(path):
    with path.open() as f:
        return list(csv.DictReader(f))


def test_keep_merges_history_across_runs(tmp_path):
    dest = tmp_path / "kept"
    seg1 = {"started": "2026-12-14T01:00:00", "from_iteration": 0, "to_iteration": 3, "seconds": 10.0}
    seg2 = {"started": "2026-12-15T01:00:00", "from_iteration": 2, "to_iteration": 5, "seconds": 20.0}
    a = make_run(tmp_path / "a", [1, 2, 3], segment=seg1)
    out = keep_run(a, dest)
    assert out["iteration"] == 3 and out["metrics_rows"] == 3 and out["segments"] == 1
    # a later run starts from the kept policy at iteration 2 (repeating iteration 3) and logs one more column
    b = make_run(tmp_path / "b", [3, 4, 5], cols=("iteration", "env_steps", "mean_return", "extra"), segment=seg2)
    out = keep_run(b, dest)
    got = rows(dest / "metrics.csv")
    assert [r["iteration"] for r in got] == ["1", "2", "3", "4", "5"]
    assert got[0]["extra"] == "" and got[-1]["extra"] == "5.0"
    assert [json.loads(x)["to_iteration"] for x in (dest / "segments.jsonl").read_text().splitlines()] == [3, 5]
    assert torch.load(dest / "policy.pt", weights_only=True)["iteration"] == 5
    assert (dest / "config.yaml").read_text() == "last: 5\n"
    keep_run(b, dest)  # keeping the same run twice changes nothing
    assert len(rows(dest / "metrics.csv")) == 5 and len((dest / "segments.jsonl").read_text().splitlines()) == 2
    assert not list(dest.glob("*.tmp"))


def test_keep_rejects_a_folder_without_a_policy(tmp_path, capsys):
    (tmp_path / "run").mkdir()
    with pytest.raises(FileNotFoundError, match="policy.pt"):
        keep_run(tmp_path / "run", tmp_path / "kept")
    assert main([str(tmp_path / "run"), str(tmp_path / "kept")]) == 2
    assert "no checkpoints/policy.pt" in capsys.readouterr().err
    assert not (tmp_path / "kept").exists()


def test_keep_rejects_a_checkpoint_that_is_not_a_policy(tmp_path):
    run = make_run(tmp_path / "run", [1, 2])
    torch.save({"iteration": 2, "model": {"w": torch.ones(2)}}, run / "checkpoints" / "policy.pt")
    with pytest.raises(ValueError, match="no total_env_steps / config"):
        keep_run(run, tmp_path / "kept")
    assert not (tmp_path / "kept").exists()


def test_keep_takes_the_curriculum_rows_from_the_runs_full_checkpoint(tmp_path):
    """A policy.pt from before the trainer kept the curriculum rows gets them from the run's latest.pt; one that
    has them keeps its own."""
    run = make_run(tmp_path / "run", [1, 2])
    levels = torch.tensor([3, 1, 4, 1])
    torch.save({"ranks": [{"env": {"terrain_level": levels, "rng": torch.zeros(2)}}]},
               run / "checkpoints" / "latest.pt")
    out = keep_run(run, tmp_path / "kept")
    kept = torch.load(tmp_path / "kept" / "policy.pt", weights_only=True)
    assert kept["curriculum"]["terrain_level"].tolist() == [3, 1, 4, 1] and out["curriculum_mean_row"] == 2.25
    assert kept["iteration"] == 2 and kept["model"]["w"].tolist() == [1.0, 1.0]
    own = {"iteration": 2, "total_env_steps": 200, "model": {}, "config": {},
           "curriculum": {"terrain_level": torch.tensor([0, 0]), "rows": 10}}
    torch.save(own, run / "checkpoints" / "policy.pt")
    assert keep_run(run, tmp_path / "kept")["curriculum_mean_row"] == 0.0
    # without either, nothing is added
    other = make_run(tmp_path / "other", [1])
    assert keep_run(other, tmp_path / "kept2")["curriculum_mean_row"] is None
    assert "curriculum" not in torch.load(tmp_path / "kept2" / "policy.pt", weights_only=True)


def test_keep_a_snapshot_of_the_run(tmp_path):
    """--policy keeps one of the run's snapshots (an earlier iteration) with the whole run's history."""
    run = make_run(tmp_path / "run", [1, 2, 3, 4])
    (run / "snapshots").mkdir()
    torch.save({"iteration": 2, "total_env_steps": 200, "model": {"w": torch.zeros(2)}, "config": {},
                "curriculum": {"terrain_level": torch.tensor([5, 6])}}, run / "snapshots" / "policy_2.pt")
    out = keep_run(run, tmp_path / "kept", run / "snapshots" / "policy_2.pt")
    kept = torch.load(tmp_path / "kept" / "policy.pt", weights_only=True)
    assert kept["iteration"] == 2 and out["iteration"] == 2 and out["curriculum_mean_row"] == 5.5
    assert [r["iteration"] for r in rows(tmp_path / "kept" / "metrics.csv")] == ["1", "2", "3", "4"]
    assert main([str(run), str(tmp_path / "kept2"), "--policy", str(run / "snapshots" / "policy_9.pt")]) == 2
    assert not (tmp_path / "kept2").exists()
