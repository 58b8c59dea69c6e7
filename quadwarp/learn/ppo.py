"""PPO for batched TorchRL envs, after rsl_rl: rollouts, GAE, clipped PPO, KL-adaptive learning rate.

One :class:`PPOTrainer` per process. Under ``torchrun`` every rank steps its own env (seeded
``seed + rank``), gradients and KL are averaged over ranks, and rank 0 logs and saves. A run folder
is ``<run_root>/<experiment_name>/<YYYYmmdd-HHMMSS>/`` holding ``config.yaml``, ``metrics.csv``,
TensorBoard events and ``checkpoints/model_<iteration>.pt`` + ``latest.pt``.
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Literal

import torch
import torch.distributed as dist
from tensordict import TensorDict, TensorDictBase
from torchrl.envs import EnvBase
from torchrl.envs.utils import ExplorationType, set_exploration_type
from torchrl.objectives import ClipPPOLoss
from torchrl.objectives.value import GAE

from ..config import from_dict, save_config, to_dict
from ..fileio import atomic_torch_save
from .checkpoint import (curriculum_state, env_state, mean_row, policy_of, rng_state, saved_curriculum,
                         seed_everything, set_rng_state)
from .distributed import all_reduce_grads, distributed_info, resolve_device
from .metrics import MetricsLog, flatten_scalars, format_row
from .models import ActorCritic, ModelConfig
from .update_graph import GraphUnsafe, UpdateGraph


@dataclass
class PPOConfig:
    """PPO hyperparameters (rsl_rl's defaults) and the run settings."""

    experiment_name: str = "ppo"
    """Run folders go to <run_root>/<experiment_name>/<YYYYmmdd-HHMMSS>/."""
    run_root: str = "runs"
    """Root folder of all runs."""
    seed: int = 0
    """Seed of the networks' initialization; rank r seeds its env and sampling with seed + r."""
    device: str = "cpu"
    """Torch device of the networks: cpu, cuda or cuda:N (under torchrun, cuda means cuda:<local rank>)."""
    num_steps_per_env: int = 24
    """Policy steps each env takes per iteration (rollout length)."""
    max_iterations: int = 1500
    """Iterations (rollout + update) to train for; a resumed run stops at the same total."""
    save_interval: int = 50
    """Save checkpoints/model_<it>.pt every this many iterations (and at the end)."""
    learning_rate: float = 1.0e-3
    """Adam learning rate (the initial one under the adaptive schedule)."""
    schedule: Literal["adaptive", "fixed"] = "adaptive"
    """adaptive: divide the lr by 1.5 when KL > 2 desired_kl, multiply by 1.5 when KL < desired_kl / 2."""
    desired_kl: float = 0.01
    """Target KL divergence between the rollout policy and the updated one, per minibatch."""
    min_lr: float = 1.0e-5
    """Lower bound of the adaptive learning rate."""
    max_lr: float = 1.0e-2
    """Upper bound of the adaptive learning rate."""
    clip_param: float = 0.2
    """PPO ratio clip epsilon; also the value clip when use_clipped_value_loss."""
    num_learning_epochs: int = 5
    """Passes over the rollout per iteration."""
    num_mini_batches: int = 4
    """Minibatches per epoch (the rollout of N envs x num_steps_per_env is split into this many)."""
    shuffle_each_epoch: bool = True
    """Draw a new minibatch split every epoch; False: one permutation for all epochs of an update (as rsl_rl)."""
    gamma: float = 0.99
    """Discount factor per policy step."""
    lam: float = 0.95
    """GAE lambda."""
    entropy_coef: float = 0.01
    """Entropy bonus weight (rsl_rl uses 0.005 for walking)."""
    value_loss_coef: float = 1.0
    """Weight of the value loss."""
    use_clipped_value_loss: bool = True
    """Clip the value prediction around the rollout's value, by clip_param."""
    max_grad_norm: float = 1.0
    """Gradients are clipped to this norm."""
    clip_grad_per_network: bool = False
    """Clip the actor's and the critic's gradients each to ``max_grad_norm`` (as rsl_rl 5.x does); false: one norm
    over all parameters (rsl_rl 1.x / legged_gym; every shipped policy), where a large value-loss gradient also
    shrinks the policy's step. On the toy env (3 seeds, experiments/README.md) per network learned ~3 % less."""
    normalize_advantage: bool = True
    """Normalize advantages to zero mean, unit std over each rank's rollout."""
    auto_reset_env: bool = False
    """Set if the env resets itself on done, so ("next", obs) after a truncation is already the new episode's:
    truncated episodes then bootstrap from the last valid value."""
    timeout_bootstrap: str = "next"
    """How a truncated (timed-out) step is bootstrapped: "next", by the value of the episode's final observation
    (TorchRL's GAE); "current", as rsl_rl does, by adding gamma * V(s_t) of the step's own observation to its reward
    and ending the return there (the rsl_rl comparison uses it, so that the two losses see the same targets). "next"
    needs a final observation like the episode's others: the locomotion env draws no new command at a time-out
    (``experiments/truncation_values.py``)."""
    log_interval: int = 1
    """Print a log line every this many iterations (metrics.csv gets every one)."""
    tensorboard: bool = True
    """Also write TensorBoard events (skipped, with a notice, if tensorboard is not installed)."""
    init_from: str | None = None
    """Start from the networks (weights and normalizers) of this checkpoint (a ``policy.pt`` or a full one), with its
    iteration and env-step counts so curves continue, and the curriculum rows it saved (``init_curriculum``);
    optimizer, RNG and episodes start fresh (not an exact resume: use ``--resume`` for that). Under the adaptive
    schedule the learning rate starts at ``min_lr`` and climbs as the KL allows (a fresh Adam's first steps move
    every weight by about the learning rate: at 1e-3 the first update of a trained policy reached a KL of 2.8 and
    undid ~100 iterations). None: random initialization."""
    init_std: float | None = None
    """With ``init_from``: set the policy's action std (every dimension) to this after loading, e.g. lower, to go
    on under less exploration noise (with a smaller ``entropy_coef``, which otherwise pulls it back up); None keeps
    the checkpoint's. A ``--resume`` restores the run's own std."""
    init_curriculum: bool = True
    """With ``init_from``: put the env's worlds on the curriculum rows that checkpoint saved (``policy.pt`` keeps
    them), so that a new run goes on where the last one was; false, or a checkpoint without them or of another
    terrain (a specialist started from the walking policy): the env's own first rows (``curriculum.max_init_level``)."""
    cuda_graph: bool = True
    """On CUDA (one process): replay the whole update (every epoch's minibatch steps: loss, backward, gradient clip,
    Adam, KL-adaptive learning rate) from one CUDA graph, captured at the first update. It computes the same as the
    eager update. If the warm-up before capturing finds a host sync, training goes on eagerly with a notice; if the
    capture itself fails, training stops with an error that says to set this false."""
    fused_adam: bool = True
    """On CUDA: fused Adam reading the learning rate as a device tensor (the CUDA-graph update needs both). False:
    torch's default Adam with a float learning rate, as rsl_rl, updating eagerly (``cuda_graph`` is then ignored)."""
    tf32: bool = True
    """On CUDA: TF32 matmuls and convolutions (Ampere and later; ~1e-3 relative precision, several times faster) and
    cuDNN autotuning for the fixed minibatch shapes. Process-wide settings."""
    model: ModelConfig = field(default_factory=ModelConfig)
    """Actor and critic networks."""


def bootstrap_timeouts_with_current_value_(batch: TensorDictBase, critic, gamma: float) -> None:
    """rsl_rl's time-out bootstrap, in place on a rollout [N, T]: the reward of every truncated step gains
    ``gamma * V(s_t)`` (``critic`` on the step's own observation) and the step counts as terminated, so GAE takes no
    value of the next observation there."""
    trunc = batch.get(("next", "truncated"))
    value = critic(batch.select(*critic.in_keys)).get("state_value")
    batch.set(("next", "reward"), batch.get(("next", "reward")) + gamma * value * trunc.to(value.dtype))
    batch.set(("next", "terminated"), batch.get(("next", "terminated")) | trunc)


def new_run_dir(cfg: PPOConfig) -> Path:
    """A fresh ``<run_root>/<experiment_name>/<YYYYmmdd-HHMMSS>`` path (suffixed -1, -2... if taken)."""
    base = Path(cfg.run_root) / cfg.experiment_name / time.strftime("%Y%m%d-%H%M%S")
    path, i = base, 0
    while path.exists():
        i += 1
        path = base.with_name(f"{base.name}-{i}")
    return path


def adapt_learning_rate_(lr: torch.Tensor, kl: torch.Tensor, cfg: PPOConfig) -> torch.Tensor:
    """rsl_rl's KL-adaptive rule, in place on the 0-d tensor ``lr`` given a minibatch's mean KL (no host sync): divide
    by 1.5 when KL > 2 desired_kl, multiply by 1.5 when 0 < KL < desired_kl / 2, within [min_lr, max_lr]."""
    down = kl > cfg.desired_kl * 2.0
    up = (kl > 0.0) & (kl < cfg.desired_kl / 2.0)
    new = torch.where(down, (lr / 1.5).clamp(min=cfg.min_lr), torch.where(up, (lr * 1.5).clamp(max=cfg.max_lr), lr))
    return lr.copy_(new)


def adapt_learning_rate(lr: float, kl: float, cfg: PPOConfig) -> float:
    """:func:`adapt_learning_rate_` on Python floats."""
    return float(adapt_learning_rate_(torch.tensor(lr, dtype=torch.float64), torch.tensor(kl, dtype=torch.float64),
                                      cfg))


def grad_clip_groups(model: ActorCritic, per_network: bool) -> list[list[torch.nn.Parameter]]:
    """The parameter lists whose gradients are clipped to one norm each: [actor's, critic's] or [all]."""
    def trainable(module: torch.nn.Module) -> list[torch.nn.Parameter]:
        return [p for p in module.parameters() if p.requires_grad]

    if not per_network:
        return [trainable(model)]
    groups = [trainable(model.policy_net), trainable(model.value_net)]
    if sum(map(len, groups)) != len(trainable(model)):
        raise ValueError("ppo.clip_grad_per_network: the model has parameters outside its policy and value nets")
    return groups


def gaussian_entropy(log_std: torch.Tensor) -> torch.Tensor:
    """Entropy of a diagonal Gaussian with std ``exp(log_std)`` (the same for every state), summed over the action
    dims: ``sum(log_std) + A / 2 * (1 + log 2 pi)``. Shape: () for log_std (A,)."""
    return log_std.sum() + 0.5 * log_std.numel() * (1.0 + math.log(2.0 * math.pi))


def gaussian_kl(old_loc, old_scale, loc, scale) -> torch.Tensor:
    """KL(old || new) of diagonal Gaussians, summed over the action dims, exactly (as torch.distributions and
    rsl_rl 5.x; rsl_rl 1.x's ``log(scale / old_scale + 1e-5)`` adds ~1e-5 per dim, so the KL of an unchanged policy
    reads > 0 and the adaptive rule raised the learning rate 1.5x at every update's first minibatch). Shape: (B,)."""
    var_ratio = (old_scale / scale) ** 2
    t1 = ((old_loc - loc) / scale) ** 2
    return torch.sum(0.5 * (var_ratio + t1 - 1.0 - torch.log(var_ratio)), dim=-1)


class PPOTrainer:
    """Trains an :class:`ActorCritic` on a batched env (batch_size [N]) with clipped PPO.

    Call :meth:`learn` to train up to ``cfg.max_iterations``; :meth:`resume` first to continue a run.
    ``save_config_obj`` (default ``cfg``) is what is written to ``config.yaml``, e.g. a larger config
    that also holds the env's settings.
    """

    def __init__(self, env: EnvBase, cfg: PPOConfig, run_dir: str | os.PathLike | None = None,
                 save_config_obj: Any = None):
        self.env, self.cfg = env, cfg
        self.rank, self.world_size = distributed_info()
        self.device = resolve_device(cfg.device)
        if env.device is not None and torch.device(env.device) != self.device:
            raise ValueError(f"the env runs on {env.device} but cfg.device is {self.device}: use the same device")
        if cfg.timeout_bootstrap not in ("next", "current"):
            raise ValueError(f"ppo.timeout_bootstrap must be 'next' or 'current', got {cfg.timeout_bootstrap!r}")
        torch.manual_seed(cfg.seed)  # same initial networks on every rank
        self.model = ActorCritic.from_env(env, cfg.model).to(self.device)
        if self.world_size > 1:
            for p in self.model.state_dict().values():
                dist.broadcast(p, src=0)
        seed_everything(cfg.seed + self.rank)
        try:
            env.set_seed(cfg.seed + self.rank)
        except NotImplementedError:  # an env without _set_seed keeps its own seeding
            pass
        # the entropy bonus is added here, analytically (the std is state independent): ClipPPOLoss's own entropy
        # check (``entropy.isfinite().all()``) would sync the host every minibatch and rule out the CUDA graph
        self.loss = ClipPPOLoss(
            self.model.actor, self.model.critic, clip_epsilon=cfg.clip_param, entropy_bonus=False,
            critic_coeff=cfg.value_loss_coef, loss_critic_type="l2", normalize_advantage=False,
            clip_value=cfg.use_clipped_value_loss, functional=False)
        # PPOLoss branches on ``if self.clip_value:``, a device tensor: a host sync twice a minibatch that also rules
        # out the CUDA graph. The same threshold as a Python float computes the same.
        if torch.is_tensor(self.loss.clip_value):
            clip_value = float(self.loss.clip_value)
            del self.loss._buffers["clip_value"]
            self.loss.clip_value = clip_value
        self.gae = GAE(gamma=cfg.gamma, lmbda=cfg.lam, value_network=self.model.critic, average_gae=False,
                       auto_reset_env=cfg.auto_reset_env, device=self.device)
        if self.device.type == "cuda" and cfg.tf32:
            torch.backends.cuda.matmul.allow_tf32 = True
            torch.backends.cudnn.allow_tf32 = True
            torch.backends.cudnn.benchmark = True
        self.learning_rate = cfg.learning_rate
        """Current learning rate (a copy of ``_lr`` as of the last update)."""
        self._lr = torch.tensor(cfg.learning_rate, dtype=torch.float32, device=self.device)
        """The optimizer's learning rate, on the device: the KL-adaptive rule updates it without host syncs."""
        # CUDA: fused Adam reads the tensor learning rate on the device; the CPU takes it as a float (a tensor lr
        # makes CPU Adam many times slower)
        self._lr_on_device = self.device.type == "cuda" and cfg.fused_adam
        self._graphed = self._lr_on_device and cfg.cuda_graph and self.world_size == 1
        """Whether updates replay a CUDA graph (until the warm-up of a capture finds a host sync)."""
        self._graph: UpdateGraph | None = None
        lr = self._lr if self._lr_on_device else cfg.learning_rate
        self.optimizer = torch.optim.Adam(self.model.parameters(), lr=lr, fused=self._lr_on_device,
                                          capturable=self._graphed)
        self.iteration = 0
        """Completed iterations."""
        self.total_env_steps = 0
        """Env steps over all ranks so far."""
        self._td: TensorDictBase | None = None  # observation the next rollout starts from
        n = env.batch_size.numel()
        self._ep_return = torch.zeros(n, device=self.device)
        self._ep_length = torch.zeros(n, device=self.device)
        self.run_dir = Path(run_dir) if run_dir is not None else new_run_dir(cfg)
        self.metrics: MetricsLog | None = None
        self.step_callback: Callable[[EnvBase], None] | None = None
        """Called with the env after every rollout step (rank 0), e.g. to stream frames to the viewer."""
        if cfg.init_from:
            self.init_from(cfg.init_from)
        if self.rank == 0:
            (self.run_dir / "checkpoints").mkdir(parents=True, exist_ok=True)
            save_config(save_config_obj if save_config_obj is not None else cfg, self.run_dir / "config.yaml")
            self.metrics = MetricsLog(self.run_dir, tensorboard=cfg.tensorboard)

    # --- rollout -----------------------------------------------------------------------------

    @torch.no_grad()
    def collect(self) -> tuple[TensorDictBase, dict[str, float]]:
        """A rollout of shape [N, num_steps_per_env] and its episode statistics (summed over ranks)."""
        if self._td is None:
            self._td = self.env.reset()
        td = self._td
        steps = []
        # [return sum, length sum, episodes] of finished episodes, then the reward sum; no host sync per step
        sums = torch.zeros(4, device=self.device)
        self.model.eval()
        with set_exploration_type(ExplorationType.RANDOM):
            for _ in range(self.cfg.num_steps_per_env):
                td = self.model.actor(td)
                out, td = self.env.step_and_maybe_reset(td)
                reward = out.get(("next", "reward")).reshape(-1)
                done = out.get(("next", "done")).reshape(-1).to(reward.dtype)
                self._ep_return += reward
                self._ep_length += 1
                sums += torch.stack([(self._ep_return * done).sum(), (self._ep_length * done).sum(), done.sum(),
                                     reward.sum()])
                self._ep_return *= 1 - done
                self._ep_length *= 1 - done
                steps.append(out)
                if self.step_callback is not None and self.rank == 0:
                    self.step_callback(self.env)
        self._td = td
        batch = torch.stack(steps, dim=1)  # [N, T], time last as GAE expects
        sums = torch.cat([sums, torch.tensor([float(batch.numel())], device=self.device)])
        if self.world_size > 1:
            dist.all_reduce(sums)
        ret_sum, len_sum, count, rew_sum, steps_n = sums.tolist()
        stats = {"mean_return": ret_sum / count if count else float("nan"),
                 "mean_episode_length": len_sum / count if count else float("nan"),
                 "episodes": int(count), "mean_step_reward": rew_sum / steps_n}
        self.total_env_steps += int(steps_n)
        return batch, stats

    # --- update ------------------------------------------------------------------------------

    def update(self, batch: TensorDictBase) -> dict[str, float]:
        """GAE, epochs of minibatch PPO steps, then the normalizer update; returns mean loss statistics.

        As in rsl_rl, the observation normalizers take in the rollout only after the minibatch steps: the steps see
        the observations normalized as the rollout's actions were drawn, so the ratios and the KL that sets the
        learning rate measure the change of the networks alone (updated first, a normalizer shift would count as
        policy change and, with few robots, drive the adaptive learning rate to its floor)."""
        cfg = self.cfg
        self.model.train()
        with torch.no_grad():
            if cfg.timeout_bootstrap == "current":
                bootstrap_timeouts_with_current_value_(batch, self.model.critic, cfg.gamma)
            self.gae(batch)
            if cfg.normalize_advantage:
                adv = batch.get("advantage")
                batch.set("advantage", (adv - adv.mean()) / (adv.std() + 1e-8))
        # the advantages are in: the minibatches need no "next" entries (half the data, copied every minibatch)
        flat = batch.exclude("next").reshape(-1)
        perms = torch.stack([torch.randperm(flat.shape[0], device=self.device)
                             for _ in range(cfg.num_learning_epochs if cfg.shuffle_each_epoch else 1)])
        perms = perms.expand(cfg.num_learning_epochs, -1)
        if self._graphed:
            if self._graph is None or not self._graph.fits(flat):
                try:
                    self._graph = UpdateGraph(self, flat, perms)
                except GraphUnsafe as err:  # found before capturing: eager from now on
                    self._graphed, self._graph = False, None
                    if self.rank == 0:
                        print(f"[ppo] the update cannot replay from a CUDA graph, updating eagerly: {err}",
                              file=sys.stderr, flush=True)
            if self._graph is not None:
                sums = self._graph.replay(flat, perms)
        if not self._graphed:
            sums = self._epochs(flat, perms)
        self.model.update_normalizers(batch)
        # one host sync for every statistic of the update
        n_updates = cfg.num_learning_epochs * cfg.num_mini_batches
        values = torch.cat([sums, self._lr.to(sums.dtype).reshape(1),
                            self.model.action_std.detach().mean().reshape(1)]).tolist()
        stats = {k: v / n_updates for k, v in zip(self.STAT_KEYS, values)}
        self.learning_rate = stats["learning_rate"] = values[-2]
        stats["action_std"] = values[-1]
        return stats

    STAT_KEYS = ("loss_objective", "loss_critic", "loss_entropy", "entropy", "clip_fraction", "explained_variance",
                 "kl")
    """The update statistics, averaged over its minibatch steps."""

    def _epochs(self, flat: TensorDictBase, perms: torch.Tensor) -> torch.Tensor:
        """The minibatch steps of one update: for every row of ``perms`` (a permutation of the samples of ``flat``),
        ``num_mini_batches`` steps. Returns the sums of ``STAT_KEYS`` over the steps, on the device (no host sync,
        so it can be captured in a CUDA graph)."""
        cfg = self.cfg
        mb_size = flat.shape[0] // cfg.num_mini_batches
        groups = grad_clip_groups(self.model, cfg.clip_grad_per_network)
        params = [p for group in groups for p in group]  # every trainable parameter, once
        sums = torch.zeros(len(self.STAT_KEYS), device=self.device)
        for perm in perms:
            for i in range(cfg.num_mini_batches):
                mb = flat[perm[i * mb_size:(i + 1) * mb_size]]
                out = self.loss(mb)
                # as rsl_rl: the KL of this minibatch's forward pass sets the learning rate of this step
                kl = torch.as_tensor(self._kl(mb), dtype=torch.float32, device=self.device)
                if cfg.schedule == "adaptive":
                    adapt_learning_rate_(self._lr, kl, cfg)
                    if not self._lr_on_device:
                        self._set_optimizer_lr()
                entropy = gaussian_entropy(self.model.policy_net.log_std)
                loss_entropy = -cfg.entropy_coef * entropy
                loss = out["loss_objective"] + out["loss_critic"] + loss_entropy
                self.optimizer.zero_grad(set_to_none=False)
                loss.backward()
                if self.world_size > 1:
                    all_reduce_grads(params, self.world_size)
                for group in groups:
                    torch.nn.utils.clip_grad_norm_(group, cfg.max_grad_norm)
                self.optimizer.step()
                stats = {"loss_entropy": loss_entropy, "entropy": entropy, "kl": kl}
                sums += torch.stack([(stats[k] if k in stats else out[k]).detach().mean().float()
                                     for k in self.STAT_KEYS])
        return sums

    def _set_learning_rate(self, lr: float) -> None:
        """Set the learning rate everywhere it lives: ``learning_rate``, the device tensor ``_lr``, the optimizer."""
        self.learning_rate = float(lr)
        self._lr.fill_(self.learning_rate)
        self._set_optimizer_lr()

    def _set_optimizer_lr(self) -> None:
        """Point the optimizer at ``_lr`` (the tensor itself on CUDA, its value on the CPU)."""
        for group in self.optimizer.param_groups:
            group["lr"] = self._lr if self._lr_on_device else float(self._lr)
            group["capturable"] = self._graphed  # a loaded state dict brings its own flag

    @torch.no_grad()
    def _kl(self, mb: TensorDictBase) -> torch.Tensor:
        """Mean KL between the rollout policy and the current one on a minibatch (read off the loss's forward
        pass of it), averaged over ranks."""
        loc, scale = self.model.policy_net.last
        kl = gaussian_kl(mb.get("loc"), mb.get("scale"), loc, scale).mean()
        if self.world_size > 1:
            dist.all_reduce(kl)
            kl = kl / self.world_size
        return kl

    # --- loop --------------------------------------------------------------------------------

    def learn(self, time_budget_s: float | None = None) -> None:
        """Train until ``cfg.max_iterations`` iterations are done, logging each and saving checkpoints.

        With ``time_budget_s`` it stops early, after the last iteration that fits in the budget, and saves a
        checkpoint there (a segment of a longer run: ``resume`` continues it).
        """
        start = time.perf_counter()
        first = self.iteration
        warm = None  # end of the first iteration, which also compiles kernels and captures graphs
        while self.iteration < self.cfg.max_iterations:
            if time_budget_s is not None and self.iteration > first:
                warm = warm or time.perf_counter()
                done_warm = self.iteration - first - 1
                per_iter = (time.perf_counter() - warm) / done_warm if done_warm else 0.0
                if time.perf_counter() - start + per_iter > time_budget_s:
                    if self.iteration % self.cfg.save_interval != 0:
                        self.save()
                    if self.rank == 0:
                        print(f"time budget of {time_budget_s:.0f} s reached at iteration {self.iteration}; "
                              f"resume from {self.run_dir / 'checkpoints' / 'latest.pt'}", flush=True)
                    return
            t0 = time.perf_counter()
            batch, ep_stats = self.collect()
            t1 = time.perf_counter()
            stats = self.update(batch)
            t2 = time.perf_counter()
            self.iteration += 1
            done_iters = self.iteration - first
            eta = (t2 - start) / done_iters * (self.cfg.max_iterations - self.iteration)
            row = {"iteration": self.iteration, "env_steps": self.total_env_steps,
                   "steps_per_s": batch.numel() * self.world_size / max(t2 - t0, 1e-9),
                   "collection_s": t1 - t0, "learn_s": t2 - t1, **ep_stats, **stats,
                   **flatten_scalars(getattr(self.env, "extras", None) or {}, "env/"),
                   "elapsed_s": t2 - start, "eta_s": eta}
            if self.metrics is not None:
                self.metrics.write(row)
                if self.iteration % self.cfg.log_interval == 0 or self.iteration == self.cfg.max_iterations:
                    print(format_row(row, self.cfg.max_iterations), flush=True)
            if self.iteration % self.cfg.save_interval == 0 or self.iteration == self.cfg.max_iterations:
                self.save()

    # --- checkpoints -------------------------------------------------------------------------

    def state_dict(self) -> dict:
        """Everything needed to continue exactly, as tensors and primitive containers (one entry per rank)."""
        # the observation the next rollout starts from only helps an env that can restore its own state (an
        # ``exact_resume`` env); for the others (Newton worlds restart their episodes) it would only add ~11 MB
        carry = self._td is not None and getattr(self.env, "exact_resume", False)
        own = {"rng": rng_state(),
               "env": env_state(self.env),
               "carry": self._td.cpu().to_dict() if carry else None,
               "episode_return": self._ep_return.cpu(), "episode_length": self._ep_length.cpu()}
        ranks = [own]
        if self.world_size > 1:
            ranks = [None] * self.world_size
            dist.all_gather_object(ranks, own)
        return {"iteration": self.iteration, "total_env_steps": self.total_env_steps,
                "learning_rate": self.learning_rate, "model": self.model.state_dict(),
                "optimizer": self.optimizer.state_dict(), "config": to_dict(self.cfg), "ranks": ranks}

    def save(self, path: str | os.PathLike | None = None) -> Path | None:
        """Write ``checkpoints/model_<it>.pt`` and ``latest.pt`` atomically (rank 0); returns the path."""
        state = self.state_dict()  # every rank takes part in the gather
        if self.rank != 0:
            return None
        path = Path(path) if path is not None else self.run_dir / "checkpoints" / f"model_{self.iteration}.pt"
        atomic_torch_save(state, path)
        if path.parent == self.run_dir / "checkpoints":
            atomic_torch_save(state, path.parent / "latest.pt")
            # the networks alone (no optimizer, RNG or env state): small enough to ship and to play
            atomic_torch_save(policy_of(state, curriculum_state(self.env)), path.parent / "policy.pt")
        return path

    def init_from(self, path: str | os.PathLike) -> None:
        """Networks and iteration / env-step counts of a checkpoint (see ``PPOConfig.init_from``)."""
        path = Path(path).expanduser()
        if not path.is_file():
            raise FileNotFoundError(f"ppo.init_from: no checkpoint at {path}")
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
        try:
            self.model.load_state_dict(ckpt["model"])
        except RuntimeError as err:
            raise ValueError(f"ppo.init_from: {path} holds networks of another shape ({err})") from None
        if self.cfg.init_std is not None:
            if not self.cfg.init_std > 0.0:
                raise ValueError(f"ppo.init_std must be positive, got {self.cfg.init_std!r}")
            self.model.set_action_std(self.cfg.init_std)
        self.iteration, self.total_env_steps = int(ckpt["iteration"]), int(ckpt["total_env_steps"])
        if self.cfg.schedule == "adaptive":  # warm start: see PPOConfig.init_from
            self._set_learning_rate(self.cfg.min_lr)
        self._graph = None
        curriculum = saved_curriculum(ckpt) if self.cfg.init_curriculum else None
        load = getattr(self.env, "load_curriculum_state", None)
        if curriculum is not None and callable(load):
            try:  # a policy of another terrain (a specialist started from the walking one) leaves the rows alone
                load(curriculum)
                note = f"curriculum rows from {path.name} (mean row {mean_row(curriculum):.2f})"
            except ValueError as err:
                note = f"the env's own first curriculum rows ({err})"
            if self.rank == 0:
                print(f"init_from: {note}", file=sys.stderr)

    def resume(self, path: str | os.PathLike) -> None:
        """Load a checkpoint; :meth:`learn` then continues as if never interrupted (given the same env)."""
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
        self.model.load_state_dict(ckpt["model"])
        self.optimizer.load_state_dict(ckpt["optimizer"])
        self.iteration, self.total_env_steps = int(ckpt["iteration"]), int(ckpt["total_env_steps"])
        self._set_learning_rate(ckpt["learning_rate"])  # loading replaced the groups' lr with the saved one
        self._graph = None  # the optimizer's state tensors are new: capture again
        ranks = ckpt["ranks"]
        if len(ranks) != self.world_size and self.rank == 0:
            print(f"resume: checkpoint has {len(ranks)} ranks, running {self.world_size}; "
                  "ranks beyond its count start fresh episodes", file=sys.stderr)
        own = ranks[self.rank] if self.rank < len(ranks) else None
        if own is None:
            seed_everything(self.cfg.seed + self.rank + 7919 * self.iteration)
            self._td = None
            return
        set_rng_state(own["rng"])
        if own["env"] is not None and hasattr(self.env, "load_state_dict"):
            self.env.load_state_dict(own["env"])
        if own["carry"] is not None and getattr(self.env, "exact_resume", False):
            n = self.env.batch_size
            self._td = TensorDict(own["carry"], batch_size=n).to(self.env.device)
            self._ep_return = own["episode_return"].to(self.device)
            self._ep_length = own["episode_length"].to(self.device)
        else:
            self._td = None
        if self.metrics is not None:
            self.metrics.truncate(self.iteration)


def load_policy(path: str | os.PathLike, env: EnvBase, device: str | torch.device = "cpu") -> ActorCritic:
    """The actor-critic of a checkpoint, built from its saved config for ``env``'s specs, in eval mode."""
    ckpt = torch.load(path, map_location=device, weights_only=True)
    cfg = from_dict(PPOConfig, ckpt["config"])
    model = ActorCritic.from_env(env, cfg.model).to(device)
    model.load_state_dict(ckpt["model"])
    return model.eval()
