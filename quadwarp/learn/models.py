"""Asymmetric actor-critic: a Gaussian policy on ("policy", "map") and a value function on ("critic", "map").

As in the paper (III-A), the multi-layer elevation map is compressed by a CNN and the features are
concatenated with the (normalized) vector observation before an ELU MLP. The policy is rsl_rl's:
a diagonal Normal whose mean comes from the MLP and whose std is one learnable, state-independent
parameter per action dimension.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import torch
from tensordict.nn import TensorDictModule
from torch import nn
from torchrl.modules import ProbabilisticActor, ValueOperator
from torchrl.modules.distributions import IndependentNormal

from .normalizer import RunningNormalizer

ACTIVATIONS = {"elu": nn.ELU, "relu": nn.ReLU, "tanh": nn.Tanh, "leaky_relu": nn.LeakyReLU}


@dataclass
class ModelConfig:
    """Network architecture and the observation keys the networks read."""

    actor_hidden_dims: list[int] = field(default_factory=lambda: [512, 256, 128])
    """Hidden layer widths of the policy MLP."""
    critic_hidden_dims: list[int] = field(default_factory=lambda: [512, 256, 128])
    """Hidden layer widths of the value MLP."""
    activation: Literal["elu", "relu", "tanh", "leaky_relu"] = "elu"
    """Activation of the MLPs and the map CNN."""
    init_noise_std: float = 1.0
    """Initial action std of the Gaussian policy (the same for every action dimension)."""
    policy_key: str = "policy"
    """Observation key of the actor's vector input, e.g. the 45-dim proprioception."""
    critic_key: str = "critic"
    """Observation key of the critic's (privileged) vector input."""
    map_key: str = "map"
    """Observation key of the elevation map, shape (N, layers, H, W); skipped if the env has no such key."""
    use_map: bool = True
    """Encode the map when the env provides it; False ignores it even if present."""
    map_channels: list[int] = field(default_factory=lambda: [16, 32, 32])
    """Output channels of the CNN's 3x3 conv layers; every layer after the first has stride 2."""
    map_features: int = 64
    """Size of the map feature vector concatenated with the vector observation."""
    map_clip_m: float = 1.5
    """Map heights (relative to the base, m) are clipped to [-map_clip_m, map_clip_m] and divided by it."""
    map_bf16: bool = False
    """Run the map CNN under bf16 autocast (its features are returned in fp32; the MLPs, the action distribution
    and the losses stay fp32): cheaper convolutions in the PPO update, at bf16 precision for the map features."""
    normalize_obs: bool = True
    """Normalize the vector observations with running mean / std (updated by the trainer)."""
    obs_clip: float = 5.0
    """Normalized vector observations are clamped to [-obs_clip, obs_clip]; 0: no clamp (as rsl_rl; the rsl_rl
    comparison's setting, experiments/results/compare_rsl_rl_toy_cpu_4096/)."""
    obs_norm_eps_on: Literal["variance", "std"] = "variance"
    """Where the normalizer's eps (1e-2) goes: ``sqrt(var + eps)`` ("variance") or ``std + eps`` ("std", as
    rsl_rl). With "variance" an input of std 0.05 is divided by 0.11, with "std" by 0.06."""


def mlp(in_dim: int, hidden: list[int], out_dim: int, activation: str) -> nn.Sequential:
    """Linear layers with ``activation`` between them (none after the last)."""
    layers: list[nn.Module] = []
    for width in hidden:
        layers += [nn.Linear(in_dim, width), ACTIVATIONS[activation]()]
        in_dim = width
    layers.append(nn.Linear(in_dim, out_dim))
    return nn.Sequential(*layers)


