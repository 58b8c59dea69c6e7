"""What a checkpoint needs beyond the networks: RNG states, the env's own state, atomic saving."""

from __future__ import annotations

import random
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torchrl.envs import EnvBase

POLICY_KEYS = ("iteration", "total_env_steps", "model", "config")
"""What ``policy.pt`` holds: the networks (with their normalizers), their counts and config; no optimizer or RNG.
Beside them, where the env has a curriculum, ``"curriculum"`` (:func:`saved_curriculum`)."""


def policy_of(state: dict, curriculum: dict | None = None) -> dict:
    """The ``policy.pt`` part of a full checkpoint's ``state`` (:data:`POLICY_KEYS`), with ``curriculum`` beside it
    when given."""
    missing = [k for k in POLICY_KEYS if k not in state]
    if missing:
        raise ValueError(f"not a checkpoint of the trainer (no {' / '.join(missing)})")
    policy = {k: state[k] for k in POLICY_KEYS}
    if curriculum is not None:
        policy["curriculum"] = curriculum
    return policy


def checkpoint_iteration(path: str | Path) -> int | None:
    """The training iteration a checkpoint (``policy.pt``, ``latest.pt``, ``model_<it>.pt``) was saved at, for a
    report to name what it evaluated; None where it records none."""
    it = torch.load(path, map_location="cpu", weights_only=True).get("iteration")
    return None if it is None else int(it)


def seed_everything(seed: int) -> None:
    """Seed Python's, NumPy's and torch's generators."""
    random.seed(seed)
    np.random.seed(seed % 2 ** 32)
    torch.manual_seed(seed)


def rng_state() -> dict:
    """Python, NumPy, torch (and CUDA) RNG states as tensors and primitives."""
    np_state = np.random.get_state()
    py_version, py_state, py_gauss = random.getstate()
    state = {"torch": torch.get_rng_state(),
             "numpy": {"keys": torch.from_numpy(np_state[1].astype(np.int64)), "pos": int(np_state[2]),
                       "has_gauss": int(np_state[3]), "cached_gaussian": float(np_state[4])},
             "python": {"version": py_version, "state": list(py_state), "gauss": py_gauss},
             "cuda": torch.cuda.get_rng_state_all() if torch.cuda.is_available() and torch.cuda.is_initialized()
             else []}
    return state


def set_rng_state(state: dict) -> None:
    """Restore what :func:`rng_state` saved."""
    torch.set_rng_state(state["torch"].cpu())
    n = state["numpy"]
    np.random.set_state(("MT19937", n["keys"].numpy().astype(np.uint32), n["pos"], n["has_gauss"],
                         n["cached_gaussian"]))
    p = state["python"]
    random.setstate((p["version"], tuple(p["state"]), p["gauss"]))
    if state["cuda"] and torch.cuda.is_available():
        torch.cuda.set_rng_state_all([s.cpu() for s in state["cuda"]])


def env_state(env: EnvBase) -> Any:
    """``env.state_dict()`` when the env defines its own (nn.Module's default is not the env's state)."""
    method = getattr(type(env), "state_dict", None)
    if method is None or method is torch.nn.Module.state_dict:
        return None
    return env.state_dict()


def curriculum_state(env: EnvBase) -> dict | None:
    """``env.curriculum_state()`` (its curriculum rows) when the env has one, else None."""
    method = getattr(env, "curriculum_state", None)
    return method() if callable(method) else None


def saved_curriculum(ckpt: dict) -> dict | None:
    """The curriculum a checkpoint saved: ``policy.pt``'s ``"curriculum"``, or the first rank's env state of a full
    checkpoint (``latest.pt``, ``model_<it>.pt``); None if it has none."""
    if ckpt.get("curriculum") is not None:
        return ckpt["curriculum"]
    ranks = ckpt.get("ranks") or [None]
    env = (ranks[0] or {}).get("env")
    if isinstance(env, dict) and "terrain_level" in env:  # rows / kinds where it saved them (see the env's state_dict)
        return {key: env[key] for key in ("terrain_level", "rows", "kinds") if key in env}
    return None


def mean_row(curriculum: dict) -> float:
    """The mean curriculum row of :func:`saved_curriculum`'s dict."""
    return float(torch.as_tensor(curriculum["terrain_level"]).float().mean())
