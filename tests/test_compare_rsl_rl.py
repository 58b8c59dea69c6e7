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
    for name in ("ours", "rsl_rl"):  # ... and where it ran
        rt = again["runtime"][name]
        assert rt["device"] == "cpu" and rt["card"] is None and rt["torch"] == torch.__version__
    # joining: nothing run, both read back
    res = subprocess.run(cmd + ["--learners", ""], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    joined = json.loads((out / "summary.json").read_text())

    def curve_stats(s):  # the process wall time belongs to the process that ran the learner
        return {k: v for k, v in s.items() if k != "process_wall_s"}

    for name in ("ours", "rsl_rl"):
        assert curve_stats(joined[name]) == curve_stats(again[name]) and "process_wall_s" not in joined[name]
    assert joined["runtime"] == again["runtime"] and joined["eval"] == again["eval"]


def test_join_runs_made_apart(tmp_path):
    """Each learner in its own process (as side_by_side.sh runs them), then experiments/join_compare.py."""
    flags = [sys.executable, str(SCRIPT), "--toy", "--env-steps", "512", "--num-envs", "16", "--device", "cpu",
             "--eval-steps", "40"]
    settings = ["ppo.num_steps_per_env=16", "ppo.model.actor_hidden_dims=[32]", "ppo.model.critic_hidden_dims=[32]"]
    for name in ("ours", "rsl_rl"):
        extra = ["ppo.timeout_bootstrap=next"] if name == "ours" else []  # an ours-only setting may differ
        res = subprocess.run(flags + ["--out", str(tmp_path / name), "--learners", name, *settings, *extra],
                             cwd=REPO, capture_output=True, text=True, timeout=120)
        assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    join = [sys.executable, str(REPO / "experiments" / "join_compare.py"), str(tmp_path / "ours"),
            str(tmp_path / "rsl_rl")]
    res = subprocess.run(join + ["--out", str(tmp_path / "joint")], cwd=REPO, capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    joint = json.loads((tmp_path / "joint" / "summary.json").read_text())
    alone = {n: json.loads((tmp_path / n / "summary.json").read_text()) for n in ("ours", "rsl_rl")}
    for name in ("ours", "rsl_rl"):
        assert joint[name]["final_mean_return"] == alone[name][name]["final_mean_return"]
        assert joint["eval"][name] == alone[name]["eval"][name] and joint["runtime"][name]["device"] == "cpu"
    assert math.isfinite(joint["ratio_final_return_ours_over_rsl_rl"])
    assert joint["overrides"] == alone["ours"]["overrides"] and joint["env"] == "toy"
    # rsl_rl run with a hyperparameter that ours' settings would not give it: an error that names it
    summary = tmp_path / "rsl_rl" / "summary.json"
    bad = json.loads(summary.read_text())
    bad["hyperparameters"]["rsl_rl"]["algorithm"]["gamma"] = 0.9
    summary.write_text(json.dumps(bad))
    spec = importlib.util.spec_from_file_location("join_compare", REPO / "experiments" / "join_compare.py")
    join_compare = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(join_compare)
    with pytest.raises(SystemExit, match=r"algorithm\.gamma: 0\.99 vs 0\.9"):
        join_compare.main([str(tmp_path / "ours"), str(tmp_path / "rsl_rl"), "--out", str(tmp_path / "bad")])
    bad["num_envs"] = 32
    summary.write_text(json.dumps(bad))
    with pytest.raises(SystemExit, match="differ in num_envs"):
        join_compare.main([str(tmp_path / "ours"), str(tmp_path / "rsl_rl"), "--out", str(tmp_path / "bad")])
    assert not (tmp_path / "bad").exists()  # nothing written for a refused join


def _copy_into_rsl_rl(trainer, alg) -> None:
    """Our networks' weights, log std and normalizer statistics into rsl_rl's actor and critic (MLPModel)."""
    sd = trainer.model.state_dict()
    with torch.no_grad():
        for net, pre in ((alg.actor, "actor.module.0.module."), (alg.critic, "critic.module.")):
            linears = [i for i, layer in enumerate(net.mlp) if isinstance(layer, torch.nn.Linear)]
            for i in linears:
                net.mlp[i].weight.copy_(sd[pre + f"mlp.{i}.weight"])
                net.mlp[i].bias.copy_(sd[pre + f"mlp.{i}.bias"])
            nz = net.obs_normalizer
            nz._mean.copy_(sd[pre + "encoder.normalizer.mean"].reshape(1, -1))
            nz._var.copy_(sd[pre + "encoder.normalizer.var"].reshape(1, -1))
            nz._std.copy_(nz._var.sqrt())
            nz.count.copy_(sd[pre + "encoder.normalizer.count"])
        alg.actor.distribution.log_std_param.copy_(sd["actor.module.0.module.log_std"])


def _fill_rsl_rl_storage(alg, batch) -> None:
    """Our rollout ([N, T]) into rsl_rl's storage through its own process_env_step (values, log-probs and the
    action distribution from rsl_rl's networks), and its returns and advantages."""
    from tensordict import TensorDict

    n, t_len = batch.shape
    for t in range(t_len):
        obs = TensorDict(policy=batch["policy"][:, t], critic=batch["critic"][:, t], batch_size=[n])
        tr = alg.transition
        with torch.no_grad():
            tr.values = alg.critic(obs)
            alg.actor(obs, stochastic_output=True)
            tr.actions = batch["action"][:, t].clone()
            tr.actions_log_prob = alg.actor.get_output_log_prob(tr.actions)
            tr.distribution_params = tuple(p.detach() for p in alg.actor.output_distribution_params)
        tr.observations, tr.hidden_states = obs, (None, None)
        alg.process_env_step(obs, batch["next", "reward"][:, t].reshape(-1),
                             batch["next", "done"][:, t].reshape(-1).float(),
                             {"time_outs": batch["next", "truncated"][:, t].reshape(-1).float()})
    last = TensorDict(policy=batch["next", "policy"][:, -1], critic=batch["next", "critic"][:, -1], batch_size=[n])
    alg.compute_returns(last)


def _ours_and_rsl_rl(tmp_path, n: int, t_len: int, max_steps: int = 1000, timeout_bootstrap: str = "current",
                     make_env=None):
    """Our trainer and rsl_rl 5.x's runner with the comparison's settings on toy envs of one seed (episodes of
    ``max_steps``; ``make_env()``: another env, one for each), rsl_rl's networks and normalizers a copy of ours.
    Returns (ours, vec env, runner)."""
    from rsl_rl.runners import OnPolicyRunner

    from quadwarp.learn.models import ModelConfig
    from quadwarp.learn.ppo import PPOConfig, PPOTrainer

    compare = _load_script()
    torch.manual_seed(0)
    model = ModelConfig(actor_hidden_dims=[32, 32], critic_hidden_dims=[32, 32], obs_clip=0.0, obs_norm_eps_on="std",
                        use_map=False)
    cfg = PPOConfig(run_root=str(tmp_path / "runs"), tensorboard=False, log_interval=1000, model=model,
                    shuffle_each_epoch=False, clip_grad_per_network=True, num_steps_per_env=t_len,
                    num_mini_batches=4, num_learning_epochs=5, timeout_bootstrap=timeout_bootstrap)
    assert (compare.mismatches(cfg) == []) == (timeout_bootstrap == "current")
    make_env = make_env or (lambda: ToyLocomotionEnv(num_envs=n, max_steps=max_steps))
    ours = PPOTrainer(make_env(), cfg)
    vec = RslRlVecEnv(make_env())
    vec.env.set_seed(cfg.seed)  # as ours seeds its env
    runner = OnPolicyRunner(vec, compare.rsl_rl_train_cfg(cfg), log_dir=None, device="cpu")
    _copy_into_rsl_rl(ours, runner.alg)
    return ours, vec, runner


def _rsl_rl_perm(perm: torch.Tensor, n: int, t_len: int) -> torch.Tensor:
    """rsl_rl's twin of our minibatch permutation: ours flattens the rollout [N, T] (k = n T + t), rsl_rl [T, N]
    (j = t N + n)."""
    return (perm % t_len) * n + perm // t_len


def _assert_same_networks(ours, alg) -> None:
    sd = ours.model.state_dict()
    for net, pre in ((alg.actor, "actor.module.0.module."), (alg.critic, "critic.module.")):
        for name, p in net.mlp.named_parameters():
            torch.testing.assert_close(p.detach(), sd[pre + "mlp." + name], atol=1e-4, rtol=0, msg=pre + name)
        nz = net.obs_normalizer
        assert float(nz.count) == float(sd[pre + "encoder.normalizer.count"])
        for mine, theirs in (("mean", nz._mean), ("var", nz._var)):
            torch.testing.assert_close(theirs.reshape(-1).double(), sd[pre + "encoder.normalizer." + mine].double(),
                                       atol=1e-5, rtol=1e-5, msg=pre + mine)
    torch.testing.assert_close(alg.actor.distribution.log_std_param.detach(), sd["actor.module.0.module.log_std"],
                               atol=1e-4, rtol=0)
    assert ours.learning_rate == pytest.approx(alg.learning_rate, rel=1e-5)


def test_one_update_equals_rsl_rl_5(tmp_path, monkeypatch):
    """Our PPO update and rsl_rl 5.x's, from the same weights and normalizers on the same rollout with the same
    minibatch split, end at the same weights and learning rate (5 epochs x 4 minibatches; the KL-adaptive rate moves
    on every one). This caught a KL that read ~1e-5 per action dim for an unchanged policy (rsl_rl 1.x's formula):
    it raised our learning rate 1.5x at the first minibatch of every update, where rsl_rl 5.x leaves it."""
    n, t_len = 64, 8
    ours, _, runner = _ours_and_rsl_rl(tmp_path, n, t_len)
    alg = runner.alg
    first, _ = ours.collect()
    ours.model.train()  # (a normalizer in eval mode takes nothing in)
    ours.model.update_normalizers(first)  # normalizers with statistics
    assert float(ours.model.policy_net.encoder.normalizer.count) == n * t_len
    _copy_into_rsl_rl(ours, alg)
    batch, _ = ours.collect()
    assert batch["next", "terminated"].any() and not batch["next", "truncated"].any()
    _fill_rsl_rl_storage(alg, batch)
    assert torch.allclose(alg.storage.actions_log_prob.squeeze(-1).T, batch["action_log_prob"], atol=1e-5)

    perm = torch.randperm(n * t_len, generator=torch.Generator().manual_seed(1))
    real_randperm = torch.randperm
    for which, update in ((perm, lambda: ours.update(batch)), (_rsl_rl_perm(perm, n, t_len), alg.update)):
        monkeypatch.setattr(torch, "randperm", lambda size, *a, _p=which, **k: _p.clone())
        update()
        monkeypatch.setattr(torch, "randperm", real_randperm)
    # the same advantages, then the same networks, learning rate and normalizers (which both took the rollout in)
    torch.testing.assert_close(batch["advantage"].reshape(n, t_len), alg.storage.advantages.squeeze(-1).T,
                               atol=1e-5, rtol=0)
    _assert_same_networks(ours, alg)
    assert float(alg.critic.obs_normalizer.count) == 2 * n * t_len
    assert ours.learning_rate != ours.cfg.learning_rate  # the rate did move


def _lockstep(tmp_path, monkeypatch, max_steps: int = 1000, timeout_bootstrap: str = "current", iters: int = 6,
              n: int = 64, make_env=None):
    """Whole iterations of ours and of rsl_rl's runner from the same weights, noise and minibatch splits; returns
    (ours' rewards per step, rsl_rl's, our trainer, rsl_rl's algorithm, our last rollout)."""
    t_len = 8
    ours, vec, runner = _ours_and_rsl_rl(tmp_path, n, t_len, max_steps, timeout_bootstrap, make_env)
    alg = runner.alg
    perms = [torch.randperm(n * t_len, generator=torch.Generator().manual_seed(i)) for i in range(iters)]
    real_randperm = torch.randperm

    def serve(seq):
        it = iter(seq)
        return lambda size, *a, **k: next(it).clone()

    monkeypatch.setattr(torch, "randperm", serve(perms))
    ours_rewards = []
    for i in range(iters):
        torch.manual_seed(100 + i)
        batch, stats = ours.collect()
        ours_rewards.append(stats["mean_step_reward"])
        ours.update(batch)

    monkeypatch.setattr(torch, "randperm", serve([_rsl_rl_perm(p, n, t_len) for p in perms]))
    steps, act = [0], alg.act

    def reseeding_act(obs):
        if steps[0] % t_len == 0:
            torch.manual_seed(100 + steps[0] // t_len)
        steps[0] += 1
        return act(obs)

    monkeypatch.setattr(alg, "act", reseeding_act)
    rsl_rewards = []
    monkeypatch.setattr(runner.logger, "log", lambda *a, **k: rsl_rewards.append(vec.pop_stats()["mean_step_reward"]))
    runner.learn(iters)
    monkeypatch.setattr(torch, "randperm", real_randperm)
    return ours_rewards, rsl_rewards, ours, alg, batch


def test_training_runs_in_lockstep_with_rsl_rl_5(tmp_path, monkeypatch):
    """Six whole iterations (rollout, GAE, update, normalizers; Adam's state carried over) of ours and of rsl_rl's
    runner, from the same weights on toy envs of one seed, with the same action noise (the global RNG reseeded at
    each rollout's start: rsl_rl's update draws samples, ours does not) and minibatch splits: the same mean reward per
    step every iteration, and the same networks at the end. Any difference between the two training loops would
    show here as curves that part."""
    ours_rewards, rsl_rewards, ours, alg, batch = _lockstep(tmp_path, monkeypatch)
    assert batch["next", "terminated"].any() and not batch["next", "truncated"].any()
    assert rsl_rewards == pytest.approx(ours_rewards, abs=1e-5)
    assert len(set(round(r, 4) for r in ours_rewards)) > 1  # the policy changed between rollouts
    _assert_same_networks(ours, alg)


def test_lockstep_through_time_outs_needs_rsl_rl_bootstrap(tmp_path, monkeypatch):
    """Episodes of 5 steps (a time-out in every 8-step rollout): with ``ppo.timeout_bootstrap=current`` ours still
    trains step for step as rsl_rl does; with "next" (the value of the final observation) the networks part."""
    ours_rewards, rsl_rewards, ours, alg, batch = _lockstep(tmp_path, monkeypatch, max_steps=5)
    assert batch["next", "truncated"].any()
    assert rsl_rewards == pytest.approx(ours_rewards, abs=1e-5)
    _assert_same_networks(ours, alg)
    _, _, ours_next, alg_next, _ = _lockstep(tmp_path / "next", monkeypatch, max_steps=5, timeout_bootstrap="next")
    with pytest.raises(AssertionError):
        _assert_same_networks(ours_next, alg_next)


@pytest.mark.slow
def test_first_iteration_on_newton_equals_rsl_rl_5(tmp_path, monkeypatch):
    """The Newton walk env (8 robots, CPU): one whole iteration of each from the same weights and noise gives the
    same rollout reward and the same networks, so the env's observations, rewards and dones reach both learners
    alike. (Later iterations part slowly: the update's float rounding, ~3e-8 in the weights, grows through the
    contact physics; on 2026-12-13 three iterations ended ~1e-2 apart, so only one is compared.)"""
    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.learn.train import resolve

    def make_env():
        cfg = resolve(REPO / "configs" / "locomotion" / "walk.yaml", ["env.terrain.rows=2",
                      "env.terrain.cols_per_kind=1"], num_envs=8, device="cpu")
        return LocomotionEnv(cfg.env)

    ours_rewards, rsl_rewards, ours, alg, batch = _lockstep(tmp_path, monkeypatch, iters=1, n=8, make_env=make_env)
    assert rsl_rewards == pytest.approx(ours_rewards, abs=1e-7) and ours_rewards[0] != 0.0
    _assert_same_networks(ours, alg)


def _load_script():
    spec = importlib.util.spec_from_file_location("compare_rsl_rl", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
