"""``quadwarp eval rows`` end to end on the CPU: 2 curriculum rows, 1 robot each, the shipped walking policy."""

import json
import subprocess
import sys
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parent.parent
WALK = ROOT / "checkpoints" / "walk" / "policy.pt"
LEAP = ROOT / "configs" / "locomotion" / "leap.yaml"
SMALL = ["env.terrain.rows=2", "env.terrain.cols_per_kind=1", "env.terrain.tile_size_m=4.0"]


@pytest.mark.slow
def test_eval_rows_cli_reports_every_row(tmp_path):
    out = tmp_path / "rows"
    cmd = [sys.executable, "-m", "quadwarp", "eval", "rows", str(WALK), *SMALL, "--per-row", "1", "--time", "0.4",
           "--speed", "0.05", "--device", "cpu", "--out", str(out), "--config", str(LEAP)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["config"] == str(LEAP) and result["kinds"] == ["gap"] and result["rows"] == 2 and result["pass_distance_m"] == pytest.approx(2.0)
    assert [r["row"] for r in result["results"]] == [0, 1]
    assert [r["difficulty"] for r in result["results"]] == [0.0, 1.0]
    for r in result["results"]:  # 0.4 s at 0.05 m/s: nobody gets 2 m, nobody falls on the start platform
        assert r["trials"] == 1 and r["passed"] == 0 and r["stopped"] == 1 and r["failures"] == {}
        assert 0.0 <= r["mean_reach_m"] < 0.2 and r["by_kind"] == {"gap": {"passed": 0, "trials": 1}}
    assert json.loads((out / "rows.json").read_text())["results"] == result["results"]
    widths = [r["obstacles_m"] for r in result["results"]]  # each row's gap tile: one width
    assert widths[0][0] == widths[0][1] and widths[0][0] < widths[1][0] == widths[1][1] <= 0.6 + 1e-6
    md = (out / "rows.md").read_text()
    assert f"| 1 | 1.00 | {widths[1][0]:.2f}-{widths[1][1]:.2f} | 0/1 | 1 | 0.0" in md
    assert (out / "rows.png").stat().st_size > 0
    assert f"newton {result['host']['packages']['newton']}," in md
    assert result["overrides"] == SMALL and f"config overrides: `{SMALL[0]}`" in md
    it = torch.load(WALK, map_location="cpu", weights_only=True)["iteration"]  # the report names what it evaluated
    assert result["iteration"] == it and f"(iteration {it})" in md


def test_eval_rows_rejects_a_missing_checkpoint(tmp_path):
    from quadwarp.eval.rows import evaluate_rows

    with pytest.raises(FileNotFoundError):
        evaluate_rows(tmp_path / "nope.pt")


def test_a_diverged_world_ends_its_trial_without_counting_its_position():
    import torch

    from quadwarp.eval.rows import track_step

    f = lambda *v: torch.tensor(v, dtype=torch.bool)  # noqa: E731
    reach, ended = torch.tensor([1.0, 1.0, 1.0, 3.0]), f(False, False, False, True)
    dist = torch.tensor([1.5, 1e9, 0.5, 9.0])  # world 1 ran away; world 3 ended before
    reach, term, div = track_step(reach, ended, dist, f(False, False, True, False), f(False, True, False, True))
    assert reach.tolist() == [1.5, 1.0, 1.0, 3.0]
    assert term.tolist() == [False, False, True, False] and div.tolist() == [False, True, False, False]


@pytest.mark.slow
def test_eval_rows_train_commands_report_the_curriculum_move(tmp_path):
    # one training episode (0.2 s here: the probe keeps the config's episode length), ending in a timeout, and its
    # curriculum move; told to go 1 m/s straight on, nobody walks 2 m in 0.2 s (up), nor from a standstill the
    # 0.1 m (half the 0.2 m commanded) that keeps its row: every robot goes down
    out = tmp_path / "rows"
    cmd = [sys.executable, "-m", "quadwarp", "eval", "rows", str(WALK), *SMALL, "env.terminations.episode_length_s=0.2",
           "env.commands.lin_vel_x=[1.0,1.0]", "env.commands.lin_vel_y=[0.0,0.0]",
           "--per-row", "2", "--commands", "train", "--device", "cpu", "--out", str(out), "--config", str(LEAP)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["commands"] == "train" and result["speed_mps"] is None and result["time_s"] == pytest.approx(0.2)
    for r in result["results"]:
        c = r["curriculum"]
        assert c == {"up": 0, "stay": 0, "down": 2} and r["passed"] == 0
        assert r["stopped"] + sum(r["failures"].values()) == 2  # a timeout is no failure
        assert r["by_command"] == {"forward": {"passed": 0, "trials": 2}}  # lin_vel_x [1, 1]: all forward
    md = (out / "rows.md").read_text()
    assert "the training commands and sampled actions for 0.2 s" in md and "curriculum up / stay / down" in md
    assert "passed by first command |" in md and "| 0 / 0 / 2 | forward 0/2 |" in md


def test_command_split_counts_the_passes_of_each_first_command_sign():
    import numpy as np

    from quadwarp.eval.rows import command_split

    passed = np.array([True, False, True, True, False])
    vx = np.array([0.5, -0.3, -0.8, 0.0, 0.9])
    assert command_split(passed, vx) == {"forward": {"passed": 1, "trials": 2}, "backward": {"passed": 1, "trials": 2},
                                         "none": {"passed": 1, "trials": 1}}
    assert command_split(passed[:1], vx[:1]) == {"forward": {"passed": 1, "trials": 1}}  # only the signs there


@pytest.mark.slow
def test_eval_rows_backward_commands_walk_back(tmp_path):
    # --commands backward: the straight walk with the command's sign flipped; the report says so, and no train split
    out = tmp_path / "rows"
    cmd = [sys.executable, "-m", "quadwarp", "eval", "rows", str(WALK), *SMALL, "--per-row", "1", "--time", "1.0",
           "--speed", "0.6", "--commands", "backward", "--device", "cpu", "--out", str(out)]
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert proc.returncode == 0, proc.stderr[-2000:]
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    assert result["commands"] == "backward" and result["speed_mps"] == pytest.approx(-0.6)
    assert all("by_command" not in r for r in result["results"])
    row0 = result["results"][0]  # the flat first row: 1 s back at 0.6 m/s ends behind the spawn
    assert row0["mean_advance_m"] < -0.1 and row0["mean_reach_m"] >= -row0["mean_advance_m"] - 1e-6
    md = (out / "rows.md").read_text()
    assert "0.6 m/s straight backwards for 1.0 s" in md and "passed by first command" not in md


def test_eval_rows_rejects_unknown_commands(tmp_path):
    from quadwarp.eval.rows import evaluate_rows

    with pytest.raises(ValueError, match="commands must be one of straight, backward, train"):
        evaluate_rows(tmp_path / "nope.pt", commands="zigzag")


def test_row_obstacle_range_spans_each_rows_walls_and_boxes():
    from quadwarp.terrain.curriculum import curriculum_layout, row_obstacle_range

    tiles = curriculum_layout(["enclosure", "boxes_climb", "flat"], rows=3, tile_size_m=4.0,
                              tile_params={"boxes_climb": {"top_max_m": 0.6}}).meta["tiles"]
    spans = row_obstacle_range(tiles)
    for row, span in enumerate(spans):
        metas = tiles["tile_meta"][row * tiles["cols"]:(row + 1) * tiles["cols"]]
        tops = metas[0]["curve_heights_m"] + metas[1]["block_heights_m"]  # the flat tile adds none
        assert span == [round(min(tops), 4), round(max(tops), 4)]
    assert spans[0][1] <= 0.1 + 1e-4 < spans[2][1] <= 0.6 + 1e-4  # 0.1 m tops at difficulty 0, to 0.6 m at 1
    assert row_obstacle_range(curriculum_layout(["flat"], rows=2, tile_size_m=4.0).meta["tiles"]) == [None, None]


@pytest.mark.slow
def test_eval_rows_train_commands_repeat_with_the_seed():
    # sampled actions come from torch's global generator: the probe seeds it, so one seed gives one result
    from quadwarp.eval.rows import evaluate_rows

    over = [*SMALL, "env.terminations.episode_length_s=0.4"]
    runs = [evaluate_rows(WALK, per_row=2, device="cpu", commands="train", overrides=over, config=LEAP, seed=s)
            for s in (0, 0, 1)]
    reach = [[r["mean_reach_m"] for r in run["results"]] for run in runs]
    assert reach[0] == reach[1] and reach[0] != reach[2]