class MapEncoder(nn.Module):
    """CNN from an elevation map (N, layers, H, W) of base-relative heights in m to features (N, out_dim)."""

    def __init__(self, map_shape: tuple[int, int, int], channels: list[int], out_dim: int,
                 clip_m: float = 1.5, activation: str = "elu", bf16: bool = False):
        super().__init__()
        self.clip_m, self.bf16 = clip_m, bf16
        layers: list[nn.Module] = []
        in_ch = map_shape[0]
        for i, ch in enumerate(channels):
            layers += [nn.Conv2d(in_ch, ch, 3, stride=1 if i == 0 else 2, padding=1), ACTIVATIONS[activation]()]
            in_ch = ch
        layers.append(nn.Flatten())
        self.conv = nn.Sequential(*layers)
        with torch.no_grad():
            flat = self.conv(torch.zeros(1, *map_shape)).shape[-1]
        self.head = nn.Sequential(nn.Linear(flat, out_dim), ACTIVATIONS[activation]())

    def forward(self, heights: torch.Tensor) -> torch.Tensor:
        """Map features. Shape: (N, out_dim) from heights (N, layers, H, W)."""
        batch = heights.shape[:-3]
        x = heights.reshape(-1, *heights.shape[-3:])
        x = x.clamp(-self.clip_m, self.clip_m) / self.clip_m
        with torch.autocast(x.device.type, dtype=torch.bfloat16, enabled=self.bf16):
            y = self.head(self.conv(x))
        return y.float().reshape(*batch, -1)


class ObsEncoder(nn.Module):
    """Normalized vector observation concatenated with the map features: (N, obs_dim [+ map_features])."""

    def __init__(self, obs_dim: int, map_shape: tuple[int, int, int] | None, cfg: ModelConfig):
        super().__init__()
        self.normalizer = (RunningNormalizer(obs_dim, clip=cfg.obs_clip, eps_on=cfg.obs_norm_eps_on)
                           if cfg.normalize_obs else None)
        self.map_encoder = (MapEncoder(map_shape, cfg.map_channels, cfg.map_features, cfg.map_clip_m, cfg.activation,
                                       cfg.map_bf16) if map_shape is not None else None)
        self.out_dim = obs_dim + (cfg.map_features if map_shape is not None else 0)

    def forward(self, obs: torch.Tensor, heights: torch.Tensor | None = None) -> torch.Tensor:
        x = self.normalizer(obs) if self.normalizer is not None else obs
        if self.map_encoder is None:
            return x
        return torch.cat([x, self.map_encoder(heights)], dim=-1)


class GaussianPolicyNet(nn.Module):
    """Mean (N, A) and std (N, A) of the action distribution; the std is state independent."""

    def __init__(self, obs_dim: int, map_shape: tuple[int, int, int] | None, action_dim: int, cfg: ModelConfig):
        super().__init__()
        self.encoder = ObsEncoder(obs_dim, map_shape, cfg)
        self.mlp = mlp(self.encoder.out_dim, cfg.actor_hidden_dims, action_dim, cfg.activation)
        self.log_std = nn.Parameter(torch.full((action_dim,), math.log(cfg.init_noise_std)))
        """Log of the action std. Shape: (A,)."""
        self.last: tuple[torch.Tensor, torch.Tensor] | None = None
        """(loc, scale) of the latest forward pass, detached."""

    def forward(self, obs: torch.Tensor, heights: torch.Tensor | None = None) -> tuple[torch.Tensor, torch.Tensor]:
        loc = self.mlp(self.encoder(obs, heights))
        scale = self.log_std.exp().expand_as(loc)
        self.last = (loc.detach(), scale.detach())  # the PPO update reads the KL off the loss's own forward
        return loc, scale


class ValueNet(nn.Module):
    """State value (N, 1) from the critic observation and the map."""

    def __init__(self, obs_dim: int, map_shape: tuple[int, int, int] | None, cfg: ModelConfig):
        super().__init__()
        self.encoder = ObsEncoder(obs_dim, map_shape, cfg)
        self.mlp = mlp(self.encoder.out_dim, cfg.critic_hidden_dims, 1, cfg.activation)

    def forward(self, obs: torch.Tensor, heights: torch.Tensor | None = None) -> torch.Tensor:
        return self.mlp(self.encoder(obs, heights))


