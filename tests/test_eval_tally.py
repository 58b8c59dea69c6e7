"""``python -m quadwarp.eval.tally``: sums of skill reports per policy, test and parameter."""

import json

import pytest

from quadwarp.eval import tally as T


def _report(folder, iteration, seed, successes, block_boxes=False):
    """A ``skills.json`` as ``eval skills`` writes it: climb at 0.40 and 0.45 m, 100 trials each."""
    folder.mkdir(parents=True)
    results = [{"param": p, "successes": s, "trials": 100} for p, s in zip((0.4, 0.45), successes)]
    report = {"checkpoint": f"run/policy_{iteration}.pt", "iteration": iteration, "seed": seed,
              "block_boxes": block_boxes, "contacts_fail": True, "resolution_m": 0.05, "overrides": [],
              "skills": {"climb": {"param_name": "block_height_m", "results": results}}}
    (folder / "skills.json").write_text(json.dumps(report))
    return folder


def test_sums_per_policy_test_and_parameter(tmp_path):
    dirs = [_report(tmp_path / "a0", 10700, 0, (98, 62)), _report(tmp_path / "a1", 10700, 1, (97, 64)),
            _report(tmp_path / "ab", 10700, 0, (100, 64), block_boxes=True),
            _report(tmp_path / "b0", 11200, 0, (100, 65)),
            _report(tmp_path / "old", None, 0, (90, 67))]  # an older report: no iteration, named by its path
    rows = T.tally(dirs, param=0.45)
    got = {(r["policy"], r["test"]): (r["successes"], r["trials"], r["reports"], r["seeds"]) for r in rows}
    assert got == {("10700", "protocol"): (126, 200, 2, [0, 1]), ("10700", "block_boxes"): (64, 100, 1, [0]),
                   ("11200", "protocol"): (65, 100, 1, [0]), ("run/policy_None.pt", "protocol"): (67, 100, 1, [0])}
    assert all(r["param"] == 0.45 and r["skill"] == "climb" for r in rows)
    r = next(r for r in rows if r["policy"] == "10700" and r["test"] == "protocol")
    assert r["rate"] == 0.63 and r["ci95"][0] < 0.63 < r["ci95"][1] and r["iteration"] == 10700
    assert len(T.tally(dirs)) == 2 * len(rows)  # both parameters without --param
    assert T.tally([*dirs, dirs[0] / "skills.json"], param=0.45) == rows  # a report named twice counts once
    md = T.table(rows)
    assert "| 10700 | climb | protocol | 0.45 | 126/200 | 0.63 |" in md and md.count("\n") == len(rows) + 2


def test_diagnoses_are_kept_apart():
    base = {"block_boxes": False, "contacts_fail": True, "resolution_m": 0.05, "overrides": []}
    assert T.test_of(base) == "protocol"
    assert T.test_of({**base, "contacts_fail": False, "resolution_m": 0.1}) == "contacts_allowed+resolution_0.1"
    assert T.test_of({**base, "block_boxes": True, "overrides": ["env.sim.joint_damping=1.0"]}) == \
        "block_boxes+overrides"
    assert T.test_of({**base, "sample_actions": True}) == "sample_actions"
    assert T.test_of({**base, "sample_actions": True, "action_std": 0.3}) == "sample_actions_std0.3"


def test_cli_prints_json_and_names_bad_input(tmp_path, capsys):
    from quadwarp.cli import main

    d = _report(tmp_path / "a", 10700, 0, (98, 62))
    md = tmp_path / "t.md"
    assert main(["eval", "tally", str(d), "--param", "0.4", "--md", str(md)]) == 0
    rows = json.loads(capsys.readouterr().out)
    assert [(r["param"], r["successes"]) for r in rows] == [(0.4, 98)] and "98/100" in md.read_text()
    assert T.main([str(d)]) == 0 and len(json.loads(capsys.readouterr().out)) == 2  # python -m quadwarp.eval.tally
    assert main(["eval", "tally", str(tmp_path / "missing")]) == 1
    assert "no skills.json" in capsys.readouterr().err
    (tmp_path / "x.json").write_text("[1]")
    assert main(["eval", "tally", str(tmp_path / "x.json")]) == 1
    assert "not a report" in capsys.readouterr().err
    (tmp_path / "z.json").write_text("{half")
    assert main(["eval", "tally", str(tmp_path / "z.json")]) == 1
    assert "z.json: not JSON" in capsys.readouterr().err
    (tmp_path / "y.json").write_text(json.dumps({"skills": {"climb": {"results": [{"param": 0.45}]}}}))
    assert main(["eval", "tally", str(tmp_path / "y.json")]) == 1
    err = capsys.readouterr().err
    assert "malformed report" in err and "successes" in err  # names the missing field
    with pytest.raises(SystemExit):
        main(["eval", "tally"])
