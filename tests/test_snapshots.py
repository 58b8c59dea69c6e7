"""quadwarp.learn.snapshots: the policy of each kept checkpoint of a segment, with its curriculum rows."""

import json

import pytest
import torch

from quadwarp.learn.snapshots import main, model_iteration, write_snapshots


def full_checkpoint(path, iteration, levels):
    """What the trainer saves as model_<it>.pt: the policy keys beside the optimizer and the env state."""
    torch.save({"iteration": iteration, "total_env_steps": 10 * iteration, "model": {"w": torch.full((2,), iteration)},
                "config": {"ppo": {}}, "optimizer": {"state": {}},
                "ranks": [{"env": {"terrain_level": torch.tensor(levels), "rows": 10}}]}, path)
    return path


def test_model_iteration_reads_only_model_files():
    assert model_iteration("run/checkpoints/model_8200.pt") == 8200
    assert model_iteration("latest.pt") is None and model_iteration("policy.pt") is None
    assert model_iteration("model_8200.pt.tmp") is None


def test_snapshots_keep_every_nth_checkpoint_with_its_curriculum(tmp_path):
    ck = tmp_path / "checkpoints"
    ck.mkdir()
    files = [full_checkpoint(ck / f"model_{it}.pt", it, [it // 100, 1]) for it in (8150, 8200, 8250, 8300)]
    files.append(full_checkpoint(ck / "latest.pt", 8300, [0, 0]))
    written = write_snapshots(files, 100, tmp_path / "snap")
    assert [p.name for p in written] == ["policy_8200.pt", "policy_8300.pt"]
    snap = torch.load(written[1], weights_only=True)
    assert set(snap) == {"iteration", "total_env_steps", "model", "config", "curriculum"}
    assert snap["iteration"] == 8300 and snap["model"]["w"].tolist() == [8300, 8300]
    assert snap["curriculum"]["terrain_level"].tolist() == [83, 1] and snap["curriculum"]["rows"] == 10
    assert [p.name for p in write_snapshots(files, 50, tmp_path / "all")] == [
        "policy_8150.pt", "policy_8200.pt", "policy_8250.pt", "policy_8300.pt"]
    assert not list((tmp_path / "snap").glob("*.tmp"))


def test_snapshots_reject_what_is_not_a_trainer_checkpoint(tmp_path, capsys):
    torch.save({"model": {}}, tmp_path / "model_100.pt")
    assert main(["--out", str(tmp_path / "snap"), str(tmp_path / "model_100.pt")]) == 2
    assert "model_100.pt: not a checkpoint of the trainer (no iteration / total_env_steps / config)" in (
        capsys.readouterr().err)
    with pytest.raises(ValueError, match="--every must be a positive"):
        write_snapshots([], 0, tmp_path / "snap")
    assert main(["--out", str(tmp_path / "none"), str(tmp_path / "model_200.pt")]) == 2  # no such file
    assert main(["--out", str(tmp_path / "empty")]) == 0
    assert json.loads(capsys.readouterr().out.splitlines()[-1])["written"] == []