class ActorCritic(nn.Module):
    """The policy as a TorchRL ``ProbabilisticActor`` (``actor``) and the value as a ``ValueOperator`` (``critic``).

    ``actor`` reads (policy_key[, map_key]) and writes "loc", "scale", "action" and its log-prob;
    ``critic`` reads (critic_key[, map_key]) and writes "state_value". Both networks own their
    observation normalizer, so ``state_dict()`` is everything needed to act.
    """

    def __init__(self, obs_shapes: dict[str, tuple[int, ...]], action_dim: int, cfg: ModelConfig | None = None,
                 action_spec=None):
        super().__init__()
        cfg = cfg or ModelConfig()
        self.cfg = cfg
        map_shape = tuple(obs_shapes[cfg.map_key]) if cfg.use_map and cfg.map_key in obs_shapes else None
        for key in (cfg.policy_key, cfg.critic_key):
            if key not in obs_shapes:
                raise KeyError(f"observation key {key!r} not in the env's observations: {sorted(obs_shapes)}")
        extra = [cfg.map_key] if map_shape is not None else []
        self.uses_map = map_shape is not None
        policy_net = GaussianPolicyNet(obs_shapes[cfg.policy_key][-1], map_shape, action_dim, cfg)
        gaussian = TensorDictModule(policy_net, in_keys=[cfg.policy_key, *extra], out_keys=["loc", "scale"])
        # only these two are registered, so state_dict() names every tensor once
        self.actor = ProbabilisticActor(gaussian, in_keys=["loc", "scale"], distribution_class=IndependentNormal,
                                        spec=action_spec, return_log_prob=True, safe=False)
        self.critic = ValueOperator(ValueNet(obs_shapes[cfg.critic_key][-1], map_shape, cfg),
                                    in_keys=[cfg.critic_key, *extra])

    @property
    def gaussian(self) -> TensorDictModule:
        """The policy's distribution parameters: reads the observations, writes "loc" and "scale"."""
        return self.actor.module[0]

    @property
    def policy_net(self) -> GaussianPolicyNet:
        """The plain ``nn.Module`` behind the actor: (obs, map) -> (loc, scale)."""
        return self.gaussian.module

    @property
    def value_net(self) -> ValueNet:
        """The plain ``nn.Module`` behind the critic: (obs, map) -> value."""
        return self.critic.module

    @classmethod
    def from_env(cls, env, cfg: ModelConfig | None = None) -> "ActorCritic":
        """Networks sized from a batched env's observation and action specs (batch dims dropped)."""
        nb = len(env.batch_size)
        shapes = {key: tuple(spec.shape[nb:]) for key, spec in env.observation_spec.items()}
        action_spec = env.action_spec
        return cls(shapes, int(action_spec.shape[-1]), cfg, action_spec=action_spec)

    @property
    def in_keys(self) -> list[str]:
        """Every observation key the actor or critic reads."""
        keys = [self.cfg.policy_key, self.cfg.critic_key] + ([self.cfg.map_key] if self.uses_map else [])
        return list(dict.fromkeys(keys))

    @torch.no_grad()
    def update_normalizers(self, td) -> None:
        """Merge the observations of a (rollout) tensordict into both normalizers."""
        for net, key in ((self.policy_net, self.cfg.policy_key), (self.value_net, self.cfg.critic_key)):
            if net.encoder.normalizer is not None:
                net.encoder.normalizer.update(td.get(key))

    @property
    def action_std(self) -> torch.Tensor:
        """Current action std. Shape: (A,)."""
        return self.policy_net.log_std.exp()

    @torch.no_grad()
    def set_action_std(self, std: float) -> None:
        """Set the action std of every dimension to ``std`` (> 0): a new run's start (``ppo.init_std``), or an
        evaluation under a chosen noise (``eval skills --action-std``)."""
        self.policy_net.log_std.fill_(math.log(std))
