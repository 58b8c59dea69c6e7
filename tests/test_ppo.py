"""PPO on the toy env: configs, learning, checkpoints and exact resume, metrics, KL-adaptive lr, 2-rank gloo."""

from __future__ import annotations

import csv
import math
import os
import socket
from dataclasses import dataclass, field

import pytest
import torch
from torchrl.envs.utils import check_env_specs

from quadwarp.config import ConfigError, config_help, field_docs, load_config, save_config, to_dict
from quadwarp.learn.models import ActorCritic, MapEncoder, ModelConfig
from quadwarp.learn.normalizer import RunningNormalizer
from quadwarp.learn.ppo import (PPOConfig, PPOTrainer, adapt_learning_rate, bootstrap_timeouts_with_current_value_,
                                grad_clip_groups, load_policy)
from quadwarp.learn.toy_env import ToyLocomotionEnv

SMALL_MODEL = dict(actor_hidden_dims=[64, 64], critic_hidden_dims=[64, 64], map_channels=[8, 16], map_features=16)


def small_cfg(tmp_path, **kw) -> PPOConfig:
    return PPOConfig(run_root=str(tmp_path / "runs"), tensorboard=False, log_interval=1000,
                     model=ModelConfig(**SMALL_MODEL), **kw)


def flat_params(model: torch.nn.Module) -> torch.Tensor:
    return torch.cat([t.detach().reshape(-1).double() for t in model.state_dict().values()])


# --- config ------------------------------------------------------------------------------------


@dataclass
class _Inner:
    width: int = 3
    """Width in cells."""
    scale_m: float = 0.5
    """Scale, m."""


@dataclass
class _Outer:
    name: str = "x"
    """A name."""
    dims: list[int] = field(default_factory=lambda: [1, 2])
    """Some widths."""
    inner: _Inner = field(default_factory=_Inner)
    """Nested settings."""


