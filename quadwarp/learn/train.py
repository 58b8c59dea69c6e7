"""``quadwarp train`` and ``quadwarp play``: a locomotion env and PPO from one YAML experiment file."""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import torch
import yaml

from ..config import load_config, to_dict
from ..envs.config import LocomotionEnvConfig
from .ppo import PPOConfig


def _walk_ppo() -> PPOConfig:
    return PPOConfig(experiment_name="walk", entropy_coef=0.005)


@dataclass
class TrainConfig:
    """One training experiment: the env it runs and the PPO that trains on it."""

    env: LocomotionEnvConfig = field(default_factory=LocomotionEnvConfig)
    """Locomotion environment (terrain, commands, rewards, randomization)."""
    ppo: PPOConfig = field(default_factory=_walk_ppo)
    """PPO hyperparameters and run settings."""


def default_device() -> str:
    """cuda:0 when torch sees a GPU, else cpu."""
    return "cuda:0" if torch.cuda.is_available() else "cpu"


def resolve(config: str | Path | None, overrides: list[str], num_envs: int | None = None,
            device: str | None = None) -> TrainConfig:
    """The experiment config with overrides; ``num_envs`` and ``device`` win over both."""
    cfg = load_config(TrainConfig, config, overrides)
    if num_envs is not None:
        cfg.env.num_envs = num_envs
    dev = device or cfg.env.sim.device or default_device()
    cfg.env.sim.device = dev
    cfg.ppo.device = dev
    return cfg


def config_to_save(cfg: TrainConfig, run_dir: Path | None) -> TrainConfig:
    """What a segment writes to its run's ``config.yaml``: ``cfg``, except that a resumed segment with no
    ``ppo.init_from`` of its own keeps the one the run began with (where its first weights came from)."""
    old = run_dir / "config.yaml" if run_dir is not None else None
    if cfg.ppo.init_from or old is None or not old.is_file():
        return cfg
    first = ((yaml.safe_load(old.read_text()) or {}).get("ppo") or {}).get("init_from")
    return replace(cfg, ppo=replace(cfg.ppo, init_from=first)) if first else cfg


def run_training(cfg: TrainConfig, resume: str | Path | None = None, time_budget_s: float | None = None,
                 viewer: dict | None = None, stop_at: float | None = None) -> Path:
    """Train (or continue ``resume``: a run folder or a checkpoint); returns the run folder.

    ``viewer`` ({"host": ..., "port": ...}) streams the rollouts to the browser viewer while training. ``stop_at``
    (a ``time.time()``) ends the training by then, as a time budget that starts before the env is built: at least
    one iteration runs.
    """
    from ..envs.locomotion import LocomotionEnv
    from .distributed import init_distributed
    from .ppo import PPOTrainer
    from .segments import record_segment

    rank, world, local_rank = init_distributed()
    if world > 1 and cfg.ppo.device.startswith("cuda"):
        cfg.env.sim.device = cfg.ppo.device = f"cuda:{local_rank}"
    cfg.env.seed += rank
    ckpt, run_dir = None, None
    if resume is not None:
        resume = Path(resume)
        ckpt = resume / "checkpoints" / "latest.pt" if resume.is_dir() else resume
        if not ckpt.is_file():
            raise FileNotFoundError(ckpt)
        run_dir = ckpt.parent.parent
    build = time.time()
    env = LocomotionEnv(cfg.env)
    trainer = PPOTrainer(env, cfg.ppo, run_dir=run_dir, save_config_obj=config_to_save(cfg, run_dir))
    if ckpt is not None:
        trainer.resume(ckpt)
    live = None
    if rank == 0:  # the build's seconds: what a GPU segment spends before training (terrain, physics model, ...)
        print(f"run folder: {trainer.run_dir} ({cfg.env.num_envs} envs x {world} process(es) on {cfg.ppo.device}; "
              f"env and trainer built in {time.time() - build:.1f} s)", flush=True)
        if viewer is not None:
            from .live import LiveView

            live = trainer.step_callback = LiveView(env, **viewer)
    started, first = time.time(), trainer.iteration
    if stop_at is not None:
        left = max(stop_at - started, 0.0)
        time_budget_s = left if time_budget_s is None else min(time_budget_s, left)
    try:
        trainer.learn(time_budget_s)
    finally:
        if live is not None:
            live.close()
        if rank == 0 and trainer.iteration > first:  # the run's segments.jsonl: how long, on which card
            record_segment(trainer.run_dir, started, first, trainer.iteration, trainer.total_env_steps,
                           cfg.ppo.device, cfg.env.num_envs * world, world)
    return trainer.run_dir


