"""``LocomotionEnv``: TorchRL env of N Go2 robots tracking velocity commands on a terrain curriculum (paper III-C).

Data flow per policy step: action -> latency ring buffer -> per-substep PD targets -> ``LocomotionSim.step``
-> state tensors (views of Newton's arrays, rotated into the base frame) -> terminations, rewards (pure
functions of ``rewards``) -> 3-layer map (``MultiLayerMap`` kernel) -> map latency ring buffer -> observations
(pure functions of ``observations``). TorchRL convention: ``_step`` never resets; ``step_and_maybe_reset`` resets
the done worlds (``maybe_reset``). A world whose state went non-finite is reported truncated with zeroed
observations and reward (counted in ``extras["nan_resets"]``), so no NaN leaves, and is reset with the done ones.

No host sync in a step or a reset (boxes scenes aside: placing boxes reads the reset world ids): the done worlds
are reset by masked writes on every ``maybe_reset``, and the host only waits when it reads ``extras``. On GPUs the
torch work between the Warp launches replays from CUDA graphs (``graphs.Captured``: actions -> targets, finiteness
check, state update, commands + terminations + rewards, map latency + observations); random draws and the reset's
writes stay eager.
"""

from __future__ import annotations

import math

import numpy as np
import torch
import warp as wp
from tensordict import TensorDict, TensorDictBase
from torchrl.data import Bounded, Categorical, Composite, Unbounded
from torchrl.envs import EnvBase

from ..kernels.layers import MapSpec, MultiLayerMap
from ..kernels.scene_buffers import DeviceScene
from ..profiling import StageTimer
from ..sim.world import LocomotionSim
from ..terrain.curriculum import commanded_step, curriculum_move, spawn_jitter
from ..terrain.scene import Scene
from . import observations as obs
from . import penetration
from .config import LocomotionEnvConfig
from .delay import DelayBuffer, substep_action_lag
from .graphs import Captured
from .rewards import REWARDS

SHAPE_GROUPS = {"trunk": ("base",), "hip": ("FL_hip", "FR_hip", "RL_hip", "RR_hip")}


def log_uniform(n: int, rng: tuple[float, float], generator: torch.Generator, name: str = "range") -> torch.Tensor:
    """``n`` draws whose log is uniform in ``[log(low), log(high)]`` (on ``generator``'s device); ``name`` (the
    config key) goes into the error on a range with ``low <= 0`` or ``low > high``."""
    lo, hi = float(rng[0]), float(rng[1])
    if not 0 < lo <= hi:
        raise ValueError(f"{name}: a log-uniform draw needs 0 < low <= high, got {tuple(rng)}")
    u = torch.empty(n, device=generator.device).uniform_(math.log(lo), math.log(hi), generator=generator)
    return u.exp_()


def _episode_stats_for(saved: torch.Tensor, saved_names: list[str] | None, names: list[str]) -> torch.Tensor:
    """Saved last-episode statistics (count, then one mean sum per reward term) laid out for this env's terms ``names``:
    terms matched by name (a term added since the save reads 0), so a run resumes after its reward terms changed. A
    checkpoint without names (older) is taken as is when its size fits, else its statistics start over (they are only
    logged, and refresh at the next episode end)."""
    if saved_names is None:
        return saved if saved.numel() == 1 + len(names) else torch.zeros(1 + len(names), dtype=saved.dtype)
    by_name = dict(zip(saved_names, saved[1:].tolist()))
    return torch.tensor([saved[0].item()] + [by_name.get(k, 0.0) for k in names], dtype=saved.dtype)


def random_worlds(n: int, frac: float, rng: torch.Generator) -> torch.Tensor:
    """(N,) bool on ``rng``'s device: ``round(frac * n)`` worlds, drawn once with ``rng``."""
    pick = torch.zeros(n, dtype=torch.bool, device=rng.device)
    pick[torch.randperm(n, device=rng.device, generator=rng)[:round(frac * n)]] = True
    return pick


