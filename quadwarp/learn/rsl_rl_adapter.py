"""rsl_rl's ``VecEnv`` over a batched TorchRL env (``LocomotionEnv`` or ``ToyLocomotionEnv``), to train the same
env with rsl_rl's ``OnPolicyRunner`` (rsl-rl-lib >= 3, TensorDict observations with ``obs_groups``).

Mapping (rsl_rl 5.5.1, ``rsl_rl/env/vec_env.py``):

* observations: a ``TensorDict`` of groups, batch [N]: ``"policy"`` (N, 45) and ``"critic"`` (N, 48) as the env
  has them; the runner config's ``obs_groups`` picks ``{"actor": ["policy"], "critic": ["critic"]}``. With
  ``flatten_map`` a ``"map"`` group (N, layers*H*W) is added as well (rsl_rl's ``MLPModel`` only takes 1D
  groups); the default comparison leaves the map out on both sides (``ppo.model.use_map=false`` for ours).
* ``step(actions)`` -> ``(obs, rewards (N,), dones (N,), extras)``: ``dones`` is the env's ``done``
  (terminated | truncated), ``extras["time_outs"]`` its ``truncated`` (rsl_rl bootstraps those with
  ``gamma * V(s)``), ``extras["log"]`` (with ``log_extras``) the env's scalar ``extras`` as ``"/env/<key>"``.
* auto-reset: rsl_rl expects done envs to come back reset; ``step`` uses ``env.step_and_maybe_reset`` and
  returns the observations of the new episodes for those envs.

The env always runs outside ``torch.inference_mode`` (rsl_rl rolls out inside it): env state tensors created
there would be inference tensors that the env could not update in place later (and Warp / CUDA-graph buffers
must stay ordinary tensors). Gradients stay off via ``torch.no_grad``.

The adapter also keeps the same per-episode bookkeeping as ``PPOTrainer.collect`` (return and length summed
over the episodes that end, per step reward), so both learners' curves are computed identically:
:meth:`pop_stats` returns them for the steps since its last call.
"""

from __future__ import annotations

import torch
from tensordict import TensorDict, TensorDictBase
from torchrl.envs import EnvBase

from .metrics import flatten_scalars

try:  # rsl_rl is optional: the adapter also works (duck-typed) without it
    from rsl_rl.env import VecEnv as _VecEnvBase
except ImportError:  # pragma: no cover - exercised only without rsl-rl-lib
    _VecEnvBase = object


class RslRlVecEnv(_VecEnvBase):
    """rsl_rl ``VecEnv`` view of a TorchRL ``EnvBase`` with batch size [N] and done / truncated keys."""

    def __init__(self, env: EnvBase, policy_key: str = "policy", critic_key: str = "critic",
                 map_key: str = "map", flatten_map: bool = False, log_extras: bool = False):
        self.env, self.log_extras = env, log_extras
        self.policy_key, self.critic_key, self.map_key, self.flatten_map = policy_key, critic_key, map_key, flatten_map
        self.num_envs = int(env.batch_size.numel())
        self.num_actions = int(env.action_spec.shape[-1])
        self.device = env.device
        self.cfg = getattr(env, "cfg", {}) or {}
        self.max_episode_length = int(getattr(env, "max_episode_length", getattr(env, "max_steps", 1000)))
        self._td: TensorDictBase | None = None  # observation of the current step (after auto-reset)
        n, dev = self.num_envs, self.device
        self._ep_return = torch.zeros(n, device=dev)
        self._ep_length = torch.zeros(n, device=dev)
        self._sums = torch.zeros(5, device=dev)  # return sum, length sum, episodes, reward sum, steps
        self._n = torch.tensor(float(n), device=dev)

    # --- rsl_rl VecEnv ----------------------------------------------------------------------

    @property
    def episode_length_buf(self) -> torch.Tensor:
        """Steps of each env's current episode (the env's own counter). Shape: (N,)."""
        for name in ("episode_length", "t"):
            buf = getattr(self.env, name, None)
            if isinstance(buf, torch.Tensor):
                return buf
        return self._ep_length.long()

    @episode_length_buf.setter
    def episode_length_buf(self, value: torch.Tensor) -> None:
        # rsl_rl writes it only for init_at_random_ep_len, which the comparison does not use (ours has no such option)
        for name in ("episode_length", "t"):
            buf = getattr(self.env, name, None)
            if isinstance(buf, torch.Tensor):
                buf.copy_(value.to(buf.dtype))
                return

    def get_observations(self) -> TensorDict:
        """Observation groups of the current step (resets the env on the first call)."""
        if self._td is None:
            with torch.inference_mode(False), torch.no_grad():
                self._td = self.env.reset()
        return self._groups(self._td)

    def step(self, actions: torch.Tensor) -> tuple[TensorDict, torch.Tensor, torch.Tensor, dict]:
        """One env step; done envs come back reset. Returns (obs, rewards (N,), dones (N,), extras)."""
        if self._td is None:
            self.get_observations()
        with torch.inference_mode(False), torch.no_grad():
            td = self._td.clone(recurse=False)
            td.set("action", actions.to(self.device).clone().reshape(self.num_envs, self.num_actions))
            out, self._td = self.env.step_and_maybe_reset(td)
            nxt = out.get("next")
            rewards = nxt.get("reward").reshape(-1).float().clone()
            dones = nxt.get("done").reshape(-1).clone()
            truncated = nxt.get("truncated", None)
            time_outs = (truncated.reshape(-1) & dones) if truncated is not None else torch.zeros_like(dones)
            d = dones.float()
            self._ep_return += rewards
            self._ep_length += 1
            self._sums += torch.stack([(self._ep_return * d).sum(), (self._ep_length * d).sum(), d.sum(),
                                       rewards.sum(), self._n])
            self._ep_return *= 1 - d
            self._ep_length *= 1 - d
            extras = {"time_outs": time_outs.clone()}
            if self.log_extras:  # only rsl_rl's logger (log_dir set) reads it; off by default: no per-step syncs
                # the env's scalar extras keyed "/env/<key>" as rsl_rl's "log" expects
                extras["log"] = flatten_scalars(getattr(self.env, "extras", None) or {}, "/env/")
            obs = self._groups(self._td)
        return obs, rewards, dones.long(), extras

    # --- helpers ----------------------------------------------------------------------------

    def _groups(self, td: TensorDictBase) -> TensorDict:
        groups = {"policy": td.get(self.policy_key).clone(), "critic": td.get(self.critic_key).clone()}
        if self.flatten_map and self.map_key in td.keys():
            groups["map"] = td.get(self.map_key).reshape(self.num_envs, -1).clone()
        return TensorDict(groups, batch_size=[self.num_envs], device=self.device)

    def pop_stats(self) -> dict[str, float]:
        """Episode statistics of the steps since the last call, as ``PPOTrainer.collect`` computes them:
        mean_return / mean_episode_length over the episodes that ended, episodes, mean_step_reward, env_steps."""
        ret_sum, len_sum, count, rew_sum, steps = self._sums.tolist()
        self._sums.zero_()
        return {"mean_return": ret_sum / count if count else float("nan"),
                "mean_episode_length": len_sum / count if count else float("nan"),
                "episodes": int(count), "mean_step_reward": rew_sum / steps if steps else float("nan"),
                "env_steps": int(steps)}

    def close(self) -> None:
        close = getattr(self.env, "close", None)
        if callable(close):
            close()
