"""The PPO update replayed from a CUDA graph computes what the eager update does; its entropy term and its
fallback to eager steps."""

from __future__ import annotations

import math

import pytest
import torch
from torchrl.modules.distributions import IndependentNormal

from quadwarp.learn import ppo as ppo_module
from quadwarp.learn.models import ModelConfig
from quadwarp.learn.ppo import PPOConfig, PPOTrainer, gaussian_entropy
from quadwarp.learn.toy_env import ToyLocomotionEnv
from quadwarp.learn.update_graph import GraphUnsafe
from quadwarp.profiling import host_reads

SMALL_MODEL = dict(actor_hidden_dims=[64, 64], critic_hidden_dims=[64, 64], map_channels=[8, 16], map_features=16)
CUDA = pytest.mark.skipif(not torch.cuda.is_available(), reason="CUDA graphs need a GPU")


def trainer_for(tmp_path, device: str, graph: bool, name: str) -> PPOTrainer:
    cfg = PPOConfig(run_root=str(tmp_path / name), tensorboard=False, log_interval=1000, device=device,
                    num_steps_per_env=8, num_learning_epochs=3, num_mini_batches=2, cuda_graph=graph, tf32=False,
                    model=ModelConfig(**SMALL_MODEL))
    return PPOTrainer(ToyLocomotionEnv(64, device=device), cfg)


def test_entropy_term_is_the_policy_distribution_entropy():
    log_std = torch.tensor([-1.0, 0.0, 0.3, 2.0])
    loc = torch.randn(5, 4)
    dist = IndependentNormal(loc, log_std.exp().expand_as(loc))
    torch.testing.assert_close(gaussian_entropy(log_std).expand(5), dist.entropy())
    assert float(gaussian_entropy(torch.zeros(12))) == pytest.approx(6 * (1 + math.log(2 * math.pi)))


def test_failed_capture_falls_back_to_eager_steps(tmp_path, monkeypatch, capsys):
    trainer = trainer_for(tmp_path, "cpu", False, "a")
    reference = trainer_for(tmp_path, "cpu", False, "b")
    trainer._graphed = True  # as on CUDA; the capture then fails

    def refuse(*args, **kwargs):  # what UpdateGraph raises when its warm-up finds a host sync
        raise GraphUnsafe("the minibatch steps sync the host: called a synchronizing CUDA operation")

    monkeypatch.setattr(ppo_module, "UpdateGraph", refuse)
    batch, _ = trainer.collect()
    torch.manual_seed(1)
    stats = trainer.update(batch.clone())
    torch.manual_seed(1)
    ref_stats = reference.update(batch.clone())
    assert "updating eagerly" in capsys.readouterr().err and not trainer._graphed
    assert stats == pytest.approx(ref_stats)
    assert set(PPOTrainer.STAT_KEYS) <= set(stats)


@CUDA
def test_graphed_update_matches_eager_update(tmp_path):
    graphed = trainer_for(tmp_path, "cuda:0", True, "graph")
    eager = trainer_for(tmp_path, "cuda:0", False, "eager")
    eager.model.load_state_dict(graphed.model.state_dict())
    for it in range(3):  # capture + first replay, then replays with new data
        batch, _ = graphed.collect()
        torch.manual_seed(it)
        g = graphed.update(batch.clone())
        torch.manual_seed(it)
        e = eager.update(batch.clone())
        assert graphed._graph is not None, "the update was not captured"
        for key in PPOTrainer.STAT_KEYS:
            assert g[key] == pytest.approx(e[key], rel=1e-3, abs=1e-4), key
        assert g["learning_rate"] == pytest.approx(e["learning_rate"])
        for (name, a), b in zip(graphed.model.state_dict().items(), eager.model.state_dict().values()):
            torch.testing.assert_close(a, b, rtol=1e-3, atol=1e-4, msg=f"{name} after update {it}")


def test_minibatch_steps_read_nothing_back_to_the_host(tmp_path):
    """What the CUDA graph captures (``_epochs``) must not copy tensors to or from the host; on the CPU the optimizer
    takes the learning rate as a float (``_set_optimizer_lr``) and non-fused Adam keeps its step count on the host
    (``_init_group`` makes it, ``_single_tensor_adam`` reads it), all CPU-only (fused Adam on CUDA does neither)."""
    trainer = trainer_for(tmp_path, "cpu", False, "probe")
    batch, _ = trainer.collect()
    trainer.gae(batch)
    flat = batch.exclude("next").reshape(-1)
    perms = torch.stack([torch.randperm(flat.shape[0])])
    cpu_only = {"_set_optimizer_lr", "_single_tensor_adam", "_init_group"}
    calls = host_reads(lambda: trainer._epochs(flat, perms), allowed=cpu_only)
    assert not calls, calls


def test_warmup_is_undone_so_the_first_replay_is_the_first_update(tmp_path):
    """UpdateGraph's warm-up steps are undone by ``restore``: afterwards an update computes what a fresh trainer's
    first update does (networks, Adam state, learning rate)."""
    from quadwarp.learn.update_graph import restore, snapshot

    a = trainer_for(tmp_path, "cpu", False, "a")
    b = trainer_for(tmp_path, "cpu", False, "b")
    batch, _ = a.collect()
    saved = snapshot(a)
    a.gae(batch)
    flat = batch.exclude("next").reshape(-1)
    a._epochs(flat, torch.stack([torch.randperm(flat.shape[0])]))  # the warm-up: params, Adam state and lr move
    assert a.optimizer.state and not torch.equal(a.model.policy_net.log_std, b.model.policy_net.log_std)
    restore(a, saved)
    torch.manual_seed(3)
    sa = a.update(batch.clone())
    torch.manual_seed(3)
    sb = b.update(batch.clone())
    assert sa == pytest.approx(sb, rel=1e-5, abs=1e-7)
    for (name, x), y in zip(a.model.state_dict().items(), b.model.state_dict().values()):
        torch.testing.assert_close(x, y, msg=name)
