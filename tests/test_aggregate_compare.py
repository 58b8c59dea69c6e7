"""experiments/aggregate_compare.py: several compare_rsl_rl.py runs (one seed each) summed up per learner."""

from __future__ import annotations

import importlib.util
import json
import math
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "experiments" / "aggregate_compare.py"


@pytest.fixture(scope="module")
def agg():
    spec = importlib.util.spec_from_file_location("aggregate_compare", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _summary(seed: int, ours: float, rsl: float, eval_pair=None, num_envs: int = 4096, clip: bool = True) -> dict:
    s = {"config": "configs/locomotion/walk.yaml", "num_envs": num_envs, "env_steps_per_learner": 1000,
         "device": "cuda:0", "overrides": [f"ppo.seed={seed}", f"env.seed={seed}", "env.cuda_graph=true"],
         "hyperparameters": {"ppo": {"seed": seed, "clip_grad_per_network": clip, "cuda_graph": seed % 2 == 0},
                             "model": {"obs_clip": 0.0}},
         "ours": {"final_mean_return": ours, "final_mean_step_reward": ours / 1000, "mean_steps_per_s": 3e5},
         "rsl_rl": {"final_mean_return": rsl, "final_mean_step_reward": rsl / 1000, "mean_steps_per_s": 2e5}}
    if eval_pair is not None:
        s["eval"] = {"ours": {"mean_step_reward": eval_pair[0]}, "rsl_rl": {"mean_step_reward": eval_pair[1]}}
    return s


def _write(tmp_path: Path, name: str, summary: dict) -> Path:
    d = tmp_path / name
    d.mkdir()
    (d / "summary.json").write_text(json.dumps(summary))
    return d


def test_means_spread_ratios_and_welch_t(tmp_path, agg):
    dirs = [_write(tmp_path, f"s{i}", _summary(i, o, r, e)) for i, (o, r, e) in
            enumerate([(10.0, 12.0, (1.0, 2.0)), (12.0, 12.0, (2.0, 2.0)), (14.0, 12.0, None)])]
    out, png = tmp_path / "agg.json", tmp_path / "agg.png"
    result = agg.main([str(d) for d in dirs] + ["--out", str(out), "--plot", str(png)])
    assert result["seeds"] == [0, 1, 2]
    ret = result["metrics"]["final_mean_return"]
    assert ret["ours"]["mean"] == pytest.approx(12.0) and ret["ours"]["std"] == pytest.approx(2.0)
    assert ret["rsl_rl"]["std"] == 0.0 and ret["ours"]["min"] == 10.0 and ret["ours"]["max"] == 14.0
    assert ret["mean_ratio_ours_over_rsl_rl"] == pytest.approx((10 / 12 + 1 + 14 / 12) / 3)
    assert ret["diff_of_means"] == pytest.approx(0.0) and ret["diff_stderr"] == pytest.approx(2.0 / math.sqrt(3))
    assert ret["t"] == pytest.approx(0.0) and ret["ours_mean_at_least_rsl_rl"]
    assert "eval_mean_step_reward" not in result["metrics"]  # one run has no evaluation
    assert result["runs"][2]["eval_mean_step_reward"] is None
    assert json.loads(out.read_text()) == json.loads(json.dumps(result))
    assert png.stat().st_size > 1000


def test_welch_df_and_p_match_scipy(agg):
    stats = pytest.importorskip("scipy.stats")
    ours, theirs = [12.74, 12.75, 12.81], [13.18, 12.88, 13.09]
    c = agg.compare(ours, theirs)
    ref = stats.ttest_ind(ours, theirs, equal_var=False)
    assert c["t"] == pytest.approx(ref.statistic) and c["p_two_sided"] == pytest.approx(ref.pvalue)
    assert c["welch_df"] == pytest.approx(ref.df)
    greater = stats.ttest_ind(ours, theirs, equal_var=False, alternative="greater")
    assert c["diff_lower_95"] == pytest.approx(greater.confidence_interval(0.95).low)
    assert c["diff_lower_95_over_rsl_rl_mean"] == pytest.approx(c["diff_lower_95"] / (sum(theirs) / 3))
    none = agg.compare([1.0, 1.0], [2.0, 2.0])
    assert none["welch_df"] is None and none["diff_lower_95"] is None  # no spread: no test


def test_runs_must_be_like_for_like(tmp_path, agg):
    a = _write(tmp_path, "a", _summary(0, 1.0, 1.0))
    b = _write(tmp_path, "b", _summary(1, 1.0, 1.0, num_envs=1024))
    with pytest.raises(SystemExit, match="num_envs"):
        agg.aggregate([a, b])
    c = _write(tmp_path, "c", _summary(1, 1.0, 1.0, clip=False))
    with pytest.raises(SystemExit, match="ppo.clip_grad_per_network"):
        agg.aggregate([a, c])
    result = agg.aggregate([a, c], {"ppo.clip_grad_per_network"})
    assert len(result["runs"]) == 2 and result["allowed_to_differ"] == ["ppo.clip_grad_per_network"]
    # the seed and ours' CUDA-graph switch differ between a and c anyway: not an error


def test_bad_folders_are_named(tmp_path, agg):
    with pytest.raises(SystemExit, match="no summary.json"):
        agg.aggregate([tmp_path])
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "summary.json").write_text("{not json")
    with pytest.raises(SystemExit, match="not JSON"):
        agg.aggregate([bad])
    (bad / "summary.json").write_text(json.dumps({"ours": {}}))
    with pytest.raises(SystemExit, match="rsl_rl"):
        agg.aggregate([bad])


def test_one_run_has_no_spread_and_the_json_stays_strict(tmp_path, agg, capsys):
    d = _write(tmp_path, "only", _summary(0, 9.0, 10.0))
    agg.main([str(d)])
    printed = json.loads(capsys.readouterr().out, parse_constant=lambda c: pytest.fail(f"non-strict JSON: {c}"))
    ret = printed["metrics"]["final_mean_return"]
    assert ret["ours"]["std"] is None and ret["t"] is None and ret["mean_ratio_ours_over_rsl_rl"] == pytest.approx(0.9)
    assert ret["welch_df"] is None and ret["p_two_sided"] is None
