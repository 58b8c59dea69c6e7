"""experiments/compare_rsl_rl.py and the rsl_rl VecEnv adapter, on the toy env (CPU, seconds)."""

from __future__ import annotations

import csv
import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest
import torch

pytest.importorskip("rsl_rl", reason="rsl-rl-lib is not installed (pip install rsl-rl-lib==5.5.1)")

from quadwarp.learn.rsl_rl_adapter import RslRlVecEnv  # noqa: E402
from quadwarp.learn.toy_env import ACTION_DIM, CRITIC_DIM, MAP_SHAPE, POLICY_DIM, ToyLocomotionEnv  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "experiments" / "compare_rsl_rl.py"


def test_adapter_shapes_dones_and_time_outs():
    from rsl_rl.env import VecEnv

    n, max_steps = 6, 5
    env = ToyLocomotionEnv(num_envs=n, max_steps=max_steps, bound=1e9)  # no terminations: only time-outs
    vec = RslRlVecEnv(env)
    assert isinstance(vec, VecEnv)
    assert (vec.num_envs, vec.num_actions, vec.max_episode_length) == (n, ACTION_DIM, max_steps)
    obs = vec.get_observations()
    assert set(obs.keys()) == {"policy", "critic"}
    assert obs["policy"].shape == (n, POLICY_DIM) and obs["critic"].shape == (n, CRITIC_DIM)
    for t in range(1, 2 * max_steps + 1):
        with torch.inference_mode():  # as rsl_rl's runner steps it
            obs, rew, dones, extras = vec.step(torch.zeros(n, ACTION_DIM))
        assert obs["policy"].shape == (n, POLICY_DIM) and obs["critic"].shape == (n, CRITIC_DIM)
        assert rew.shape == (n,) and dones.shape == (n,) and extras["time_outs"].shape == (n,)
        assert not obs["policy"].is_inference()  # the env stays out of inference mode
        expect = t % max_steps == 0
        assert bool(dones.bool().all()) == expect and not (dones.bool() & ~dones.bool().all()).any()
        assert torch.equal(extras["time_outs"].bool(), dones.bool())  # every done here is a truncation
        if expect:  # auto-reset: the returned observation is the new episode's (time fraction 0)
            assert torch.all(obs["policy"][:, 36] == 0)
            assert torch.all(vec.episode_length_buf == 0)
    st = vec.pop_stats()
    assert st["episodes"] == 2 * n and st["env_steps"] == 2 * max_steps * n
    assert st["mean_episode_length"] == max_steps and math.isfinite(st["mean_return"])
    assert vec.pop_stats()["episodes"] == 0


def test_adapter_terminations_are_not_time_outs_and_map_flattens():
    n = 8
    env = ToyLocomotionEnv(num_envs=n, max_steps=1000, bound=0.5)  # big actions leave the box at once
    vec = RslRlVecEnv(env, flatten_map=True)
    obs = vec.get_observations()
    assert obs["map"].shape == (n, math.prod(MAP_SHAPE))
    _, _, dones, extras = vec.step(torch.full((n, ACTION_DIM), 2.0))
    assert dones.bool().all() and not extras["time_outs"].any()


def test_compare_script_end_to_end(tmp_path):
    spec = importlib.util.spec_from_file_location("compare_rsl_rl", SCRIPT)
    assert spec is not None
    out = tmp_path / "cmp"
    cmd = [sys.executable, str(SCRIPT), "--toy", "--env-steps", "1500", "--num-envs", "16", "--device", "cpu",
           "--out", str(out), "--eval-steps", "40", "ppo.num_steps_per_env=16", "ppo.model.actor_hidden_dims=[64,64]",
           "ppo.model.critic_hidden_dims=[64,64]"]
    res = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    summary = json.loads((out / "summary.json").read_text())
    assert (out / "compare_rsl_rl.png").stat().st_size > 1000
    assert summary["iterations"] == 6 and summary["env_steps_per_learner"] == 6 * 16 * 16
    for name in ("ours", "rsl_rl"):
        s = summary[name]
        assert s["iterations"] == 6 and s["env_steps"] == 6 * 16 * 16
        for key in ("final_mean_return", "final_mean_step_reward", "final_action_std", "mean_steps_per_s",
                    "train_time_s"):
            assert s[key] is not None and math.isfinite(s[key]), (name, key, s[key])
        rows = (out / name / "curve.csv").read_text().strip().splitlines()
        assert len(rows) == 1 + 6
        assert 0.5 < s["final_action_std"] < 2.0  # both start at init_noise_std 1.0: each curve logs its noise
    for key in ("ratio_final_return_ours_over_rsl_rl", "ratio_steps_per_s_ours_over_rsl_rl"):
        assert summary[key] is not None and math.isfinite(summary[key])
    # the final evaluation: both policies on one fresh env (toy: 32-step episodes, so 40 steps end one per robot)
    for name in ("ours", "rsl_rl"):
        ev = summary["eval"][name]
        assert ev["steps"] == 40 and ev["episodes"] >= 16 and math.isfinite(ev["mean_step_reward"])
        assert ev == json.loads((out / name / "eval.json").read_text())
    assert math.isfinite(summary["ratio_eval_step_reward_ours_over_rsl_rl"])
    for name in ("ours", "rsl_rl"):
        header = (out / name / "curve.csv").read_text().splitlines()[0].split(",")
        assert {"terrain_level", "action_std", "learning_rate"} <= set(header)
        # each learner's KL-adaptive rate, within the bounds both keep it in
        with (out / name / "curve.csv").open() as f:
            rates = [float(r["learning_rate"]) for r in csv.DictReader(f)]
        assert len(rates) == 6 and all(1e-5 <= lr <= 1e-2 for lr in rates), rates
    assert summary["hyperparameters"]["rsl_rl"]["actor"]["hidden_dims"] == [64, 64]
    assert summary["not_like_for_like"] == []
    # the printed JSON is the summary (less the hyperparameters)
    printed = json.loads(res.stdout[res.stdout.index("{\n"):])
    assert printed["ours"] == summary["ours"]
    # a second comparison into the same --out starts our scratch run afresh (its curve must not hold both runs)
    res = subprocess.run(cmd + ["--learners", "ours"], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    again = json.loads((out / "summary.json").read_text())
    assert again["ours"]["iterations"] == 6
    assert set(again["eval"]) == {"ours", "rsl_rl"}  # rsl_rl's evaluation is read back with its curve