def test_load_config_file_and_overrides(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("name: y\ninner:\n  width: 7\n")
    cfg = load_config(_Outer, path, ["inner.scale_m=2", "dims=[4, 5, 6]"])
    assert cfg == _Outer(name="y", dims=[4, 5, 6], inner=_Inner(width=7, scale_m=2.0))
    assert isinstance(cfg.inner.scale_m, float)
    save_config(cfg, tmp_path / "out" / "config.yaml")
    assert load_config(_Outer, tmp_path / "out" / "config.yaml") == cfg
    assert to_dict(cfg) == {"name": "y", "dims": [4, 5, 6], "inner": {"width": 7, "scale_m": 2.0}}


def test_override_into_a_dict_field_keeps_its_other_entries():
    from quadwarp.envs.config import LocomotionEnvConfig as Env

    start = ["terrain.tile_params={enclosure: {top_max_m: 0.6}, boxes_climb: {top_max_m: 0.6}}",
             "rewards.collision.params={groups: [trunk], threshold: 1.0}"]
    cfg = load_config(Env, None, [*start, "terrain.tile_params.enclosure.top_max_m=0.7",
                                  "terrain.tile_params.gap.gap_max_m=0.9", "rewards.collision.params.threshold=2"])
    assert cfg.terrain.tile_params == {"enclosure": {"top_max_m": 0.7}, "boxes_climb": {"top_max_m": 0.6},
                                       "gap": {"gap_max_m": 0.9}}
    assert cfg.rewards.collision.params == {"groups": ["trunk"], "threshold": 2}
    # a key that stops at the entry or at the field still replaces it whole
    assert load_config(Env, None, [*start, "terrain.tile_params.enclosure={}"]).terrain.tile_params == {
        "enclosure": {}, "boxes_climb": {"top_max_m": 0.6}}
    assert load_config(Env, None, [*start, "terrain.tile_params={gap: {}}"]).terrain.tile_params == {"gap": {}}
    with pytest.raises(ConfigError, match=r"'rewards\.collision\.params\.threshold' is 1\.0, not a mapping"):
        load_config(Env, None, [*start, "rewards.collision.params.threshold.low=1"])
    with pytest.raises(ConfigError, match=r"'terrain\.tile_params\.enclosure'.*expected dict"):
        load_config(Env, None, ["terrain.tile_params.enclosure=0.5"])


def test_config_errors_name_the_key(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text("inner:\n  widht: 7\n")
    with pytest.raises(ConfigError, match=r"'inner\.widht'.*width, scale_m"):
        load_config(_Outer, path)
    with pytest.raises(ConfigError, match=r"'inner\.width'.*expected int"):
        load_config(_Outer, None, ["inner.width=wide"])
    with pytest.raises(ConfigError, match=r"'dims\[1\]'.*expected int"):
        load_config(_Outer, None, ["dims=[1, 2.5]"])
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        load_config(_Outer, None, ["inner.width"])
    with pytest.raises(ConfigError, match="KEY=VALUE"):
        load_config(_Outer, None, ["inner..width=3"])
    with pytest.raises(ConfigError, match=r"'inner'.*mapping"):
        load_config(_Outer, None, ["inner=3"])
    with pytest.raises(ConfigError, match=r"'model\.activation'.*'elu'"):
        load_config(PPOConfig, None, ["model.activation=swish"])
    with pytest.raises(ConfigError, match=r"'gamma'.*expected float"):
        load_config(PPOConfig, None, ["gamma=true"])
    with pytest.raises(ConfigError, match=r"'gamma'.*expected float"):
        load_config(PPOConfig, None, ["gamma=high"])
    # YAML 1.1 reads 1e-5 (no dot) as a string; a float field takes it as the number it spells
    assert load_config(PPOConfig, None, ["min_lr=1e-5", "learning_rate=3E-4"]).min_lr == 1e-5


def test_field_docs_give_help_for_every_field():
    docs = field_docs(PPOConfig)
    assert docs["gamma"] == "Discount factor per policy step."
    assert docs["model.init_noise_std"].startswith("Initial action std")
    assert all(docs.values()), [k for k, v in docs.items() if not v]
    text = config_help(_Outer)
    assert "inner.scale_m: float = 0.5" in text and "Scale, m." in text


# --- pieces ------------------------------------------------------------------------------------


def test_toy_env_specs_and_keys():
    env = ToyLocomotionEnv(4, max_steps=5)
    check_env_specs(env)
    still = lambda td: td.set("action", torch.zeros(4, 12))  # noqa: E731
    td = env.rollout(7, still, break_when_any_done=False)
    assert td["policy"].shape == (4, 7, 45) and td["map"].shape == (4, 7, 3, 20, 10)
    assert td["critic"].shape == (4, 7, 48) and td["action"].shape == (4, 7, 12)
    assert td["next", "truncated"][:, 4].all() and not td["next", "truncated"][:, [0, 1, 2, 3, 5, 6]].any()
    assert not td["next", "terminated"].any()
    push = lambda td: td.set("action", torch.full((4, 12), 2.0))  # noqa: E731
    td = env.rollout(7, push, break_when_any_done=False)
    assert td["next", "terminated"][:, 2].all() and not td["next", "truncated"].any()


def test_normalizer_matches_batch_moments_and_freezes_in_eval():
    norm = RunningNormalizer(3)
    x = torch.randn(1000, 3, dtype=torch.float64) * torch.tensor([1.0, 2.0, 3.0]) + 5.0
    for chunk in x.split(137):
        norm.update(chunk)
    torch.testing.assert_close(norm.mean, x.mean(0))
    torch.testing.assert_close(norm.var, x.var(0, unbiased=False))
    norm.eval()
    norm.update(torch.zeros(10, 3))
    assert norm.count == 1000
    norm.train()
    norm.update(torch.zeros(0, 3))  # an empty batch changes nothing
    assert norm.count == 1000 and torch.isfinite(norm.mean).all()
    from quadwarp.profiling import host_reads

    assert host_reads(lambda: norm.update(x[:50])) == []  # no host sync in a training update


@pytest.mark.parametrize("clip", (5.0, 0.0))
def test_normalizer_clamps_unless_clip_is_zero(clip):
    norm = RunningNormalizer(2, clip=clip)
    norm.update(torch.tensor([[-1.0, 0.0], [1.0, 0.0]]))  # mean 0, var (1, 0)
    out = norm(torch.tensor([[100.0, 0.0]]))
    expected = 5.0 if clip else 100.0 / math.sqrt(1.0 + 1e-2)
    assert float(out[0, 0]) == pytest.approx(expected)
    ac = ActorCritic({"policy": (45,), "critic": (48,)}, 12, ModelConfig(**SMALL_MODEL, obs_clip=clip))
    assert ac.policy_net.encoder.normalizer.clip == clip  # the config reaches the model's normalizers
    with pytest.raises(ValueError, match="clip must be >= 0"):
        RunningNormalizer(2, clip=-1.0)


@pytest.mark.parametrize("eps_on", ("variance", "std"))
def test_normalizer_eps_on_variance_or_std(eps_on):
    norm = RunningNormalizer(1, clip=0.0, eps_on=eps_on)
    norm.update(torch.tensor([[-0.05], [0.05]]))  # mean 0, std 0.05
    out = float(norm(torch.tensor([[1.0]]))[0, 0])
    expected = 1.0 / (math.sqrt(0.05 ** 2 + 1e-2) if eps_on == "variance" else 0.05 + 1e-2)
    assert out == pytest.approx(expected, rel=1e-6)
    ac = ActorCritic({"policy": (45,), "critic": (48,)}, 12, ModelConfig(**SMALL_MODEL, obs_norm_eps_on=eps_on))
    assert ac.value_net.encoder.normalizer.eps_on == eps_on
    with pytest.raises(ValueError, match="eps_on must be"):
        RunningNormalizer(1, eps_on="var")


@pytest.mark.parametrize("shuffle_each_epoch", (True, False))
def test_minibatch_permutation_per_epoch_or_per_update(tmp_path, monkeypatch, shuffle_each_epoch):
    cfg = small_cfg(tmp_path, num_steps_per_env=4, num_learning_epochs=3, num_mini_batches=2,
                    shuffle_each_epoch=shuffle_each_epoch)
    trainer = PPOTrainer(ToyLocomotionEnv(8), cfg)
    seen = []
    monkeypatch.setattr(trainer, "_epochs", lambda flat, perms: seen.append(perms.clone()) or
                        torch.zeros(len(trainer.STAT_KEYS)))
    batch, _ = trainer.collect()
    trainer.update(batch)
    perms = seen[0]
    assert perms.shape == (3, 32)
    for row in perms:
        assert torch.equal(row.sort().values, torch.arange(32))
    same = all(torch.equal(perms[0], row) for row in perms[1:])
    assert same != shuffle_each_epoch


def test_actor_critic_without_map_and_map_encoder_shape():
    ac = ActorCritic({"policy": (45,), "critic": (48,)}, 12, ModelConfig(**SMALL_MODEL))
    assert not ac.uses_map and ac.in_keys == ["policy", "critic"]
    enc = MapEncoder((3, 20, 10), [8, 16], 16)
    assert enc(torch.full((2, 5, 3, 20, 10), 100.0)).shape == (2, 5, 16)
    env = ToyLocomotionEnv(4)
    ac = ActorCritic.from_env(env, ModelConfig(**SMALL_MODEL))
    td = ac.critic(ac.actor(env.reset()))
    assert td["action"].shape == (4, 12) and td["state_value"].shape == (4, 1)
    torch.testing.assert_close(td["scale"], torch.ones(4, 12))


def test_map_encoder_bf16_returns_fp32_features_close_to_fp32():
    torch.manual_seed(0)
    full = MapEncoder((3, 20, 10), [8, 16], 16)
    half = MapEncoder((3, 20, 10), [8, 16], 16, bf16=True)
    half.load_state_dict(full.state_dict())
    x = torch.randn(5, 3, 20, 10) * 0.3
    y = half(x)
    assert y.dtype == torch.float32 and y.shape == (5, 16)
    torch.testing.assert_close(y, full(x), rtol=0.05, atol=0.03)
    y.sum().backward()  # gradients reach the (fp32) weights
    assert all(p.grad is not None and p.grad.dtype == torch.float32 for p in half.parameters())


def test_kl_adaptive_learning_rate_direction():
    cfg = PPOConfig()
    assert adapt_learning_rate(1e-3, 0.05, cfg) == pytest.approx(1e-3 / 1.5)
    assert adapt_learning_rate(1e-3, 0.001, cfg) == pytest.approx(1.5e-3)
    assert adapt_learning_rate(1e-3, 0.01, cfg) == 1e-3
    assert adapt_learning_rate(1e-3, 0.0, cfg) == 1e-3
    assert adapt_learning_rate(cfg.min_lr, 1.0, cfg) == cfg.min_lr
    assert adapt_learning_rate(cfg.max_lr, 1e-6, cfg) == cfg.max_lr


def test_timeout_bootstrap_current_adds_the_step_value_to_truncated_rewards(tmp_path):
    with pytest.raises(ValueError, match="timeout_bootstrap must be"):
        PPOTrainer(ToyLocomotionEnv(4), small_cfg(tmp_path, timeout_bootstrap="V(s)"))
    trainer = PPOTrainer(ToyLocomotionEnv(4, max_steps=3), small_cfg(tmp_path, num_steps_per_env=4))
    batch, _ = trainer.collect()
    trunc = batch["next", "truncated"].clone()
    assert trunc.any() and not batch["next", "terminated"][trunc].any()
    reward, term = batch["next", "reward"].clone(), batch["next", "terminated"].clone()
    value = trainer.model.critic(batch.clone())["state_value"]
    bootstrap_timeouts_with_current_value_(batch, trainer.model.critic, 0.9)
    torch.testing.assert_close(batch["next", "reward"], reward + 0.9 * value * trunc.float())
    assert torch.equal(batch["next", "terminated"], term | trunc)


def test_trainer_lr_follows_a_fake_kl(tmp_path, monkeypatch):
    trainer = PPOTrainer(ToyLocomotionEnv(8), small_cfg(tmp_path, num_steps_per_env=4, num_learning_epochs=1,
                                                        num_mini_batches=2))
    batch, _ = trainer.collect()
    monkeypatch.setattr(trainer, "_kl", lambda mb: 1.0)
    trainer.update(batch.clone())
    assert trainer.learning_rate == pytest.approx(1e-3 / 1.5 ** 2)
    assert trainer.optimizer.param_groups[0]["lr"] == trainer.learning_rate
    monkeypatch.setattr(trainer, "_kl", lambda mb: 1e-4)
    trainer.update(batch.clone())
    assert trainer.learning_rate == pytest.approx(1e-3)


def test_gae_bootstraps_through_truncation_not_termination(tmp_path):
    cfg = small_cfg(tmp_path, num_steps_per_env=6, gamma=0.9, lam=0.8)
    trainer = PPOTrainer(ToyLocomotionEnv(4, max_steps=3), cfg)
    batch, _ = trainer.collect()
    batch["next", "terminated"][1, 1] = True  # pretend env 1 fell at step 1
    batch["next", "done"][1, 1] = True
    batch["next", "truncated"][1, 1] = False
    with torch.no_grad():
        trainer.gae(batch)
        v = trainer.model.critic(batch.select("critic", "map").clone())["state_value"].squeeze(-1)
        v_next = trainer.model.critic(batch["next"].select("critic", "map").clone())["state_value"].squeeze(-1)
    r = batch["next", "reward"].squeeze(-1)
    term = batch["next", "terminated"].squeeze(-1).float()
    done = batch["next", "done"].squeeze(-1).float()
    assert batch["next", "truncated"][:, 2].all()  # every env times out at step 2 (max_steps=3)
    adv, running = torch.zeros_like(r), torch.zeros(4)
    for t in reversed(range(6)):
        delta = r[:, t] + cfg.gamma * v_next[:, t] * (1 - term[:, t]) - v[:, t]
        running = delta + cfg.gamma * cfg.lam * (1 - done[:, t]) * running
        adv[:, t] = running
    torch.testing.assert_close(batch["advantage"].squeeze(-1), adv, rtol=1e-5, atol=1e-5)
    torch.testing.assert_close(batch["value_target"].squeeze(-1), adv + v, rtol=1e-5, atol=1e-5)


# --- training ----------------------------------------------------------------------------------


def test_ppo_improves_the_return_on_the_toy_env(tmp_path):
    cfg = small_cfg(tmp_path, max_iterations=40, save_interval=1000)
    cfg.model.use_map = False  # the toy map carries nothing the policy needs; the CNN is half the cost
    trainer = PPOTrainer(ToyLocomotionEnv(32, seed=0), cfg)
    trainer.learn()
    with open(trainer.run_dir / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    returns = [float(r["mean_step_reward"]) for r in rows]
    first, last = sum(returns[:3]) / 3, sum(returns[-3:]) / 3
    assert last > first + 0.08, (first, last)  # about 0.25 -> 0.36; a random policy stays at 0.25


def test_checkpoint_resume_is_exact_and_loads_weights_only(tmp_path):
    straight = PPOTrainer(ToyLocomotionEnv(8, seed=1), small_cfg(tmp_path, max_iterations=4, save_interval=2,
                                                                 seed=3, num_steps_per_env=8), run_dir=tmp_path / "a")
    straight.learn()
    first = PPOTrainer(ToyLocomotionEnv(8, seed=1), small_cfg(tmp_path, max_iterations=2, save_interval=2,
                                                              seed=3, num_steps_per_env=8), run_dir=tmp_path / "b")
    first.learn()
    ckpt = tmp_path / "b" / "checkpoints" / "latest.pt"
    assert (tmp_path / "b" / "checkpoints" / "model_2.pt").exists()
    state = torch.load(ckpt, weights_only=True)
    assert state["iteration"] == 2 and "optimizer" in state and state["ranks"][0]["env"] is not None
    assert any(k.endswith("normalizer.count") for k in state["model"])
    resumed = PPOTrainer(ToyLocomotionEnv(8, seed=99), small_cfg(tmp_path, max_iterations=4, save_interval=2,
                                                                 seed=3, num_steps_per_env=8), run_dir=tmp_path / "b")
    resumed.resume(ckpt)
    resumed.learn()
    assert resumed.iteration == 4
    assert torch.equal(flat_params(resumed.model), flat_params(straight.model))
    assert resumed.learning_rate == straight.learning_rate
    policy = load_policy(tmp_path / "a" / "checkpoints" / "model_4.pt", ToyLocomotionEnv(8))
    assert torch.equal(flat_params(policy), flat_params(straight.model)) and not policy.training
    with open(tmp_path / "b" / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    with open(tmp_path / "a" / "metrics.csv") as f:
        rows_a = list(csv.DictReader(f))
    assert [r["iteration"] for r in rows] == ["1", "2", "3", "4"]
    assert [r["mean_return"] for r in rows] == [r["mean_return"] for r in rows_a]


def test_run_folder_and_metrics_columns(tmp_path):
    trainer = PPOTrainer(ToyLocomotionEnv(8), small_cfg(tmp_path, max_iterations=3, save_interval=2,
                                                        num_steps_per_env=8, experiment_name="toy"))
    trainer.learn()
    run = trainer.run_dir
    assert run.parent == tmp_path / "runs" / "toy"
    assert load_config(PPOConfig, run / "config.yaml") == trainer.cfg
    assert sorted(p.name for p in (run / "checkpoints").iterdir()) == ["latest.pt", "model_2.pt", "model_3.pt", "policy.pt"]
    with open(run / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    assert [int(r["iteration"]) for r in rows] == [1, 2, 3]
    for col in ("env_steps", "steps_per_s", "mean_return", "mean_episode_length", "loss_objective", "loss_critic",
                "entropy", "kl", "learning_rate", "action_std", "eta_s", "env/goal_error", "env/episode/steps"):
        assert col in rows[0] and rows[0][col] != "", col
    assert int(rows[-1]["env_steps"]) == 3 * 8 * 8


# --- two ranks ---------------------------------------------------------------------------------


def _rank_main(rank: int, world: int, port: int, tmp: str) -> None:
    import torch.distributed as dist

    os.environ.update(MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
    torch.set_num_threads(1)
    dist.init_process_group("gloo", rank=rank, world_size=world)
    try:
        cfg = PPOConfig(run_root=os.path.join(tmp, "runs"), tensorboard=False, log_interval=1000, max_iterations=3,
                        save_interval=3, num_steps_per_env=8, model=ModelConfig(**SMALL_MODEL))
        trainer = PPOTrainer(ToyLocomotionEnv(8), cfg, run_dir=os.path.join(tmp, "run"))
        init = flat_params(trainer.model)
        trainer.learn()
        torch.save({"params": flat_params(trainer.model), "init": init, "first_obs": trainer.env.g.clone()},
                   os.path.join(tmp, f"rank{rank}.pt"))
    finally:
        dist.destroy_process_group()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_two_gloo_ranks_end_with_identical_parameters(tmp_path):
    torch.multiprocessing.spawn(_rank_main, args=(2, _free_port(), str(tmp_path)), nprocs=2, join=True)
    r0, r1 = (torch.load(tmp_path / f"rank{r}.pt", weights_only=True) for r in range(2))
    assert torch.equal(r0["params"], r1["params"]) and not torch.equal(r0["params"], r0["init"])
    assert not torch.equal(r0["first_obs"], r1["first_obs"])  # each rank its own env seed
    ckpt = torch.load(tmp_path / "run" / "checkpoints" / "latest.pt", weights_only=True)
    assert len(ckpt["ranks"]) == 2 and ckpt["iteration"] == 3
    with open(tmp_path / "run" / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    assert int(rows[-1]["env_steps"]) == 3 * 2 * 8 * 8


def test_tensorboard_is_optional(tmp_path, monkeypatch, capsys):
    import sys

    from quadwarp.learn.metrics import MetricsLog

    monkeypatch.setitem(sys.modules, "torch.utils.tensorboard", None)  # import fails as if not installed
    log = MetricsLog(tmp_path, tensorboard=True)
    assert log.tb is None and "tensorboard is not installed" in capsys.readouterr().err
    log.write({"iteration": 1, "a": 1.0})
    log.write({"iteration": 2, "a": 2.0, "b": 3.0})  # a new column rewrites the header
    with open(tmp_path / "metrics.csv") as f:
        assert list(csv.reader(f)) == [["iteration", "a", "b"], ["1", "1", ""], ["2", "2", "3"]]


def test_time_budget_stops_early_and_saves(tmp_path, monkeypatch):
    import quadwarp.learn.ppo as ppo_mod

    clock = {"t": 0.0}

    def fake_clock():
        clock["t"] += 1.0  # every reading advances one second
        return clock["t"]

    trainer = PPOTrainer(ToyLocomotionEnv(4), small_cfg(tmp_path, max_iterations=50, save_interval=100,
                                                        num_steps_per_env=2, num_learning_epochs=1))
    monkeypatch.setattr(ppo_mod.time, "perf_counter", fake_clock)
    trainer.learn(time_budget_s=30.0)
    assert 2 <= trainer.iteration < 50  # stopped early, after the warm-up iteration
    assert (trainer.run_dir / "checkpoints" / "latest.pt").is_file()
    assert (trainer.run_dir / "checkpoints" / f"model_{trainer.iteration}.pt").is_file()
    from quadwarp.learn.ppo import load_policy

    small = trainer.run_dir / "checkpoints" / "policy.pt"
    assert small.stat().st_size < (trainer.run_dir / "checkpoints" / "latest.pt").stat().st_size
    model = load_policy(small, trainer.env)
    for a, b in zip(model.state_dict().values(), trainer.model.state_dict().values()):
        assert torch.equal(a, b)


def test_kl_is_read_off_the_loss_forward_pass(tmp_path):
    from quadwarp.learn.ppo import gaussian_kl

    trainer = PPOTrainer(ToyLocomotionEnv(8), small_cfg(tmp_path, num_steps_per_env=6, num_learning_epochs=1))
    batch, _ = trainer.collect()
    trainer.update(batch.clone())  # one update: the current policy now differs from the rollout's
    with torch.no_grad():
        trainer.gae(batch)
    mb = batch.reshape(-1)[:16]
    trainer.loss(mb)
    cached = trainer._kl(mb)
    with torch.no_grad():
        td = trainer.model.gaussian(mb.select(*trainer.model.gaussian.in_keys))
        explicit = float(gaussian_kl(mb.get("loc"), mb.get("scale"), td.get("loc"), td.get("scale")).mean())
    assert explicit > 1e-6 and cached == pytest.approx(explicit, rel=1e-5)


def test_learning_curve_png(tmp_path, capsys):
    from quadwarp.cli import main

    trainer = PPOTrainer(ToyLocomotionEnv(8), small_cfg(tmp_path, max_iterations=3, num_steps_per_env=8,
                                                        num_learning_epochs=1))
    trainer.learn()
    out = tmp_path / "curve.png"
    assert main(["curves", str(trainer.run_dir), "--out", str(out), "--columns", "mean_step_reward", "kl"]) == 0
    assert out.read_bytes()[:4] == b"\x89PNG" and out.stat().st_size > 10_000
    assert main(["curves", str(trainer.run_dir), "--columns", "nope"]) == 1
    assert "none of the columns" in capsys.readouterr().err


def test_init_from_takes_networks_and_counts_not_optimizer(tmp_path):
    a = PPOTrainer(ToyLocomotionEnv(8), small_cfg(tmp_path / "a", max_iterations=2))
    a.learn()
    policy = a.run_dir / "checkpoints" / "policy.pt"
    b = PPOTrainer(ToyLocomotionEnv(8), small_cfg(tmp_path / "b", max_iterations=3, init_from=str(policy)))
    assert b.iteration == 2 and b.total_env_steps == a.total_env_steps
    for (k, va), vb in zip(a.model.state_dict().items(), b.model.state_dict().values()):
        torch.testing.assert_close(va, vb, msg=k)
    assert not b.optimizer.state  # a fresh optimizer
    # warm start under the adaptive schedule: from the floor, raised by the KL rule as the updates allow
    assert b.learning_rate == b.cfg.min_lr and b.optimizer.param_groups[0]["lr"] == pytest.approx(b.cfg.min_lr)
    b.learn()
    assert b.iteration == 3 and b.learning_rate > b.cfg.min_lr
    fixed = PPOTrainer(ToyLocomotionEnv(8), small_cfg(tmp_path / "d", schedule="fixed", init_from=str(policy)))
    assert fixed.learning_rate == fixed.cfg.learning_rate  # a fixed schedule keeps its rate
    with pytest.raises(FileNotFoundError, match="ppo.init_from"):
        PPOTrainer(ToyLocomotionEnv(8), small_cfg(tmp_path / "c", init_from=str(tmp_path / "missing.pt")))
    quiet = PPOTrainer(ToyLocomotionEnv(8), small_cfg(tmp_path / "e", init_from=str(policy), init_std=0.3))
    torch.testing.assert_close(quiet.model.action_std, torch.full_like(b.model.action_std, 0.3))
    assert not torch.allclose(b.model.action_std, quiet.model.action_std)  # b kept the checkpoint's
    with pytest.raises(ValueError, match="ppo.init_std must be positive"):
        PPOTrainer(ToyLocomotionEnv(8), small_cfg(tmp_path / "f", init_from=str(policy), init_std=0.0))


class CurriculumToyEnv(ToyLocomotionEnv):
    """The toy env with curriculum rows, as the locomotion env keeps them."""

    def __init__(self, num_envs: int = 8):
        super().__init__(num_envs)
        self.levels = torch.arange(num_envs) % 3

    def curriculum_state(self) -> dict:
        return {"terrain_level": self.levels.clone(), "rows": 3}

    def load_curriculum_state(self, state: dict) -> None:
        if state.get("rows", 3) != 3:
            raise ValueError("saved for a terrain of 5 rows")
        level = torch.as_tensor(state["terrain_level"])
        self.levels = level[torch.arange(self.num_envs) % level.numel()]


def test_init_from_continues_the_curriculum_of_the_checkpoint(tmp_path, capsys):
    """policy.pt keeps the env's curriculum rows; a run started from it (or from a full checkpoint) puts its worlds
    on them, unless ppo.init_curriculum is false."""
    a_env = CurriculumToyEnv(8)
    a = PPOTrainer(a_env, small_cfg(tmp_path / "a", max_iterations=1))
    a_env.levels = torch.tensor([2, 2, 1, 0, 2, 1, 2, 2])
    a.learn()
    ckpts = a.run_dir / "checkpoints"
    policy = torch.load(ckpts / "policy.pt", weights_only=True)
    assert policy["curriculum"]["terrain_level"].tolist() == [2, 2, 1, 0, 2, 1, 2, 2]
    b = PPOTrainer(CurriculumToyEnv(4), small_cfg(tmp_path / "b", init_from=str(ckpts / "policy.pt")))
    assert b.env.levels.tolist() == [2, 2, 1, 0]  # fewer worlds: the saved rows in turn
    assert "init_from: curriculum rows from policy.pt (mean row 1.50)" in capsys.readouterr().err
    torch.save({**torch.load(ckpts / "latest.pt", weights_only=True), "ranks": [{"env": {
        "terrain_level": torch.tensor([1, 0])}}]}, tmp_path / "full.pt")
    c = PPOTrainer(CurriculumToyEnv(4), small_cfg(tmp_path / "c", init_from=str(tmp_path / "full.pt")))
    assert c.env.levels.tolist() == [1, 0, 1, 0]
    fresh = PPOTrainer(CurriculumToyEnv(4), small_cfg(tmp_path / "d", init_from=str(ckpts / "policy.pt"),
                                                       init_curriculum=False))
    assert fresh.env.levels.tolist() == [0, 1, 2, 0]
    # rows of another terrain (a specialist started from the walking policy) leave the env's own, with a notice
    torch.save({**policy, "curriculum": {"terrain_level": torch.zeros(2), "rows": 5}}, tmp_path / "other.pt")
    other = PPOTrainer(CurriculumToyEnv(4), small_cfg(tmp_path / "e", init_from=str(tmp_path / "other.pt")))
    assert other.env.levels.tolist() == [0, 1, 2, 0] and other.iteration == 1
    assert "init_from: the env's own first curriculum rows (saved for a terrain of 5 rows)" in capsys.readouterr().err
    # so do a full checkpoint's env rows of another terrain (the env state keeps the row count too)
    torch.save({**torch.load(ckpts / "latest.pt", weights_only=True), "ranks": [{"env": {
        "terrain_level": torch.tensor([4, 4]), "rows": 5}}]}, tmp_path / "other_full.pt")
    other = PPOTrainer(CurriculumToyEnv(4), small_cfg(tmp_path / "g", init_from=str(tmp_path / "other_full.pt")))
    assert other.env.levels.tolist() == [0, 1, 2, 0]
    assert "saved for a terrain of 5 rows" in capsys.readouterr().err
    # an env without a curriculum ignores the saved rows
    assert PPOTrainer(ToyLocomotionEnv(8), small_cfg(tmp_path / "f", init_from=str(ckpts / "policy.pt"))).iteration == 1


def test_curve_limits_clip_rare_outliers_only():
    from quadwarp.learn.curves import robust_limits

    smooth = [float(i) for i in range(100)]
    assert robust_limits(smooth) is None  # nothing to clip
    spiky = smooth[:50] + [-5e9] + smooth[51:]
    lo, hi = robust_limits(spiky)
    assert -5e9 < lo < 0.0 and 99.0 < hi < 300.0


@pytest.mark.parametrize("per_network", [True, False])
def test_gradient_clipping_per_network(per_network):
    """As rsl_rl 5.x: a huge value-loss gradient is clipped on the critic alone and leaves the policy's step as it
    is; with one global norm (rsl_rl 1.x) it shrinks the policy's gradient too."""
    torch.manual_seed(0)
    ac = ActorCritic.from_env(ToyLocomotionEnv(4), ModelConfig(**SMALL_MODEL))
    groups = grad_clip_groups(ac, per_network)
    assert sum(map(len, groups)) == len(list(ac.parameters())) and len(groups) == (2 if per_network else 1)
    for p in ac.policy_net.parameters():
        p.grad = torch.full_like(p, 1e-4)  # a small policy gradient, norm well under 1
    for p in ac.value_net.parameters():
        p.grad = torch.full_like(p, 10.0)  # a value gradient far over 1
    actor_before = torch.cat([p.grad.flatten() for p in ac.policy_net.parameters()]).clone()
    for g in groups:
        torch.nn.utils.clip_grad_norm_(g, 1.0)
    actor_after = torch.cat([p.grad.flatten() for p in ac.policy_net.parameters()])
    critic_norm = torch.cat([p.grad.flatten() for p in ac.value_net.parameters()]).norm()
    if per_network:
        torch.testing.assert_close(actor_after, actor_before)
        assert critic_norm == pytest.approx(1.0, rel=1e-4)
    else:
        assert actor_after.norm() < 1e-3 * actor_before.norm()