@torch.no_grad()
def play(run: str | Path, num_envs: int = 64, steps: int = 1000, device: str | None = None,
         checkpoint: str | Path | None = None, overrides: list[str] | None = None, record: str | Path | None = None,
         viewer: dict | None = None) -> dict:
    """Roll out a run's policy deterministically; returns episode statistics.

    ``record`` writes the rollout as a recording (.npz, scene beside it); ``viewer`` ({"host", "port"})
    streams it to the browser viewer while it runs.

    Linear tracking error is |v_xy - c_xy| [m/s] averaged over steps; the fall rate is the fraction of
    finished episodes that ended in a termination (contact, fall) rather than a time-out. On a curriculum terrain
    ``by_kind`` gives both per terrain kind of the column each robot starts in.
    """
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from ..envs.locomotion import LocomotionEnv
    from .ppo import load_policy

    run = Path(run)
    ckpt = Path(checkpoint) if checkpoint else run / "checkpoints" / "latest.pt"
    if not ckpt.is_file():
        raise FileNotFoundError(ckpt)
    # evaluation without domain randomization unless the overrides turn it back on
    cfg = resolve(run / "config.yaml", ["env.domain_rand.enabled=false", *(overrides or [])], num_envs, device)
    env = LocomotionEnv(cfg.env)
    policy = load_policy(ckpt, env, cfg.ppo.device)
    from .live import EpisodeRecorder, LiveView

    recorder = EpisodeRecorder(env) if record is not None else None
    live = LiveView(env, **viewer) if viewer is not None else None
    td = env.reset()
    err_sum = torch.zeros((), device=env.device)
    ended = torch.zeros(2, device=env.device)  # episodes ended, falls: summed on the device, read once at the end
    tiles = env.tiles or {}
    kinds = list(dict.fromkeys(tiles.get("kinds", ["all"])))
    col_kind = torch.tensor([kinds.index(k) for k in tiles.get("kinds", ["all"])], device=env.device)
    world_kind = col_kind[env.terrain_col.clamp(max=len(col_kind) - 1)]  # (N,) kind of each robot's column
    per_kind = torch.zeros(3, len(kinds), device=env.device)  # error sum over robot-steps, episodes ended, falls
    with set_exploration_type(ExplorationType.DETERMINISTIC):
        for _ in range(steps):
            td = policy.actor(td)
            out, td = env.step_and_maybe_reset(td)
            err = (env.base_lin_vel[:, :2] - env.commands[:, :2]).norm(dim=1)
            err_sum += err.mean()
            done = out.get(("next", "done")).reshape(-1)
            term = out.get(("next", "terminated")).reshape(-1)
            per_kind.index_add_(1, world_kind, torch.stack([err, done.float(), (term & done).float()]))
            ended += torch.stack([done.sum(), (term & done).sum()])
            if recorder is not None:
                recorder.step(out.get(("next", "reward")), term, out.get(("next", "truncated")).reshape(-1))
            if live is not None:
                live(env)
    if live is not None:
        live.close()
    recorded = None
    if recorder is not None:
        recorded = str(recorder.save(record, meta={"checkpoint": str(ckpt), "kind": "play"}))
    ends, terms = (int(v) for v in ended.tolist())
    return {"checkpoint": str(ckpt), "num_envs": cfg.env.num_envs, "steps": steps, "device": cfg.ppo.device,
            "mean_lin_vel_error_mps": float(err_sum / steps), "episodes_ended": ends,
            "fall_rate": terms / ends if ends else 0.0,
            "terrain_level_mean": float(env.terrain_level.float().mean()),
            "by_kind": {k: {"robots": int(n), "mean_lin_vel_error_mps": e / max(int(n), 1) / steps,
                            "episodes_ended": int(d), "fall_rate": f / d if d else 0.0}
                        for k, n, (e, d, f) in zip(kinds, torch.bincount(world_kind, minlength=len(kinds)).tolist(),
                                                   per_kind.t().tolist())},
            "direction_aware": cfg.env.commands.direction_aware, "terrain": to_dict(cfg)["env"]["terrain"],
            "recording": recorded}