class LocomotionEnv(EnvBase):
    """N robots, batch_size [N]. Keys: action (N, 12); policy (N, 45), critic (N, 48), map (N, L, nx, ny) heights
    relative to the base [m]; reward (N, 1); done / terminated / truncated (N, 1).

    ``extras`` holds episode statistics of the worlds reset last: ``episode`` {"rew_<term>": mean sum per second},
    ``terrain_level`` (mean row), ``nan_resets`` (total worlds reset for non-finite state); they are kept on the
    device and read (one host sync) only when ``extras`` is.

    Scripted evaluation (``quadwarp.eval.skills``): ``spawn_poses`` (N, 3) of world (x, y, yaw) puts world ``i`` at
    ``spawn_poses[i]`` on every reset (z from the ground under the footprint; no curriculum, no jitter, no random
    yaw), and :meth:`set_commands` fixes the commands from outside (``commands_override``: no resampling).
    """

    def __init__(self, cfg: LocomotionEnvConfig | None = None, scene: Scene | None = None,
                 spawn_poses: np.ndarray | torch.Tensor | None = None):
        cfg = cfg or LocomotionEnvConfig()
        self.reward_terms = cfg.rewards.terms()
        bad = [k for k in self.reward_terms if k not in REWARDS]
        if bad:
            raise KeyError(f"rewards.{bad[0]}: no such function in quadwarp.envs.rewards")
        if cfg.map.source != "ground_truth":  # fail before building the worlds
            from .perceived_map import check_map_config

            check_map_config(cfg.map)
        if scene is None:
            scene = cfg.terrain.layout()
        self.cfg, self.scene = cfg, scene
        n = cfg.num_envs
        self.sim = sim = LocomotionSim(scene, n, cfg.sim)
        dev = sim.torch_device
        super().__init__(device=dev, batch_size=torch.Size([n]))
        self.num_envs = n
        self.step_dt = cfg.sim.physics_dt * cfg.sim.decimation
        self.max_episode_length = int(math.ceil(cfg.terminations.episode_length_s / self.step_dt))
        self.direction_aware = cfg.commands.direction_aware
        self.rng = torch.Generator(device=dev)
        self.rng.manual_seed(cfg.seed)
        f32 = dict(device=dev, dtype=torch.float32)
        z = lambda *s: torch.zeros(*s, **f32)  # noqa: E731
        nj = sim.spec.num_joints

        # robot constants
        self.default_joint_pos = torch.as_tensor(sim.spec.default_joint_pos, **f32)
        lo = torch.as_tensor(sim.model.joint_limit_lower.numpy()[6:6 + nj], **f32)
        hi = torch.as_tensor(sim.model.joint_limit_upper.numpy()[6:6 + nj], **f32)
        mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo) * 0.9
        self.soft_joint_limits = torch.stack([mid - half, mid + half], dim=1)
        """Soft joint limits, 90 % of the MJCF range [rad]. Shape: (12, 2)."""
        self.torque_limit = torch.as_tensor(sim.spec.torque_limit, **f32)
        groups = dict(SHAPE_GROUPS, thigh=sim.spec.thigh_bodies)
        self.shape_groups = {g: torch.as_tensor(sim.body_shape_indices(b), device=dev) for g, b in groups.items()}
        feet = sim.shape_indices(sim.spec.foot_shapes)
        calf = [i for i in sim.body_shape_indices(sim.spec.calf_bodies) if i not in feet]
        self.shape_groups["calf"] = torch.as_tensor(calf, device=dev)
        self.shape_groups["foot"] = torch.as_tensor(feet, device=dev)
        self.feet_idx = self.shape_groups["foot"]
        unknown = [g for g in cfg.terminations.contact_groups if g not in self.shape_groups]
        if unknown:
            raise ValueError(f"env.terminations.contact_groups: unknown group(s) {unknown}; "
                             f"known: {sorted(self.shape_groups)}")
        self._term_contact_idx = torch.cat([self.shape_groups[g] for g in cfg.terminations.contact_groups]
                                           + [torch.zeros(0, dtype=torch.long, device=dev)])  # none: no contact ends

        # state tensors read by observation / reward terms (filled in _refresh_state)
        self.base_pos_w = sim.base_pos
        self.base_quat_w = sim.base_quat
        self.joint_pos, self.joint_vel = sim.joint_pos, sim.joint_vel
        self.base_lin_vel, self.base_ang_vel, self.projected_gravity = z(n, 3), z(n, 3), z(n, 3)
        self.base_yaw, self.base_height, self.heading_error = z(n), z(n), z(n)
        self.fall_height = z(n)
        """Base height above the lowest ground under the trunk's footprint (``lowest_ground``): "base low"."""
        hl, hw = cfg.terminations.low_base_footprint_m
        self._low_base_points = torch.tensor([[0.0, 0.0], [hl, 0.0], [-hl, 0.0], [0.0, hw], [0.0, -hw]], **f32)
        self.joint_acc, self.torques, self.last_joint_vel = z(n, nj), z(n, nj), z(n, nj)
        self.actions, self.prev_actions = z(n, nj), z(n, nj)
        self.commands, self.heading_target = z(n, 3), z(n)
        self.commands_override = False
        """True after :meth:`set_commands`: commands are no longer resampled (direction-aware yaw rates still
        follow ``heading_target``). Set False to resume sampling."""
        self.spawn_poses = None if spawn_poses is None else torch.as_tensor(spawn_poses, **f32).reshape(n, 3)
        """Fixed (x, y, yaw) of each world's reset [m, rad], or None (curriculum spawns). Shape: (N, 3)."""
        self.contact_force_norm = z(n, sim.shapes_per_world)
        self.feet_air_time, self.feet_contact_prev = z(n, 4), torch.zeros(n, 4, dtype=torch.bool, device=dev)
        self.feet_first_contact = torch.zeros(n, 4, dtype=torch.bool, device=dev)
        feet = self.feet_idx.cpu().numpy()
        self._feet_body = torch.as_tensor(sim.shape_body[feet], device=dev)
        self._feet_offset = torch.as_tensor(sim.shape_offset[feet], **f32)
        self.feet_pos_w = z(n, 4, 3)
        self._pen_local, self._pen_body, _ = self._shape_points(sim, sim.penetrable_shapes)
        weighted = [k for k in penetration.TERMS if self.reward_terms[k].weight != 0.0]
        if weighted and not len(self._pen_body):
            raise ValueError(f"env.rewards.{weighted[0]} has a weight but env.sim.penetrable_bodies is empty: the "
                             "penetration rewards measure penetrable bodies only (e.g. env.sim.penetrable_bodies=[base])")
        self.penetration, self.penetration_speed = z(n, len(self._pen_body)), z(n, len(self._pen_body))
        """Depth [m] in the terrain and speed [m/s] of the penetrable bodies' sample points (``sim.penetrable_bodies``;
        none: 0 columns). Shape: (N, P)."""
        trunk = sim.body_shape_indices([sim.spec.base_body]) if self.reward_terms["trunk_clearance"].weight else []
        self._trunk_local, self._trunk_body, self._trunk_radius = self._shape_points(sim, trunk)
        self.trunk_clearance = z(n, len(self._trunk_body))
        """Clearance [m] of the trunk's sample points from the terrain (height field or box), less their shapes'
        ``penetration.shape_radius`` (the head's sphere and cylinder from their surface), with the
        ``trunk_clearance`` reward on (else 0 columns). Shape: (N, P)."""
        self.terminated = torch.zeros(n, dtype=torch.bool, device=dev)
        self.truncated = torch.zeros(n, dtype=torch.bool, device=dev)
        self.episode_length = torch.zeros(n, dtype=torch.long, device=dev)
        self.reward_buf = z(n)
        self._gravity = torch.tensor([0.0, 0.0, -1.0], **f32)
        g = torch.linspace(-0.4, 0.4, 9, **f32)
        self._footprint = torch.stack(torch.meshgrid(g, g, indexing="ij"), dim=-1).reshape(-1, 2)
        """xy offsets [m] covering the robot (0.8 m square) for the spawn height. Shape: (81, 2)."""
        self._episode_sums_t = z(len(self.reward_terms), n)
        self.episode_sums = {k: self._episode_sums_t[i] for i, k in enumerate(self.reward_terms)}
        """Per reward term, the episode's sum so far (rows of one (terms, N) tensor). Shape: (N,)."""
        self._active_rewards = [(REWARDS[k], t.params, t.weight * self.step_dt, self.episode_sums[k])
                                for k, t in self.reward_terms.items() if t.weight != 0.0]
        self._last_episode_stats = z(1 + len(self.reward_terms))
        """Count of the episodes ended at the last reset that ended any, then their mean reward sums per term."""
        self._nan_count = torch.zeros((), dtype=torch.long, device=dev)
        self.timer = StageTimer()
        """Stage timer of ``_step`` / ``_reset`` (physics, maps, observations_rewards); disabled (free) unless a
        profiler swaps in an enabled one (``quadwarp profile``)."""

        # scene on the device: height field for ground heights, map kernel
        hf = scene.heightfield
        self._hf_heights = torch.as_tensor(hf.heights, **f32)
        self._hf_origin, self._hf_res = hf.origin, hf.resolution
        self._hf_extent = hf.extent
        m = cfg.map
        self.map = MultiLayerMap(DeviceScene.from_scene(scene, str(sim.device), m.box_cell_m), n,
                                 MapSpec(tuple(m.size), m.resolution, m.layers))
        self._map_now = self.map.torch()
        self._map_poses_t = wp.to_torch(sim.base_poses_xy_yaw())
        """Torch view of the sim's (x, y, yaw) buffer that the map kernel reads. Shape: (N, 3)."""
        self.perceived_map = None
        """``PerceivedMap`` (LiDAR -> occupancy -> compressor) feeding the map observation when ``map.source`` is
        "compressor"; None for the ground truth."""
        if m.source != "ground_truth":
            from .perceived_map import PerceivedMap

            self.perceived_map = PerceivedMap.from_config(m, self.map.scene, n, self.step_dt, seed=cfg.seed)

        # domain randomisation (Table I); model properties once, latencies and offsets at each reset
        dr, dec = cfg.domain_rand, cfg.sim.decimation
        self.motor_offset = z(n, nj)
        self.kp_scale = torch.ones(n, **f32)
        self.action_lag = torch.zeros(n, dec, dtype=torch.long, device=dev)
        """Per world and physics substep, how many policy steps old the applied action is."""
        self.motor_latency_steps = torch.zeros(n, dtype=torch.long, device=dev)
        """Action latency in physics steps."""
        self.map_latency_steps = torch.zeros(n, dtype=torch.long, device=dev)
        """Map latency in policy steps."""
        max_motor = int(round(dr.motor_latency_s[1] / cfg.sim.physics_dt))
        max_map = int(round(dr.map_latency_s[1] / self.step_dt))
        self.action_buffer = DelayBuffer(max_motor // dec + 2, n, (nj,), device=dev)
        self.map_buffer = DelayBuffer(max_map + 1, n, tuple(self.map.shape[1:]), device=dev)
        self.map_delayed = self.map_buffer.out
        if cfg.map.floor_m is not None and not cfg.map.floor_m < 0:
            raise ValueError(f"env.map.floor_m must be negative (below the base) or null, got {cfg.map.floor_m}")
        self.map_floor_m = cfg.map.floor_m
        self.added_base_mass_kg = z(n)
        self.foot_friction = torch.full((n,), float("nan"), **f32)
        """The feet's friction coefficient per world (nan: the model's, domain randomization off)."""
        if dr.enabled:
            self.added_base_mass_kg.copy_(self._uniform(n, dr.added_base_mass_kg))
            key = "env.domain_rand.friction (friction_log_uniform)"
            self.foot_friction.copy_(log_uniform(n, dr.friction, self.rng, key) if dr.friction_log_uniform
                                     else self._uniform(n, dr.friction))
            sim.set_base_mass_offset(self.added_base_mass_kg)
            sim.set_friction(list(feet), self.foot_friction)
            self.kp_scale.copy_(self._uniform(n, dr.motor_strength))
            sim.set_pd_scale(self.kp_scale)

        # terrain curriculum
        tiles = scene.meta.get("tiles") if isinstance(scene.meta, dict) else None
        self.tiles = tiles
        self.commanded_distance = z(n)
        self.commanded_disp = z(n, 2)  # world-frame integral of the commanded velocity (curriculum.demote_by "net")
        self.spawn_xy = z(n, 2)
        if tiles:
            self.terrain_col = torch.arange(n, device=dev) % tiles["cols"]
            hi_row = min(cfg.curriculum.max_init_level, tiles["rows"] - 1) + 1
            self.terrain_level = torch.randint(0, hi_row, (n,), device=dev, generator=self.rng)
            self._hard = self._hard_worlds(n, tiles["rows"])
            self._hard_level()
            self._tile_origins = torch.as_tensor(scene.spawns, **f32).view(tiles["rows"], tiles["cols"], 3)
            # per tile: the jitter that keeps a robot's spawn off the tile's pits, boxes and walls
            self._tile_jitter = torch.as_tensor(spawn_jitter(tiles["tile_meta"], cfg.curriculum.spawn_jitter_m),
                                                **f32).view(tiles["rows"], tiles["cols"])
        else:
            self.terrain_col = torch.zeros(n, dtype=torch.long, device=dev)
            self.terrain_level = torch.zeros(n, dtype=torch.long, device=dev)
            self._hard = None
            pts = scene.spawns if len(scene.spawns) else np.array([[*_centre(hf), 0.0]], np.float32)
            self._tile_origins = torch.as_tensor(pts, **f32).view(1, -1, 3)
            self._tile_jitter = torch.full(self._tile_origins.shape[:2], cfg.curriculum.spawn_jitter_m, **f32)
            self.terrain_col = torch.arange(n, device=dev) % self._tile_origins.shape[1]

        # preallocated step buffers (static storage, as the CUDA graphs need) and outputs
        self._action_in = z(n, nj)
        self._reset_mask = torch.zeros(n, dtype=torch.bool, device=dev)
        self._finite = torch.ones(n, dtype=torch.bool, device=dev)
        self._bad = torch.zeros(n, dtype=torch.bool, device=dev)
        self._due = torch.zeros(n, dtype=torch.bool, device=dev)
        self._feet_filt = torch.zeros(n, 4, dtype=torch.bool, device=dev)
        self._cmd_draws = z(4, n)
        """Uniform draws of the last command resampling: vx, vy, yaw rate, heading. Shape: (4, N)."""
        self._backward = self._backward_worlds(n)
        self._back_vx = z(n)  # the backward worlds' vx draws, mapped onto [lin_vel_x[0], 0)
        self._policy = z(n, 45)
        self._critic = z(n, 48)
        self._map_obs = z(n, *self.map.shape[1:])
        graph = cfg.cuda_graph
        self._g_actions = Captured(self._apply_actions, dev, graph, name="actions")
        self._g_check = Captured(self._check_finite, dev, graph, name="finite check")
        self._g_state = Captured(self._update_state, dev, graph, name="state")
        self._g_rewards = Captured(self._terminations_rewards, dev, graph, name="rewards")
        self._g_observe = Captured(self._push_map_observe, dev, graph and self.perceived_map is None,
                                   name="observations")
        self._make_specs()
        self._reset_all()

    # ------------------------------------------------------------------------------------------------- specs
    def _make_specs(self) -> None:
        n, c = self.num_envs, self.cfg.clip_actions
        shape_map = tuple(self.map.shape[1:])
        self.observation_spec = Composite(
            policy=Unbounded(shape=(n, 45), device=self.device),
            critic=Unbounded(shape=(n, 48), device=self.device),
            map=Unbounded(shape=(n, *shape_map), device=self.device),
            shape=(n,), device=self.device)
        self.action_spec = Bounded(low=-c, high=c, shape=(n, 12), device=self.device)
        self.reward_spec = Unbounded(shape=(n, 1), device=self.device)
        self.done_spec = Composite(
            done=Categorical(2, shape=(n, 1), dtype=torch.bool, device=self.device),
            terminated=Categorical(2, shape=(n, 1), dtype=torch.bool, device=self.device),
            truncated=Categorical(2, shape=(n, 1), dtype=torch.bool, device=self.device),
            shape=(n,), device=self.device)

    def _set_seed(self, seed: int | None) -> None:
        if seed is not None:
            self.rng.manual_seed(int(seed))

    @property
    def extras(self) -> dict:
        """``episode`` {"rew_<term>": mean sum per second of the episodes ended at the last reset that ended any},
        ``terrain_level`` (mean curriculum row, ``curriculum.hard_fraction`` worlds left out), ``nan_resets`` (worlds
        reset for non-finite state so far)."""
        vals = torch.cat([self._last_episode_stats, self._curriculum_mean_row().reshape(1),
                          self._nan_count.float().reshape(1)]).tolist()  # one host sync
        episode = {} if vals[0] == 0 else {f"rew_{name}": v / self.cfg.terminations.episode_length_s
                                            for name, v in zip(self.episode_sums, vals[1:-2])}
        return {"episode": episode, "terrain_level": vals[-2], "nan_resets": int(vals[-1])}

    def state_dict(self, *args, **kwargs) -> dict:
        """What a checkpoint keeps of the env (``PPOTrainer.save``): curriculum rows, the env's random generator, the
        NaN count and the last episode statistics, plus the terrain's row count and kinds on a curriculum (so that
        ``ppo.init_from`` of this file checks them as it does ``policy.pt``'s). The worlds themselves restart their
        episodes on resume."""
        curriculum = self.curriculum_state() or {"terrain_level": self.terrain_level.cpu()}
        return {**curriculum, "rng": self.rng.get_state(),
                "nan_count": self._nan_count.cpu(), "last_episode_stats": self._last_episode_stats.cpu(),
                "reward_term_names": list(self.reward_terms)}

    def load_state_dict(self, state: dict, *args, **kwargs) -> None:
        """Restore :meth:`state_dict` (same number of worlds); the next reset spawns every world on its restored row."""
        level = torch.as_tensor(state["terrain_level"])
        if level.shape != self.terrain_level.shape:
            raise ValueError(f"env state: {level.shape[0]} worlds saved, this env has {self.num_envs}")
        self.terrain_level.copy_(level)
        self.rng.set_state(state["rng"])
        self._nan_count.copy_(torch.as_tensor(state["nan_count"]))
        self._last_episode_stats.copy_(_episode_stats_for(
            torch.as_tensor(state["last_episode_stats"]), state.get("reward_term_names"), list(self.reward_terms)))
        self.episode_length.zero_()  # the reset that follows moves no world on the curriculum

    @property
    def has_curriculum(self) -> bool:
        """Whether the worlds move between terrain rows (a tiled terrain with ``curriculum.enabled``)."""
        return bool(self.tiles) and self.cfg.curriculum.enabled

    def _hard_worlds(self, n: int, rows: int) -> torch.Tensor | None:
        """(N,) bool: the worlds that ``curriculum.hard_fraction`` takes off the curriculum, or None for none."""
        cur = self.cfg.curriculum
        if cur.hard_fraction <= 0.0:
            return None
        if cur.hard_rows > rows:
            raise ValueError(f"env.curriculum.hard_rows is {cur.hard_rows}, the terrain has only {rows} rows")
        return random_worlds(n, cur.hard_fraction, self.rng)

    def _with_hard_rows(self, level: torch.Tensor) -> torch.Tensor:
        """``level`` (N,) with every ``hard_fraction`` world on a fresh draw of the last ``hard_rows`` rows."""
        if self._hard is None:
            return level
        rows, k = self.tiles["rows"], self.cfg.curriculum.hard_rows
        row = torch.randint(rows - k, rows, level.shape, device=self.device, generator=self.rng)
        return torch.where(self._hard, row, level)

    def _hard_level(self) -> None:
        """Put every ``hard_fraction`` world on a random one of the last ``hard_rows`` rows."""
        self.terrain_level.copy_(self._with_hard_rows(self.terrain_level))

    def _curriculum_mean_row(self) -> torch.Tensor:
        """The mean row of the worlds on the curriculum (the ``hard_fraction`` ones left out; no host sync)."""
        level = self.terrain_level.float()
        if self._hard is None:
            return level.mean()
        keep = (~self._hard).float()
        return (level * keep).sum() / keep.sum().clamp(min=1.0)

    def curriculum_state(self) -> dict | None:
        """The curriculum rows alone (``policy.pt`` keeps them, so that a new run started from it with
        ``ppo.init_from`` goes on where this one was), or None on a terrain without a curriculum."""
        if not self.has_curriculum:
            return None
        return {"terrain_level": self.terrain_level.cpu(), "rows": int(self.tiles["rows"]),
                "kinds": list(self.cfg.terrain.kinds)}

    def load_curriculum_state(self, state: dict) -> None:
        """Put the worlds on the rows of :meth:`curriculum_state` (from another number of worlds: the saved rows in
        turn); the next reset spawns them there."""
        if not self.has_curriculum:
            raise ValueError("curriculum state: this env has no terrain curriculum")
        level = torch.as_tensor(state["terrain_level"], dtype=torch.long).flatten()
        rows = int(self.tiles["rows"])
        kinds = list(self.cfg.terrain.kinds)
        if "kinds" in state and list(state["kinds"]) != kinds:
            raise ValueError(f"curriculum state: saved on terrain {list(state['kinds'])}, this one is {kinds}")
        if "rows" in state and int(state["rows"]) != rows:
            raise ValueError(f"curriculum state: saved for a terrain of {int(state['rows'])} rows, this one has {rows}")
        if level.numel() == 0 or int(level.min()) < 0 or int(level.max()) >= rows:
            raise ValueError(f"curriculum state: rows must lie in [0, {rows - 1}]")
        self.terrain_level.copy_(level[torch.arange(self.num_envs) % level.numel()].to(self.device))
        self._hard_level()
        self.episode_length.zero_()  # the reset that follows moves no world on the curriculum

    @property
    def diverged(self) -> torch.Tensor:
        """Worlds the last step found diverged (non-finite or runaway state), (N,) bool: reported truncated and
        reset, their positions that step meaningless (evaluations count them as "diverged", not as moves)."""
        return self._bad

    @property
    def nan_resets(self) -> int:
        """Worlds reported truncated (and reset) because their state went non-finite, so far (reads the device)."""
        return int(self._nan_count)

    # ------------------------------------------------------------------------------------------------- helpers
    def randomization(self) -> dict[str, torch.Tensor]:
        """Each world's Table I draws for its current episode, (N,) each: foot friction, added base mass [kg], motor
        strength, motor and map latency [s] and the mean |motor offset| [rad]; empty with domain randomization off.
        Latencies and offsets are drawn again at each reset, the others once."""
        if not self.cfg.domain_rand.enabled:
            return {}
        return {"friction": self.foot_friction, "added_base_mass_kg": self.added_base_mass_kg,
                "motor_strength": self.kp_scale,
                "motor_latency_s": self.motor_latency_steps.float() * self.cfg.sim.physics_dt,
                "map_latency_s": self.map_latency_steps.float() * self.step_dt,
                "motor_offset_rad": self.motor_offset.abs().mean(1)}

    def _uniform(self, n: int, rng: tuple[float, float], *shape: int) -> torch.Tensor:
        return torch.empty(n, *shape, device=self.device).uniform_(float(rng[0]), float(rng[1]), generator=self.rng)

    def ground_height(self, x: torch.Tensor, y: torch.Tensor, conservative: bool = False) -> torch.Tensor:
        """Ground height under world points [m]: bilinear in the height field samples (the max of the 4 corners
        when ``conservative``); the scene's void z outside the field."""
        h = self._hf_heights
        nx, ny = h.shape
        # a diverged world's NaN position reads as outside the field (its state is discarded at the reset)
        u = ((x - self._hf_origin[0]) / self._hf_res).nan_to_num(nan=-1.0)
        v = ((y - self._hf_origin[1]) / self._hf_res).nan_to_num(nan=-1.0)
        inside = (u >= 0) & (v >= 0) & (u <= nx - 1) & (v <= ny - 1)
        i = u.floor().clamp(0, nx - 2).long()
        j = v.floor().clamp(0, ny - 2).long()
        fu, fv = (u - i).clamp(0, 1), (v - j).clamp(0, 1)
        h00, h10, h01, h11 = h[i, j], h[i + 1, j], h[i, j + 1], h[i + 1, j + 1]
        if conservative:
            z = torch.maximum(torch.maximum(h00, h10), torch.maximum(h01, h11))
        else:
            z = (1 - fu) * (1 - fv) * h00 + fu * (1 - fv) * h10 + (1 - fu) * fv * h01 + fu * fv * h11
        return torch.where(inside, z, torch.full_like(z, self.scene.void_z))

    def footprint_ground(self, xy: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
        """The ground [m] (N, 5) under bases at ``xy`` (N, 2) heading ``yaw`` (N,): at the centre (column 0) and at
        the front, back and side points of the footprint ``terminations.low_base_footprint_m``."""
        c, s = torch.cos(yaw)[:, None], torch.sin(yaw)[:, None]
        fx, fy = self._low_base_points[:, 0], self._low_base_points[:, 1]
        return self.ground_height(xy[:, :1] + c * fx - s * fy, xy[:, 1:] + s * fx + c * fy)

    def lowest_ground(self, xy: torch.Tensor, yaw: torch.Tensor) -> torch.Tensor:
        """The lowest ground [m] (N,) under the footprint of bases at ``xy`` heading ``yaw``: "base low" measures
        from it."""
        return self.footprint_ground(xy, yaw).amin(1)

    def _shape_points(self, sim: LocomotionSim, shapes) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Sample points (P, 3) of robot ``shapes`` (per-world indices) in their bodies' frames, those bodies (P,) and
        the least distance from each point to its shape's surface (P,) [m] (``penetration.shape_radius``)."""
        import newton

        m, pts, bodies, radii = sim.model, [], [], []
        types, scale, xf = m.shape_type.numpy(), m.shape_scale.numpy(), m.shape_transform.numpy()
        for i in shapes:  # world 0's robot shapes are the model's first
            kind = newton.GeoType(int(types[i])).name.lower()
            p = penetration.shape_points(kind == "box", scale[i], xf[i, :3], xf[i, 3:7])
            pts.append(p)
            bodies += [int(sim.shape_body[i])] * len(p)
            radii += [penetration.shape_radius(kind, scale[i])] * len(p)
        dev = self.device
        local = torch.as_tensor(np.concatenate(pts) if pts else np.zeros((0, 3), np.float32), device=dev)
        return (local, torch.as_tensor(bodies, dtype=torch.long, device=dev),
                torch.as_tensor(radii, dtype=torch.float32, device=dev))

    def _refresh_penetration(self) -> None:
        """``penetration`` and ``penetration_speed`` from the bodies' poses, the height field and the placed boxes."""
        pts, speed = penetration.points_world(self.sim.body_q, self.sim.body_qd, self._pen_local, self._pen_body)
        depth = penetration.heightfield_depth(pts, self.ground_height(pts[..., 0], pts[..., 1]))
        self.penetration.copy_(torch.maximum(depth, penetration.box_depth(pts, *self.sim.placed_boxes())))
        self.penetration_speed.copy_(speed)

    def _refresh_trunk_clearance(self) -> None:
        """``trunk_clearance`` from the trunk's pose, the height field and the placed boxes (from shape surfaces)."""
        pts, _ = penetration.points_world(self.sim.body_q, self.sim.body_qd, self._trunk_local, self._trunk_body)
        boxes = penetration.box_distance(pts, *self.sim.placed_boxes())
        self.trunk_clearance.copy_(penetration.clearance(pts, self.ground_height(pts[..., 0], pts[..., 1]), boxes))
        self.trunk_clearance.sub_(self._trunk_radius)

    def _refresh_state(self) -> None:
        """Base-frame velocities, gravity, heading, heights and contacts from the sim's views."""
        q = self.base_quat_w
        self.base_lin_vel.copy_(obs.quat_rotate_inverse(q, self.sim.base_lin_vel_w))
        self.base_ang_vel.copy_(obs.quat_rotate_inverse(q, self.sim.base_ang_vel_w))
        self.projected_gravity.copy_(obs.quat_rotate_inverse(q, self._gravity.expand_as(self.base_lin_vel)))
        self.base_yaw.copy_(obs.quat_yaw(q))
        p = self.base_pos_w
        ground = self.footprint_ground(p[:, :2], self.base_yaw)  # one lookup for both heights
        self.base_height.copy_(p[:, 2] - ground[:, 0])
        self.fall_height.copy_(p[:, 2] - ground.amin(1))
        torch.norm(self.sim.shape_force, dim=-1, out=self.contact_force_norm)
        calf = self.sim.body_q[:, self._feet_body]  # (N, 4, 7): the poses of the bodies carrying the feet
        self.feet_pos_w.copy_(calf[..., :3] + obs.quat_rotate(calf[..., 3:], self._feet_offset.expand_as(
            self.feet_pos_w)))
        if len(self._pen_body):
            self._refresh_penetration()
        if len(self._trunk_body):
            self._refresh_trunk_clearance()

    def _resample_every(self) -> int:
        return max(1, int(round(self.cfg.commands.resampling_time_s / self.step_dt)))

    def _update_commands(self, mask: torch.Tensor) -> None:
        """Resample the commands of the worlds in ``mask`` (unless ``commands_override``), then derive
        direction-aware yaw rates."""
        if self.commands_override:
            mask = torch.zeros_like(mask)
        else:
            self._draw_commands()
        self._apply_commands(mask)

    def _backward_worlds(self, n: int) -> torch.Tensor | None:
        """(N,) bool: the worlds whose forward command ``commands.backward_fraction`` keeps backwards, or None. Drawn
        on a generator of its own (seeded with ``env.seed``): the env's stream, which the domain randomization and
        the spawns draw from, stays the same whatever the fraction, so an evaluation's lanes (whose commands are set
        from outside) draw the same robots for a policy trained with it as for one trained without."""
        frac = self.cfg.commands.backward_fraction
        if frac <= 0.0:
            return None
        return random_worlds(n, frac, torch.Generator(device=self.device).manual_seed(int(self.cfg.seed)))

    def _draw_commands(self) -> None:
        """Fresh uniform draws for every world into ``_cmd_draws`` (eager: it uses the env's generator); the
        ``backward_fraction`` worlds' vx draw from [lo, hi) maps onto [lo, 0): lo * (vx - lo) / (hi - lo)."""
        c = self.cfg.commands
        for row, (lo, hi) in zip(self._cmd_draws, (c.lin_vel_x, c.lin_vel_y, c.ang_vel_z, c.heading)):
            row.uniform_(float(lo), float(hi), generator=self.rng)
        if self._backward is not None:
            lo, hi = (float(v) for v in c.lin_vel_x)
            vx = self._cmd_draws[0]
            self._back_vx.copy_(vx).sub_(lo).mul_(lo / (hi - lo))
            torch.where(self._backward, self._back_vx, vx, out=vx)

    def _apply_commands(self, mask: torch.Tensor) -> None:
        """Worlds in ``mask`` take the last draws as their commands (|v_xy| below ``min_lin_vel`` -> 0) and heading
        target; then every world's direction-aware yaw rate follows its heading error. No host sync."""
        c = self.cfg.commands
        new = self._cmd_draws[:3].t()
        small = torch.norm(new[:, :2], dim=1) < c.min_lin_vel
        new = torch.cat([new[:, :2] * (~small).float()[:, None], new[:, 2:]], dim=1)
        self.commands.copy_(torch.where(mask[:, None], new, self.commands))
        self.heading_target.copy_(torch.where(mask, self._cmd_draws[3], self.heading_target))
        if self.direction_aware:
            self.heading_error.copy_(obs.wrap_angle(self.base_yaw - self.heading_target))
            lo, hi = c.ang_vel_z
            self.commands[:, 2] = (-c.heading_stiffness * self.heading_error).clamp(lo, hi)

    def set_commands(self, lin_vel_xy: torch.Tensor, heading: torch.Tensor | None = None,
                     yaw_rate: torch.Tensor | None = None) -> None:
        """Fix the commands of every world from outside and stop resampling (``commands_override``).

        ``lin_vel_xy`` (N, 2) base-frame velocity [m/s]; ``heading`` (N,) target yaw, world frame [rad] (direction-
        aware: the yaw rate follows it, from the next step on); ``yaw_rate`` (N,) [rad/s] (not direction-aware).
        Scalars or shorter shapes broadcast; None keeps the current value.
        """
        n, f32 = self.num_envs, dict(device=self.device, dtype=torch.float32)
        self.commands_override = True
        self.commands[:, :2] = torch.as_tensor(lin_vel_xy, **f32).expand(n, 2)
        if heading is not None:
            self.heading_target.copy_(torch.as_tensor(heading, **f32).expand(n))
        if yaw_rate is not None and not self.direction_aware:
            self.commands[:, 2] = torch.as_tensor(yaw_rate, **f32).expand(n)
        if self.direction_aware:
            self._apply_commands(torch.zeros(n, dtype=torch.bool, device=self.device))

    def termination_causes(self, worlds: list[int]) -> list[str]:
        """Why each of ``worlds`` meets a termination condition in the state the last step left (read before a
        reset): the contact groups over the threshold ("thigh contact"), "tilted" (gravity), "base low"; joined with
        " + ", "" where none holds. For evaluations (it syncs with the host), not the training loop."""
        t = self.cfg.terminations
        idx = torch.as_tensor(worlds, dtype=torch.long, device=self.device)
        flags = [(f"{g} contact", (self.contact_force_norm[idx][:, self.shape_groups[g]] > t.contact_threshold_n)
                  .any(1)) for g in t.contact_groups]
        flags += [("tilted", self.projected_gravity[idx, 2] > t.max_gravity_z),
                  ("base low", self.fall_height[idx] < t.min_base_height_m)]
        if t.min_base_z_m is not None:
            flags.append(("base below z", self.base_pos_w[idx, 2] < t.min_base_z_m))
        hold = torch.stack([f for _, f in flags], 1).cpu().tolist()
        return [" + ".join(name for (name, _), h in zip(flags, row) if h) for row in hold]

    def _observations(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """Policy (N, 45), critic (N, 48) and map (N, L, nx, ny) observations, as new tensors."""
        policy = torch.cat([f(self) for f in obs.POLICY_TERMS], dim=-1)
        return policy, torch.cat([policy, self.base_lin_vel], dim=-1), obs.height_map(self)

    def _observation_td(self, policy: torch.Tensor, critic: torch.Tensor, map_obs: torch.Tensor) -> TensorDict:
        # tensors of their own (TorchRL keeps the returned ones across steps); the attributes point at the latest
        self._policy, self._critic, self._map_obs = policy, critic, map_obs
        return TensorDict({"policy": policy, "critic": critic, "map": map_obs}, batch_size=self.batch_size,
                          device=self.device)

    def _compute_observations(self) -> TensorDict:
        return self._observation_td(*self._observations())

    def _compute_map(self, fresh: torch.Tensor | None = None, advance: bool = True) -> torch.Tensor:
        """This step's map at the current poses (the ground truth, or what LiDAR + compressor make of it)."""
        self.map(self._map_poses())
        if self.perceived_map is not None:  # what the robot's LiDAR + compressor see instead of the ground truth
            return self.perceived_map.update(self.base_pos_w, self.base_quat_w, fresh, advance=advance)
        return self._map_now

    def _update_map(self, fresh: torch.Tensor | None = None, push: bool = True) -> None:
        """Compute the maps at the current poses, push them into the latency ring (worlds in ``fresh`` get their whole
        history overwritten, as after a reset) and read each world's delayed map into ``map_delayed``."""
        now = self._compute_map(fresh, advance=push)
        if push:
            self.map_buffer.push(now)
        if fresh is not None:  # a masked write: nothing changes for an empty mask
            self.map_buffer.fill(fresh, now)
        self.map_buffer.get(self.map_latency_steps)

    def _push_map_observe(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The ground-truth map computed last into the latency ring, then the step's observations (graph-safe)."""
        self.map_buffer.push(self._map_now)
        self.map_buffer.get(self.map_latency_steps)
        return self._masked_observations()

    def _masked_observations(self) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """The observations with the rows of non-finite worlds zeroed (they are truncated and reset next)."""
        observed = self._observations()
        for t in observed:
            t.masked_fill_(self._bad.view(-1, *([1] * (t.dim() - 1))), 0.0)
        return observed

    def _map_poses(self):
        """The bases' (x, y, yaw) for the map kernel, non-finite values zeroed (a diverged world's map is unused)."""
        poses = self.sim.base_poses_xy_yaw()
        self._map_poses_t.nan_to_num_(nan=0.0, posinf=0.0, neginf=0.0)
        return poses

    # ------------------------------------------------------------------------------------------------- reset
    def curriculum_commanded(self) -> torch.Tensor:
        """(N,) what each world's displacement is held against for going down a row (``curriculum.demote_by``): the
        commanded path length, or the norm of the commanded displacement."""
        if self.cfg.curriculum.demote_by == "net":
            return torch.linalg.vector_norm(self.commanded_disp, dim=1)
        return self.commanded_distance

    def curriculum_moves(self) -> torch.Tensor:
        """(N,) the row change (+1, 0, -1: ``curriculum_move``) each world's episode would get if it ended now."""
        dist = torch.norm(self.base_pos_w[:, :2] - self.spawn_xy, dim=1)
        return curriculum_move(dist, self.curriculum_commanded(), self.tiles["tile_size_m"])

    def _update_curriculum(self, done: torch.Tensor) -> None:
        """Move the worlds in ``done`` (ending an episode) up or down a row (masked: no host sync)."""
        if not self.has_curriculum:
            return
        level = self.terrain_level + self.curriculum_moves()
        rows = self.tiles["rows"]
        wrap = torch.randint(0, rows, level.shape, device=self.device, generator=self.rng)
        level = torch.where(level >= rows, wrap, level.clamp(min=0))
        level = self._with_hard_rows(level)  # off the curriculum: a fresh draw of the last rows for every episode
        self.terrain_level.copy_(torch.where(done, level, self.terrain_level))

    def _reset_worlds(self, mask: torch.Tensor) -> None:
        """Reset the worlds in ``mask`` (N,) bool: curriculum, spawn, latencies, offsets, buffers, commands."""
        n, dr, dec = self.num_envs, self.cfg.domain_rand, self.cfg.sim.decimation
        # statistics of the ending episodes stay on the device (``extras`` reads them): no host sync here
        ended = mask & (self.episode_length > 0)
        k = ended.float().sum()
        stats = torch.stack([k] + [(s * ended).sum() / k for s in self.episode_sums.values()])
        self._last_episode_stats.copy_(torch.where(k > 0, stats, self._last_episode_stats))
        self._update_curriculum(ended)
        if not self.has_curriculum:
            self.terrain_level.copy_(torch.where(
                mask, torch.randint(0, self._tile_origins.shape[0], (n,), device=self.device, generator=self.rng),
                self.terrain_level))
        self._episode_sums_t.masked_fill_(mask[None], 0.0)

        origin = self._tile_origins[self.terrain_level, self.terrain_col]
        jit = self._tile_jitter[self.terrain_level, self.terrain_col]
        xy = origin[:, :2] + self._uniform(n, (-1.0, 1.0), 2) * jit[:, None]
        if self.spawn_poses is not None:
            xy = self.spawn_poses[:, :2].clone()
        # highest ground under the robot's footprint, so no leg starts inside a stair riser
        fx = xy[:, 0, None] + self._footprint[None, :, 0]
        fy = xy[:, 1, None] + self._footprint[None, :, 1]
        self.sim.place_boxes(mask, xy)  # each world's box shapes: the scene boxes nearest its spawn
        ground = self.sim.box_ground_height(fx, fy, self.ground_height(fx, fy, conservative=True)).amax(dim=1)
        z = ground + self.sim.spec.base_height + 0.02
        yaw = self._uniform(n, (-math.pi, math.pi))
        if self.spawn_poses is not None:
            yaw = self.spawn_poses[:, 2].clone()
        pose = torch.cat([xy, z[:, None], yaw[:, None]], dim=1)
        self.sim.reset_worlds(mask, pose, self.default_joint_pos.expand(n, -1))
        self.spawn_xy.copy_(torch.where(mask[:, None], xy, self.spawn_xy))
        self.commanded_distance.masked_fill_(mask, 0.0)
        self.commanded_disp.masked_fill_(mask[:, None], 0.0)

        if dr.enabled:
            self.motor_offset.copy_(torch.where(mask[:, None], self._uniform(n, dr.motor_offset_rad, 12),
                                                self.motor_offset))
            lat = torch.round(self._uniform(n, dr.motor_latency_s) / self.cfg.sim.physics_dt).long()
            self.motor_latency_steps.copy_(torch.where(mask, lat, self.motor_latency_steps))
            mlat = torch.round(self._uniform(n, dr.map_latency_s) / self.step_dt).long()
            self.map_latency_steps.copy_(torch.where(mask, mlat, self.map_latency_steps))
        self.action_lag.copy_(substep_action_lag(self.motor_latency_steps, dec))

        zero = torch.zeros_like(self.actions)
        self.action_buffer.fill(mask, zero)
        for t in (self.actions, self.prev_actions, self.last_joint_vel, self.joint_acc, self.torques,
                  self.feet_air_time):
            t.masked_fill_(mask[:, None], 0.0)
        self.feet_contact_prev.masked_fill_(mask[:, None], False)
        self.feet_first_contact.masked_fill_(mask[:, None], False)
        self.episode_length.masked_fill_(mask, 0)
        self._refresh_state()
        self._update_commands(mask)

    def _reset_all(self) -> None:
        mask = torch.ones(self.num_envs, dtype=torch.bool, device=self.device)
        self._reset_worlds(mask)
        self._update_map(fresh=mask, push=False)

    def _reset(self, tensordict: TensorDictBase | None = None, **kwargs) -> TensorDictBase:
        if tensordict is not None and "_reset" in tensordict.keys():
            self._reset_mask.copy_(tensordict.get("_reset").reshape(self.num_envs))
        else:
            self._reset_mask.fill_(True)
        return self._reset_masked(self._reset_mask)

    def _reset_masked(self, mask: torch.Tensor) -> TensorDict:
        """Reset the worlds in ``mask`` (masked writes: an empty mask changes nothing); every world's observations."""
        with self.timer.stage("observations_rewards"):
            self._reset_worlds(mask)
            # the other worlds' map history is left as it was; the LiDAR + compressor path (slow, and syncing
            # anyway) skips the refresh when no world is reset
            if self.perceived_map is None or bool(mask.any()):
                self._update_map(fresh=mask, push=False)
            td = self._compute_observations()
            for key in ("terminated", "truncated", "done"):
                td.set(key, torch.zeros(self.num_envs, 1, dtype=torch.bool, device=self.device))
        return td

    def maybe_reset(self, tensordict: TensorDictBase) -> TensorDictBase:
        """TorchRL's ``maybe_reset`` (reset the done worlds after a step) without its host syncs: the reset runs on every
        call with the done mask, and every world's observation and done flags are written into ``tensordict``."""
        self._reset_mask.copy_(tensordict.get("done").reshape(self.num_envs))
        return tensordict.update(self._reset_masked(self._reset_mask))

    # ------------------------------------------------------------------------------------------------- step
    def _step(self, tensordict: TensorDictBase) -> TensorDictBase:
        with self.timer.stage("physics"):
            self._action_in.copy_(tensordict.get("action"))
            self._g_actions()
            self.sim.step()

        with self.timer.stage("observations_rewards"):
            self._g_check()
            self._g_state()
            if self.commands_override:
                self._due.zero_()
            else:  # draws for every world; the due ones take them (no host sync to ask which)
                self._draw_commands()
            reward = self._g_rewards()

        with self.timer.stage("maps"):
            if self.perceived_map is not None:
                self._update_map()
            else:
                self.map(self._map_poses())
        with self.timer.stage("observations_rewards"):
            if self.perceived_map is not None:
                observed = self._masked_observations()
            else:
                observed = self._g_observe()
                if self._g_observe.graph is not None:  # graph outputs are refilled in place by the next replay
                    observed = tuple(t.clone() for t in observed)
            if self._g_rewards.graph is not None:
                reward = reward.clone()
            self.reward_buf = reward
            out_td = self._observation_td(*observed)
            out_td.set("reward", reward.unsqueeze(-1))
            out_td.set("terminated", self.terminated.clone().unsqueeze(-1))
            out_td.set("truncated", self.truncated.clone().unsqueeze(-1))
            out_td.set("done", (self.terminated | self.truncated).unsqueeze(-1))
        return out_td

    # step stages (graph-safe: in-place writes to static buffers, no host syncs, no random draws)
    def _apply_actions(self) -> None:
        """Clipped actions into the latency ring, each substep's delayed PD target into the sim."""
        cfg, sim = self.cfg, self.sim
        self.prev_actions.copy_(self.actions)
        torch.clamp(self._action_in, -cfg.clip_actions, cfg.clip_actions, out=self.actions)
        self.action_buffer.push(self.actions)
        for j in range(cfg.sim.decimation):
            delayed = self.action_buffer.get(self.action_lag[:, j])
            torch.add(self.default_joint_pos + self.motor_offset, delayed, alpha=cfg.action_scale,
                      out=sim.substep_targets[j])
        self.last_joint_vel.copy_(self.joint_vel)

    def _check_finite(self) -> None:
        """``_finite`` / ``_bad`` per world (non-finite or diverged state, counted into ``_nan_count``) and ``_due``
        (commands due after this step, none for a world whose episode times out with it)."""
        sim, v = self.sim, self.cfg.terminations.diverged_speed
        # NaN compares False: a non-finite velocity fails its bound, as a non-finite pose fails isfinite
        torch.logical_and(torch.isfinite(sim.body_q[:, 0]).all(1) & (sim.body_qd[:, 0].abs() < v).all(1),
                          torch.isfinite(self.joint_pos).all(1) & (self.joint_vel.abs() < 10.0 * v).all(1),
                          out=self._finite)
        torch.logical_not(self._finite, out=self._bad)
        self._nan_count += self._bad.sum()
        torch.eq((self.episode_length + 1) % self._resample_every(), 0, out=self._due)
        # not at a time-out: a world's final observation keeps the command it was tracking. Otherwise, with the
        # resampling time dividing the episode length (10 s into 20 s), every time-out showed a fresh command, and
        # the value of that final observation (what a truncation bootstraps from) averaged 0.45 below the step's
        # own, over 20x a mean TD error (experiments/truncation_values.py, results/truncation_values_cpu/)
        self._due &= (self.episode_length + 1) < self.max_episode_length

    def _update_state(self) -> None:
        """Episode lengths, base-frame state, joint accelerations, torques, foot contacts and air times."""
        sim = self.sim
        self.episode_length += 1
        self._refresh_state()
        self.joint_acc.copy_((self.joint_vel - self.last_joint_vel) / self.step_dt)
        target = sim.substep_targets[-1]
        kp = (sim.spec.kp * self.kp_scale)[:, None]
        kd = (sim.spec.kd * self.kp_scale)[:, None]
        self.torques.copy_(torch.clamp(kp * (target - self.joint_pos) - kd * self.joint_vel,
                                       -self.torque_limit, self.torque_limit))
        contact = self.contact_force_norm[:, self.feet_idx] > 1.0
        torch.logical_or(contact, self.feet_contact_prev, out=self._feet_filt)
        self.feet_first_contact.copy_((self.feet_air_time > 0) & self._feet_filt)
        self.feet_air_time += self.step_dt
        self.feet_contact_prev.copy_(contact)
        self.commanded_distance += torch.norm(self.commands[:, :2], dim=1) * self.step_dt
        if self.cfg.curriculum.demote_by == "net":  # only that rule reads it
            self.commanded_disp += commanded_step(self.commands[:, :2], self.base_yaw, self.step_dt)

    def _terminations_rewards(self) -> torch.Tensor:
        """Commands of the due worlds (from the draws made before), terminations, the reward (N,) and episode sums."""
        self._apply_commands(self._due)
        t = self.cfg.terminations
        contact_term = (self.contact_force_norm[:, self._term_contact_idx] > t.contact_threshold_n).any(1)
        fall = (self.projected_gravity[:, 2] > t.max_gravity_z) | (self.fall_height < t.min_base_height_m)
        if t.min_base_z_m is not None:
            fall |= self.base_pos_w[:, 2] < t.min_base_z_m
        x0, y0, x1, y1 = self._hf_extent
        m = t.terrain_margin_m
        p = self.base_pos_w
        out = (p[:, 0] < x0 + m) | (p[:, 0] > x1 - m) | (p[:, 1] < y0 + m) | (p[:, 1] > y1 - m)
        self.terminated.copy_((contact_term | fall) & self._finite)
        self.truncated.copy_((self.episode_length >= self.max_episode_length) | out | self._bad)

        reward = torch.zeros_like(self.reward_buf)
        for fn, params, scale, ep_sum in self._active_rewards:
            r = torch.mul(fn(self, **params), scale)
            r.nan_to_num_(nan=0.0, posinf=0.0, neginf=0.0)  # r is ours (the term's output is left as it was)
            reward += r
            ep_sum += r
        reward.masked_fill_(self._bad, 0.0)
        self.feet_air_time.masked_fill_(self._feet_filt, 0.0)  # air times are >= 0: the same as * (~filt)
        return reward


def _centre(hf) -> tuple[float, float]:
    x0, y0, x1, y1 = hf.extent
    return 0.5 * (x0 + x1), 0.5 * (y0 + y1)
