"""quadwarp.eval.snapshots: the table and plot of a run's snapshot evaluations (eval_snapshots.sh)."""

from __future__ import annotations

import json

import pytest

from quadwarp.eval import snapshots

ARGS = "--trials 4 --skill climb --params 0.30 0.45"


def _eval(folder, it, results, args=ARGS):
    d = folder / f"eval_{it}"
    d.mkdir(parents=True)
    (d / "args").write_text(args + "\n")
    res = [{"param": p, "successes": k, "trials": n} for p, (k, n) in results.items()]
    (d / "skills.json").write_text(json.dumps({"skills": {"climb": {"results": res}}}))


def test_report_keeps_only_the_same_arguments_in_iteration_order(tmp_path, capsys):
    _eval(tmp_path, 9400, {0.30: (4, 4), 0.45: (1, 4)})
    _eval(tmp_path, 900, {0.30: (3, 4)})
    _eval(tmp_path, 9500, {0.30: (0, 4), 0.45: (0, 4)}, args="--trials 4 --skill climb --seed 1")
    assert snapshots.main([str(tmp_path), ARGS]) == 0
    md = (tmp_path / "eval.md").read_text()
    assert md.splitlines()[2:] == ["| iteration | skill | 0.30 | 0.45 |", "| --- | --- | --- | --- |",
                                   "| 900 | climb | 3/4 | - |", "| 9400 | climb | 4/4 | 1/4 |"]
    assert capsys.readouterr().out == md
    png = (tmp_path / "eval.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and not list(tmp_path.glob("*.tmp*"))


def test_report_without_a_matching_evaluation_says_so(tmp_path, capsys):
    _eval(tmp_path, 100, {0.30: (1, 4)}, args="--trials 4 --skill crawl")
    assert snapshots.main([str(tmp_path), ARGS]) == 1
    assert "no evaluation" in capsys.readouterr().err and not (tmp_path / "eval.md").exists()


def test_report_names_a_misnamed_folder(tmp_path):
    _eval(tmp_path, "latest", {0.30: (1, 4)})
    with pytest.raises(ValueError, match="eval_<iteration>"):
        snapshots.collect(tmp_path, ARGS)


def test_a_tag_set_is_reported_apart_from_the_run_s_own(tmp_path, capsys):
    snaps = tmp_path / "RUN" / "snapshots"  # eval_snapshots.sh with TAG=boxes: RUN/snapshots/boxes/eval_<it>/
    _eval(snaps, 100, {0.45: (3, 4)})
    _eval(snaps / "boxes", 100, {0.45: (4, 4)}, args=ARGS + " --block-boxes")
    assert snapshots.collect(snaps, ARGS) == [(100, "climb", {0.45: (3, 4)})]  # the set in it is not read
    assert snapshots.main([str(snaps / "boxes"), ARGS + " --block-boxes"]) == 0
    boxes = snaps / "boxes"
    assert "| 100 | climb | 4/4 |" in (boxes / "eval.md").read_text() and (boxes / "eval.png").is_file()
    assert not (snaps / "eval.md").exists()


def test_the_plot_title_names_the_run_and_a_tag_set():
    assert snapshots.set_title("runs/20261225-030037/snapshots") == "(20261225-030037)"
    assert snapshots.set_title("runs/20261225-030037/snapshots/boxes") == "(20261225-030037, boxes)"
