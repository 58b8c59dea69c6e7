"""Skill evaluation (paper Tables II and III): a policy on fixed, seeded test lanes with scripted commands.

Every (skill, parameter) gets one straight lane along +x in one shared scene (lanes side by side along y, far enough
apart that the 1 m wide map never sees a neighbour's obstacle), and every trial one world of one robot in it:

- ``climb``: a block of height h (0.25-0.50 m) across the lane, in the height field (``block_boxes``: a box in the
  physics, whose faces are vertical, as a real block's, not a slope across one height-field sample that MuJoCo Warp
  collides the legs with too deep; the climb mark is judged on it), walk forward over it;
- ``climb-back``: the same block: forward until across, then walk backwards for ``BACK_TIME_S``;
- ``leap``: a pit 1 m deep of width w (0.20-0.50 m) across the lane, forward all the time;
- ``leap-stop``: the same gap: forward to its edge, stand for ``STOP_TIME_S``, then forward again;
- ``crawl``: an OVERHANG slab across the lane whose lower surface is c (0.35 down to 0.18 m) above the ground.

Success: the base gets ``CROSS_MARGIN_M`` beyond the obstacle's far side (climb-back: and then walks back at least
``BACK_DISTANCE_M`` over the backward phase) without a terminating contact or fall, staying in its lane, within the
time limit. Terminating contacts are those of the policy's training config plus the trunk's (``ALWAYS_TERMINATING``),
so a specialist trained without contact terminations (climb.yaml) still fails a trial by landing on its belly.
Which parameter a lane has, and where its obstacle is, is in ``scene.meta["lanes"]``. Beside the success rate,
``mean_reach_m`` says how far the trials got: the furthest base x minus the obstacle's near side, averaged
(negative: stopped before the obstacle), so a policy that cannot cross yet still shows progress (climb-back's
``crossed`` and ``mean_back_m``: how many crossed and how far those walked back, ``back_summary``), and ``by_factor``
splits the success rate at the median of each domain-randomization draw (``factor_split``): whether the failures
are the low-friction or the high-latency trials, or spread over all; ``at_failure`` is the failed trials' median
state at their last step (``trial_state``: base x from the near side, height, pitch, front foot, top foot), and
``at_obstacle`` which joints sat at the action clip or the torque limit there (``effort``).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

import numpy as np
import torch

from ..terrain.generators import PIT_DEPTH_M
from ..terrain.scene import Boxes, HeightField, ObstacleType, Scene
from .effort import ObstacleEffort, effort_table
from .host import host_info, host_text
from .trial_state import STATE_NAMES, failure_summary, failure_table, trial_state

SKILLS: tuple[str, ...] = ("crawl", "climb", "leap", "leap-stop", "climb-back")
"""Skill scenarios, in report order."""

PARAMS: dict[str, tuple[float, ...]] = {
    "crawl": (0.35, 0.30, 0.25, 0.22, 0.20, 0.18),
    "climb": (0.25, 0.30, 0.35, 0.40, 0.45, 0.50),
    "leap": (0.20, 0.25, 0.30, 0.35, 0.40, 0.45, 0.50),
    "leap-stop": (0.20, 0.30, 0.40, 0.45, 0.50),
    "climb-back": (0.25, 0.35, 0.45, 0.50),
}
"""Default parameter sweep of each skill [m]: clearance (crawl), block height (climb*), gap width (leap*)."""

PARAM_NAME = {"crawl": "clearance_m", "climb": "block_height_m", "climb-back": "block_height_m",
              "leap": "gap_width_m", "leap-stop": "gap_width_m"}
"""What the parameter of each skill is (the same key as the terrain generators' meta)."""

RESOLUTION_M = 0.05
"""Height-field spacing of the test scenes [m] (half the training one: gap widths on a 5 cm grid)."""
LANE_PITCH_M = 3.0
"""Lane width and spacing along y [m]; the obstacle spans the whole lane."""
LANE_LENGTH_M = 10.0
"""Lane length along x [m]."""
OBSTACLE_X_M = 4.0
"""x of the obstacle's near side [m] (lane starts at x = 0)."""
SPAWN_GAP_M = 2.0
"""The robot spawns this far before the obstacle's near side [m]."""
BLOCK_DEPTH_M = 1.2
"""Climb block length along the lane [m]."""
SLAB_DEPTH_M = 1.5
"""Crawl slab length along the lane [m]."""
SLAB_THICKNESS_M = 0.2
"""Crawl slab thickness [m]."""
ROUGHNESS_M = 0.01
"""Seeded ground noise amplitude away from the obstacle [m] (obstacle and 0.3 m around it stay exact)."""
CROSS_MARGIN_M = 0.4
"""Success: base this far beyond the obstacle's far side [m]."""
LANE_TOLERANCE_M = 1.2
"""Failure: base this far from its lane's centre line [m]."""
STOP_TIME_S = 1.0
"""Leap-Stop: standing time at the gap edge [s]."""
STOP_EDGE_M = 0.45
"""Leap-Stop: stop when the base is this close to the gap's near edge [m]."""
BACK_TIME_S = 3.0
"""Climb-Back: backward phase [s]."""
BACK_DISTANCE_M = 1.0
"""Climb-Back: distance the base must move back during the backward phase [m]."""
ALWAYS_TERMINATING = ("trunk",)
"""Contact groups whose contact fails a trial whatever the training config terminates on."""


@dataclass(frozen=True)
class Lane:
    """One test lane: a skill at one parameter."""

    skill: str
    param: float
    y: float
    """Centre line [m]."""
    near_x: float
    """Obstacle near side [m]."""
    far_x: float
    """Obstacle far side [m]."""


def _check(skill: str) -> str:
    if skill not in SKILLS:
        raise ValueError(f"unknown skill {skill!r}; expected one of: {', '.join(SKILLS)}, all")
    return skill


def obstacle_depth(skill: str, param: float) -> float:
    """Obstacle length along the lane [m] (a gap's is its width)."""
    _check(skill)
    if skill.startswith("leap"):
        return float(param)
    return SLAB_DEPTH_M if skill == "crawl" else BLOCK_DEPTH_M


def skill_scene(lanes: list[tuple[str, float]], seed: int = 0, resolution: float = RESOLUTION_M,
                block_boxes: bool = False) -> Scene:
    """The test scene of ``lanes`` [(skill, parameter [m]), ...], lane k centred on y = (k + 0.5) * LANE_PITCH_M.

    Block tops and gap widths are whole numbers of samples: a block of samples i0..i1 has its sides (half height)
    at (i0 - 0.5) r and (i1 + 0.5) r, a pit likewise, so widths are (samples) * r. ``block_boxes`` builds each
    climb block as a BLOCK box between those sides instead (flat ground under it; the box a little short of the
    lane's edges, as the crawl slab): its faces are vertical, where the height field's rise across one sample
    (from (i0 - 1) r to i0 r). ``meta["lanes"]`` records, per lane, skill, param, y_m, near_x_m, far_x_m and the
    built value under the parameter's name.
    """
    r = float(resolution)
    nx = int(round(LANE_LENGTH_M / r)) + 1
    ny = int(round(len(lanes) * LANE_PITCH_M / r)) + 1
    x = np.arange(nx) * r
    y = np.arange(ny) * r
    rng = np.random.default_rng(seed)
    heights = rng.uniform(-ROUGHNESS_M, ROUGHNESS_M, (nx, ny))
    boxes, metas = [], []
    i0 = int(round(OBSTACLE_X_M / r))  # first obstacle sample
    for k, (skill, param) in enumerate(lanes):
        _check(skill)
        cols = (y >= k * LANE_PITCH_M - 1e-9) & (y <= (k + 1) * LANE_PITCH_M + 1e-9)
        yc = (k + 0.5) * LANE_PITCH_M
        n = max(1, int(round(obstacle_depth(skill, param) / r)))
        near, far = (i0 - 0.5) * r, (i0 + n - 0.5) * r
        quiet = (x >= near - 0.3) & (x <= far + 0.3)
        heights[np.ix_(quiet, cols)] = 0.0
        built = float(param)
        if skill in ("climb", "climb-back") and block_boxes:
            boxes.append(Boxes.make([0.5 * (near + far), yc, 0.5 * param],
                                    [0.5 * (far - near), 0.5 * LANE_PITCH_M - 0.05, 0.5 * param],
                                    0.0, ObstacleType.BLOCK))
        elif skill in ("climb", "climb-back"):
            heights[i0:i0 + n, cols] = param
        elif skill in ("leap", "leap-stop"):
            heights[i0:i0 + n, cols] = -PIT_DEPTH_M
            built = n * r
        else:  # crawl: a slab across the lane (a little short of its edges), lower surface at the clearance
            boxes.append(Boxes.make([0.5 * (near + far), yc, param + 0.5 * SLAB_THICKNESS_M],
                                    [0.5 * (far - near), 0.5 * LANE_PITCH_M - 0.05, 0.5 * SLAB_THICKNESS_M],
                                    0.0, ObstacleType.OVERHANG))
        metas.append({"skill": skill, "param": float(param), PARAM_NAME[skill]: round(built, 6), "y_m": yc,
                      "near_x_m": round(near, 6), "far_x_m": round(far, 6)})
    spawns = [[OBSTACLE_X_M - SPAWN_GAP_M, m["y_m"], 0.0] for m in metas]
    meta = {"kind": "skill_test", "seed": int(seed), "resolution_m": r, "lane_pitch_m": LANE_PITCH_M,
            "block_boxes": bool(block_boxes), "lanes": metas}
    return Scene(HeightField((0.0, 0.0), r, heights.astype(np.float32)), Boxes.concat(boxes), spawns=spawns,
                 meta=meta)


def scene_lanes(scene: Scene) -> list[Lane]:
    """The lanes recorded in a :func:`skill_scene`'s meta."""
    return [Lane(m["skill"], m["param"], m["y_m"], m["near_x_m"], m["far_x_m"]) for m in scene.meta["lanes"]]


def skill_list(skill: str) -> list[str]:
    """``all`` -> every skill; else the one skill (checked)."""
    return list(SKILLS) if skill == "all" else [_check(skill)]


class ScriptedCommands:
    """Per-world velocity commands of the scenarios, from the base positions; also tracks success and failure."""

    def __init__(self, lanes: list[Lane], world_lane: np.ndarray, speed: float, time_limit_s: float, dt: float,
                 device: torch.device):
        self.lanes, self.dt, self.speed = lanes, dt, float(speed)
        f32 = dict(device=device, dtype=torch.float32)
        lane = [lanes[i] for i in world_lane]
        n = len(lane)
        self.near = torch.tensor([ln.near_x for ln in lane], **f32)
        self.far = torch.tensor([ln.far_x for ln in lane], **f32)
        self.lane_y = torch.tensor([ln.y for ln in lane], **f32)
        self.stop = torch.tensor([ln.skill == "leap-stop" for ln in lane], device=device)
        self.back = torch.tensor([ln.skill == "climb-back" for ln in lane], device=device)
        extra = self.stop.float() * STOP_TIME_S + self.back.float() * BACK_TIME_S
        self.limit_steps = torch.round((time_limit_s + extra) / dt).long()
        b = lambda: torch.zeros(n, dtype=torch.bool, device=device)  # noqa: E731
        self.success, self.failed, self.crossed = b(), b(), b()
        self.reason = ["" for _ in range(n)]
        self.stop_steps = torch.zeros(n, dtype=torch.long, device=device)
        self.back_steps = torch.zeros(n, dtype=torch.long, device=device)
        self.cross_x = torch.zeros(n, **f32)
        self.max_x = torch.full((n,), -math.inf, **f32)
        """Furthest base x of each world while live [m] (how far a failed trial got)."""
        self.min_back_x = torch.full((n,), math.inf, **f32)
        """Climb-Back: nearest base x to the lane's start while live after crossing [m]; ``cross_x`` minus it is how
        far the trial walked back (inf: not crossed)."""
        self.time_s = torch.full((n,), float("nan"), **f32)
        self.end_state = torch.full((n, len(STATE_NAMES)), float("nan"), **f32)
        """Each world's ``trial_state`` at the step its trial ended (nan: not ended, or no state given)."""
        self.step = 0

    @property
    def done(self) -> torch.Tensor:
        return self.success | self.failed

    def command(self, x: torch.Tensor) -> torch.Tensor:
        """Forward velocity command [m/s] of each world given base x. Shape: (N,)."""
        v = torch.full_like(x, self.speed)
        at_edge = self.stop & (x >= self.near - STOP_EDGE_M) & (self.stop_steps < round(STOP_TIME_S / self.dt))
        self.stop_steps += at_edge.long()
        v = torch.where(at_edge, torch.zeros_like(v), v)
        going_back = self.back & self.crossed
        v = torch.where(going_back, torch.full_like(v, -0.75 * self.speed), v)
        return torch.where(self.done, torch.zeros_like(v), v)

    def update(self, pos: torch.Tensor, terminated: torch.Tensor, truncated: torch.Tensor,
               causes: Callable[[list[int]], list[str]] | None = None,
               diverged: torch.Tensor | None = None, state: torch.Tensor | None = None) -> None:
        """Advance one policy step with the new base positions (N, 3) and the env's done flags (N,). ``causes``
        (the env's ``termination_causes``) names why a failing world terminated: "terminated (thigh contact)".
        ``diverged`` (N,) (the env's): worlds whose physics ran away this step; they fail as "diverged", their
        positions ignored. ``state`` (N, 5): the worlds' ``trial_state`` this step, kept for those that end now."""
        self.step += 1
        live = ~self.done
        x, y = pos[:, 0], pos[:, 1]
        div = live & (diverged if diverged is not None else torch.zeros_like(live))
        moving = live & ~div & torch.isfinite(x)
        self.max_x = torch.where(moving, torch.maximum(self.max_x, x), self.max_x)
        newly = moving & ~self.crossed & (x > self.far + CROSS_MARGIN_M)
        self.cross_x = torch.where(newly, x, self.cross_x)
        self.crossed |= newly
        going_back = live & self.back & self.crossed
        self.min_back_x = torch.where(moving & going_back, torch.minimum(self.min_back_x, x), self.min_back_x)
        self.back_steps += going_back.long()
        ok = live & self.crossed & ~self.back
        ok |= live & self.back & (self.back_steps >= round(BACK_TIME_S / self.dt))
        back_short = ok & self.back & (self.cross_x - x < BACK_DISTANCE_M)
        bad_lane = (y - self.lane_y).abs() > LANE_TOLERANCE_M
        fail = live & (terminated | truncated | bad_lane | ~torch.isfinite(pos).all(1) | back_short | div)
        timeout = live & ~ok & ~fail & (self.step >= self.limit_steps)
        ended = torch.nonzero(fail | timeout).flatten().tolist()
        term = [i for i in ended if bool(terminated[i])]
        why = dict(zip(term, causes(term))) if causes is not None and term else {}
        for i in ended:
            self.reason[i] = ("diverged" if bool(div[i]) else
                              (f"terminated ({why[i]})" if why.get(i) else "terminated") if i in term
                              else "left_lane" if bool(bad_lane[i]) else "did_not_walk_back" if bool(back_short[i])
                              else "truncated" if bool(truncated[i]) else "timeout")
        ok &= ~fail
        if state is not None:
            self.end_state = torch.where((ok | fail | timeout)[:, None], state, self.end_state)
        self.time_s = torch.where(ok, torch.full_like(self.time_s, self.step * self.dt), self.time_s)
        self.success |= ok
        self.failed |= fail | timeout


def resolve_checkpoint(path: str | Path, config: str | Path | None = None) -> tuple[Path, Path]:
    """(checkpoint, config) of a run folder (its latest checkpoint) or of a checkpoint file: ``config`` where given
    (an experiment YAML or another run's config.yaml), else the config.yaml beside it (a kept folder,
    ``checkpoints/<skill>/``) or in the run folder above its ``checkpoints/``. A checkpoint with none raises: its
    policy would run in the default env (another action clip, observation set, ...) and give wrong numbers with no
    error (2026-12-25: iteration 11700 passed 52/100 at 0.45 m from a copy without its config.yaml, 95 with it)."""
    path = Path(path)
    ckpt = path / "checkpoints" / "latest.pt" if path.is_dir() else path
    if not ckpt.is_file():
        raise FileNotFoundError(ckpt)
    if config is not None:
        if not Path(config).is_file():
            raise FileNotFoundError(f"config: no file at {config}")
        return ckpt, Path(config)
    near = [path / "config.yaml"] if path.is_dir() else [ckpt.parent / "config.yaml",
                                                          ckpt.parent.parent / "config.yaml"]
    found = next((c for c in near if c.is_file()), None)
    if found is None:
        raise FileNotFoundError(f"no config.yaml for {ckpt} (looked at {', '.join(str(c) for c in near)}): the policy "
                                "needs the env it trained in; put the run's config.yaml beside it or pass --config "
                                "YAML")
    return ckpt, found


def eval_config(cfg_path: Path | None, num_envs: int | None, device: str | None, seed: int, domain_rand: bool = True,
                overrides: list[str] | None = None, always_terminating: tuple[str, ...] = ALWAYS_TERMINATING,
                contacts_fail: bool = True, long_episodes: bool = True, hard_dynamics: bool = True):
    """The evaluation's config from a policy's training config: episodes longer than any trial (the script ends
    them; ``long_episodes=False`` keeps the training's), the seed, domain randomization on or off, ``overrides``,
    and the ``always_terminating`` contacts added to the training config's terminating ones (``eval rows`` passes
    none: it asks what the training sees). Friction is drawn uniformly (Table I) whatever the training drew
    (``friction_log_uniform``). ``contacts_fail=False`` (a diagnosis, not the protocol) lets no contact end a trial:
    is a miss the trunk's clearance or the skill itself? ``hard_dynamics`` (the protocol) makes every body collide,
    whatever soft-dynamics stage (``sim.penetrable_bodies``) the policy trained in, and turns the penetration
    reward terms off with it."""
    from ..envs.penetration import TERMS as PENETRATION_TERMS
    from ..learn.train import resolve

    cfg = resolve(cfg_path, [f"env.domain_rand.enabled={str(bool(domain_rand)).lower()}",
                             "env.domain_rand.friction_log_uniform=false",
                             *(["env.terminations.episode_length_s=1000"] if long_episodes else []),
                             f"env.seed={seed}", *(overrides or [])],
                  num_envs=num_envs, device=device)
    term = cfg.env.terminations
    term.contact_groups = () if not contacts_fail else tuple(term.contact_groups) + tuple(
        g for g in always_terminating if g not in term.contact_groups)
    if hard_dynamics:  # and no penetration terms, which need penetrable bodies (no reward is read here)
        cfg.env.sim.penetrable_bodies = []
        for name in PENETRATION_TERMS:
            getattr(cfg.env.rewards, name).weight = 0.0
    return cfg


@torch.no_grad()
def evaluate_skills(checkpoint: str | Path, skills: list[str], trials: int = 10, device: str | None = None,
                    seed: int = 0, speed: float = 0.9, time_limit_s: float = 10.0,
                    params: dict[str, list[float]] | None = None, domain_rand: bool = True,
                    overrides: list[str] | None = None, record: str | Path | None = None,
                    contacts_fail: bool = True, block_boxes: bool = False, resolution: float | None = None,
                    sample_actions: bool = False, action_std: float | None = None,
                    config: str | Path | None = None,
                    on_step: Callable[[Any, ScriptedCommands], None] | None = None) -> dict[str, Any]:
    """Run ``trials`` worlds per (skill, parameter) at once in one env; returns the results as JSON-ready dict.
    ``record`` writes the rollout (first 64 worlds) as a recording, the scene beside it. ``block_boxes``
    (:func:`skill_scene`'s: the climb blocks as boxes, the climb mark's test). Diagnoses, not the protocol:
    ``contacts_fail=False`` (:func:`eval_config`'s: no contact ends a trial), ``resolution`` (:func:`skill_scene`'s:
    the height-field sample, ``RESOLUTION_M`` when None),
    ``sample_actions`` (actions drawn from the policy's Gaussian, seeded, as in training, not its mean; its std
    ``action_std`` for every action where given, else the policy's own) and
    ``on_step(env, script)``, which sees each policy step's state after the script's update
    (``experiments/trial_diagnosis.py``).

    The env is the run's (its config.yaml, or ``config``: :func:`resolve_checkpoint`) on the :func:`skill_scene` of
    the selected lanes, with fixed spawns ``SPAWN_GAP_M`` before each obstacle (seeded y jitter +-0.1 m, yaw +-0.05
    rad), commands set from outside (forward at ``speed``, target heading 0) and seeded domain randomization unless
    ``domain_rand`` is off.
    """
    from torchrl.envs.utils import ExplorationType, set_exploration_type

    from ..envs.locomotion import LocomotionEnv
    from ..learn.checkpoint import checkpoint_iteration
    from ..learn.ppo import load_policy

    if action_std is not None and not (sample_actions and action_std > 0.0):
        raise ValueError(f"action_std ({action_std!r}) needs sample_actions and a positive value")
    t0 = time.perf_counter()
    ckpt, cfg_path = resolve_checkpoint(checkpoint, config)
    lanes_spec = [(s, float(p)) for s in skills for p in (params or {}).get(s, PARAMS[s])]
    scene = skill_scene(lanes_spec, seed, RESOLUTION_M if resolution is None else resolution, block_boxes=block_boxes)
    lanes = scene_lanes(scene)
    world_lane = np.repeat(np.arange(len(lanes)), trials)
    n = len(world_lane)
    cfg = eval_config(cfg_path, n, device, seed, domain_rand, overrides, contacts_fail=contacts_fail)
    rng = np.random.default_rng(seed + 1)
    spawn = np.stack([np.full(n, OBSTACLE_X_M - SPAWN_GAP_M), np.array([lanes[i].y for i in world_lane])
                      + rng.uniform(-0.1, 0.1, n), rng.uniform(-0.05, 0.05, n)], 1)
    env = LocomotionEnv(cfg.env, scene=scene, spawn_poses=spawn)
    if block_boxes and not _boxes_in_physics(env):
        raise ValueError("block_boxes: the climb blocks would be in the map only; the config has no boxes in the "
                         "physics (env.sim.boxes_per_world is 0)")
    policy = load_policy(ckpt, env, cfg.ppo.device)
    if action_std is not None:
        policy.set_action_std(action_std)
    script = ScriptedCommands(lanes, world_lane, speed, time_limit_s, env.step_dt, env.device)
    t_build = time.perf_counter() - t0
    heading = torch.zeros(n, device=env.device)
    v = script.command(torch.as_tensor(spawn[:, 0], dtype=torch.float32, device=env.device))
    env.set_commands(torch.stack([v, torch.zeros_like(v)], 1), heading)  # before the reset: in its observation
    from ..learn.live import EpisodeRecorder

    recorder = EpisodeRecorder(env) if record is not None else None
    td = env.reset()
    factors = {k: v.cpu().numpy().copy() for k, v in env.randomization().items()}  # the trials' draws
    effort = ObstacleEffort(script.near, cfg.env.clip_actions, env.torque_limit)
    steps = int(script.limit_steps.max())
    if sample_actions:
        torch.manual_seed(seed)  # the sampled actions draw from torch's global generator
    with set_exploration_type(ExplorationType.RANDOM if sample_actions else ExplorationType.DETERMINISTIC):
        for _ in range(steps):
            v = script.command(env.base_pos_w[:, 0])
            env.set_commands(torch.stack([v, torch.zeros_like(v)], 1), heading)
            td = policy.actor(td)
            out = env.step(td)["next"]
            effort.update(env.base_pos_w[:, 0], ~script.done, td["action"], env.torques)
            script.update(env.base_pos_w, out["terminated"].reshape(-1), out["truncated"].reshape(-1),
                          env.termination_causes, env.diverged,
                          trial_state(env.base_pos_w, env.base_height, env.projected_gravity, env.feet_pos_w))
            if on_step is not None:
                on_step(env, script)
            if recorder is not None:
                recorder.step(out["reward"], out["terminated"].reshape(-1), out["truncated"].reshape(-1))
            if bool(script.done.all()):
                break
            td = out
    results: dict[str, Any] = {}
    success = script.success.cpu().numpy()
    t_succ = script.time_s.cpu().numpy()
    max_x = script.max_x.cpu().numpy()
    crossed = script.crossed.cpu().numpy()
    back_m = (script.cross_x - script.min_back_x).cpu().numpy()
    end_state = script.end_state.cpu().numpy()
    for k, lane in enumerate(lanes):
        w = world_lane == k
        reasons: dict[str, int] = {}
        for i in np.nonzero(w & ~success)[0]:
            reasons[script.reason[i] or "timeout"] = reasons.get(script.reason[i] or "timeout", 0) + 1
        entry = results.setdefault(lane.skill, {"param_name": PARAM_NAME[lane.skill], "results": []})
        ts = t_succ[w & success]
        entry["results"].append({"param": lane.param, "success_rate": float(success[w].mean()),
                                 "successes": int(success[w].sum()), "trials": int(w.sum()),
                                 "ci95": [round(v, 3) for v in wilson_interval(int(success[w].sum()), int(w.sum()))],
                                 "mean_time_s": round(float(ts.mean()), 3) if len(ts) else None,
                                 "mean_reach_m": round(float(np.mean(max_x[w] - lane.near_x)), 3),
                                 **(back_summary(back_m[w & crossed]) if lane.skill == "climb-back"
                                    else {}),
                                 "failures": reasons,
                                 "at_failure": failure_summary(end_state[w & ~success], lane.near_x),
                                 "at_obstacle": effort.summary(w),
                                 "by_factor": {f: factor_split(success[w], v[w]) for f, v in factors.items()}})
    return {"checkpoint": str(ckpt), "iteration": checkpoint_iteration(ckpt), "config": str(cfg_path),
            "device": str(env.device), "worlds": n, "trials": trials, "seed": seed,
            "speed_mps": speed, "time_limit_s": time_limit_s, "domain_rand": bool(domain_rand),
            "contacts_fail": bool(contacts_fail), "block_boxes": bool(block_boxes),
            "sample_actions": bool(sample_actions), "action_std": action_std,
            "resolution_m": float(scene.heightfield.resolution),
            "boxes_in_physics": _boxes_in_physics(env), "policy_steps": script.step,
            "build_s": round(t_build, 2), "rollout_s": round(time.perf_counter() - t0 - t_build, 2),
            "host": host_info(str(env.device)), "overrides": list(overrides or []), "skills": results,
            "recording": None if recorder is None else str(recorder.save(record, meta={"kind": "eval skills",
                                                                                    "lanes": lanes_spec}))}


def back_summary(back_m: np.ndarray) -> dict[str, Any]:
    """Climb-Back's backward phase: how many of a lane's trials crossed, and how far those walked back on average
    (``back_m``, one per crossed trial [m]; None where none crossed), against ``BACK_DISTANCE_M``: a policy that
    backs up too slowly shows how slowly."""
    return {"crossed": int(len(back_m)), "mean_back_m": round(float(back_m.mean()), 3) if len(back_m) else None}


def back_table(entry: dict) -> list[str]:
    """Markdown lines of :func:`back_summary` per parameter (Climb-Back's results only; none for other skills)."""
    rows = [r for r in entry["results"] if "crossed" in r]
    if not rows:
        return []
    lines = [f"Backward phase ({BACK_TIME_S:g} s, {BACK_DISTANCE_M:g} m needed): the trials that crossed, and how far "
             "they walked back on average:", "", f"| {entry['param_name']} | crossed | walked back [m] |",
             "| --- | --- | --- |"]
    for r in rows:
        back = "-" if r["mean_back_m"] is None else f"{r['mean_back_m']:.2f}"
        lines.append(f"| {r['param']:.2f} | {r['crossed']}/{r['trials']} | {back} |")
    return lines + [""]


def wilson_interval(successes: int, trials: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a success rate (95 % for ``z`` = 1.96): how far apart two evaluations' rates may
    lie by chance alone (87/100 gives 0.79-0.92). ``trials`` = 0 gives (0, 1)."""
    if trials <= 0:
        return 0.0, 1.0
    p, n = successes / trials, float(trials)
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def factor_split(success: np.ndarray, values: np.ndarray) -> dict[str, Any]:
    """Success rates of the trials in the lower and the upper half of one randomized factor's ``values`` (split at
    their median; ties go to the lower half), with the halves' sizes: which draws the failures share."""
    split = float(np.median(values))
    low = values <= split

    def rate(m: np.ndarray) -> float | None:
        return round(float(success[m].mean()), 3) if m.any() else None

    return {"split": round(split, 4), "low": rate(low), "high": rate(~low), "n_low": int(low.sum()),
            "n_high": int((~low).sum())}


def _boxes_in_physics(env) -> bool:
    """Whether the sim collides with the scene's boxes (the crawl slab); the height field always is."""
    return bool(getattr(env.sim, "boxes_in_physics", False))


def start_report(result: dict[str, Any], out: str | Path, stem: str) -> dict[str, Path]:
    """Create the report folder ``out``, write ``result`` as ``<stem>.json`` there; returns the paths of the report's
    json, md and png files."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {ext: out / f"{stem}.{ext}" for ext in ("json", "md", "png")}
    paths["json"].write_text(json.dumps(result, indent=2) + "\n")
    return paths


def checkpoint_text(result: dict[str, Any]) -> str:
    """A report header's checkpoint: its path, the iteration it was saved at and the env config it ran in, where
    the result has them."""
    it, cfg = result.get("iteration"), result.get("config")
    return (f"checkpoint `{result['checkpoint']}`" + ("" if it is None else f" (iteration {it})")
            + ("" if cfg is None else f" in `{cfg}`"))


def overrides_lines(result: dict[str, Any]) -> list[str]:
    """A report header's line naming the KEY=VALUE config overrides the evaluation ran with (none: no line)."""
    keys = result.get("overrides") or []
    return [f"config overrides: {', '.join(f'`{k}`' for k in keys)}", ""] if keys else []


def failures_text(failures: dict[str, int]) -> str:
    """A failures count dict as a table cell: "terminated (trunk contact) 2, timeout 3", "-" for none."""
    return ", ".join(f"{k} {v}" for k, v in sorted(failures.items())) or "-"


def factor_table(entry: dict[str, Any]) -> list[str]:
    """Markdown lines: per parameter, the success rate in the lower / upper half of each randomized factor (none
    without domain randomization)."""
    names = list(entry["results"][0].get("by_factor", {})) if entry["results"] else []
    if not names:
        return []

    def cell(f: dict[str, Any]) -> str:
        return " / ".join("-" if f[h] is None else f"{f[h]:.2f}" for h in ("low", "high"))

    lines = ["Success rate of the trials whose draw lay in the lower / upper half (split at the median) of each "
             "randomized factor:", "", f"| {entry['param_name']} | " + " | ".join(names) + " |",
             "| --- |" + " --- |" * len(names)]
    lines += [f"| {r['param']:.2f} | " + " | ".join(cell(r["by_factor"][k]) for k in names) + " |"
              for r in entry["results"]]
    return lines + [""]


def write_report(result: dict[str, Any], out: str | Path) -> dict[str, Path]:
    """Write skills.json, skills.md (a table per skill, then its split by randomized factor: ``factor_table``, and
    the failed trials' end state: ``failure_table``) and skills.png (success vs parameter) into ``out``."""
    paths = start_report(result, out, "skills")
    lines = ["# Skill evaluation", "", f"{checkpoint_text(result)}, {result['trials']} trials per "
             f"parameter, seed {result['seed']}, {result['speed_mps']} m/s, time limit {result['time_limit_s']} s, "
             f"domain randomization {'on' if result['domain_rand'] else 'off'}, device {result['device']}", "",
             host_text(result.get("host")), "", *overrides_lines(result),
             "Each trial's spawn and randomization draws follow its world index (skill and parameter order): compare "
             "evaluations made with the same --skill and --params only.", ""]
    if not result.get("contacts_fail", True):
        lines += ["Diagnosis, not the protocol (`--contacts-allowed`): no contact ends a trial; falls, tilts, leaving "
                  "the lane and the time limit still do.", ""]
    if result.get("resolution_m", RESOLUTION_M) != RESOLUTION_M:
        lines += [f"Diagnosis, not the protocol (`--resolution`): the test scene's height field is sampled every "
                  f"{result['resolution_m']:g} m, not {RESOLUTION_M:g} m.", ""]
    if result.get("block_boxes", False):
        lines += ["Block as a box (`--block-boxes`, the climb mark's test): each climb block is a box in the physics, "
                  "its faces vertical (the default height-field block rises across one sample).", ""]
    if result.get("sample_actions", False):
        std = result.get("action_std")
        noise = "its training-time noise" if std is None else f"its std set to {std:g} (`--action-std`)"
        lines += [f"Diagnosis, not the protocol (`--sample-actions`): each action is drawn from the policy's Gaussian "
                  f"({noise}), not its mean.", ""]
    if not result.get("boxes_in_physics", False) and "crawl" in result["skills"]:
        lines += ["Note: the simulator does not collide with boxes, so the crawl slab is seen in the map only.", ""]
    for skill, entry in result["skills"].items():
        lines += [f"## {skill}", "",
                  f"| {entry['param_name']} | success | rate | 95 % interval | mean time [s] | reach [m] | failures |",
                  "| --- | --- | --- | --- | --- | --- | --- |"]
        for r in entry["results"]:
            fails = failures_text(r["failures"])
            t = "-" if r["mean_time_s"] is None else f"{r['mean_time_s']:.2f}"
            reach = r.get("mean_reach_m")
            lo, hi = r.get("ci95") or wilson_interval(r["successes"], r["trials"])
            lines.append(f"| {r['param']:.2f} | {r['successes']}/{r['trials']} | {r['success_rate']:.2f} | "
                         f"{lo:.2f}-{hi:.2f} | {t} | "
                         f"{'-' if reach is None else f'{reach:+.2f}'} | {fails} |")
        lines.append("")
        lines += back_table(entry)
        lines += factor_table(entry)
        lines += failure_table(entry)
        lines += effort_table(entry)
    paths["md"].write_text("\n".join(lines))

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = list(result["skills"])
    fig, axes = plt.subplots(2, len(names), figsize=(3.6 * len(names), 5.6), squeeze=False, sharex="col")
    for col, skill in enumerate(names):
        entry = result["skills"][skill]
        p = [r["param"] for r in entry["results"]]
        top, bottom = axes[0][col], axes[1][col]
        top.plot(p, [r["success_rate"] for r in entry["results"]], "o-")
        top.set_title(skill)
        top.set_ylim(-0.05, 1.05)
        # how far the trials got, from the obstacle's near side (0); crossing needs its depth plus the margin
        bottom.plot(p, [r.get("mean_reach_m", float("nan")) for r in entry["results"]], "s-", color="tab:orange")
        bottom.axhline(0.0, color="0.5", lw=0.8)
        bottom.set_xlabel(entry["param_name"].replace("_m", " [m]"))
        for ax in (top, bottom):
            ax.grid(alpha=0.3)
        if skill == "crawl":
            top.invert_xaxis()  # harder to the right, as for the others (shared with the row below)
    axes[0][0].set_ylabel("success rate")
    axes[1][0].set_ylabel("mean reach past the near side [m]")
    fig.tight_layout()
    fig.savefig(paths["png"], dpi=100)
    plt.close(fig)
    return paths

