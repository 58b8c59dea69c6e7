"""``LocomotionEnvConfig``: the schema of configs/locomotion/*.yaml (YAML keys mirror these fields)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from ..sim.world import SimConfig


@dataclass
class CommandsConfig:
    """Velocity commands (base frame) and, when direction-aware, target headings."""

    resampling_time_s: float = 10.0
    """A world's command is resampled every this many seconds [s]."""
    lin_vel_x: tuple[float, float] = (-1.0, 1.0)
    """Range of the forward velocity command [m/s]."""
    lin_vel_y: tuple[float, float] = (-0.5, 0.5)
    """Range of the lateral velocity command [m/s]."""
    ang_vel_z: tuple[float, float] = (-1.0, 1.0)
    """Range (and clip) of the yaw-rate command [rad/s]."""
    heading: tuple[float, float] = (-math.pi, math.pi)
    """Range of the sampled target yaw, world frame [rad] (direction-aware only)."""
    direction_aware: bool = True
    """Paper eq. 3: sample target yaws, derive the yaw rate as heading_stiffness * wrapped(target - yaw), and
    scale linear tracking by (cos(theta_error) + 1) / 2. False: sample yaw rates, plain tracking ("w/o WVR")."""
    heading_stiffness: float = 0.5
    """lambda of paper eq. 3: yaw-rate command per rad of heading error [1/s]."""
    min_lin_vel: float = 0.2
    """xy commands shorter than this are set to zero (standing) [m/s]."""
    backward_fraction: float = 0.0
    """Share of the worlds (drawn once, with the env's generator) whose forward command is always backwards: their
    draws of ``lin_vel_x`` map onto [lin_vel_x[0], 0), so that they meet every wall of a climb tile backwards
    (Climb-Back's backward climb; ``quadwarp eval rows --commands backward``); 0: none."""

    def __post_init__(self):
        if not 0.0 <= self.backward_fraction <= 1.0:
            raise ValueError(f"env.commands.backward_fraction must lie in [0, 1], got {self.backward_fraction!r}")
        if self.backward_fraction > 0.0 and not self.lin_vel_x[0] < 0.0 < self.lin_vel_x[1]:
            raise ValueError("env.commands.backward_fraction needs lin_vel_x to span backwards and forwards "
                             f"(lo < 0 < hi), got {list(self.lin_vel_x)!r}")


@dataclass
class RewardTerm:
    """One reward term of ``quadwarp.envs.rewards``, by name, with its weight and parameters."""

    weight: float = 0.0
    """Weight per second (the env multiplies by the policy step)."""
    params: dict[str, Any] = field(default_factory=dict)
    """Keyword arguments of the term function."""


def _term(weight: float, **params: Any) -> Any:
    return field(default_factory=lambda: RewardTerm(weight, dict(params)))


@dataclass
class RewardsConfig:
    """The reward terms: one field per function of ``quadwarp.envs.rewards`` (same name); weight 0 turns a term off.

    Defaults: legged_gym / unitree_rl_gym Go2 weights, with the paper's direction-aware linear tracking. An override
    of a term's ``params`` replaces that term's whole params mapping.
    """

    track_lin_vel_xy: RewardTerm = _term(1.0, sigma=0.25)
    """Linear velocity tracking, direction-aware per ``commands.direction_aware`` (paper eq. 3)."""
    track_ang_vel_z: RewardTerm = _term(0.5, sigma=0.25)
    """Yaw-rate tracking."""
    lin_vel_z: RewardTerm = _term(-2.0)
    """Vertical base velocity penalty."""
    ang_vel_xy: RewardTerm = _term(-0.05)
    """Roll and pitch rate penalty."""
    flat_orientation: RewardTerm = _term(-0.2)
    """Tilt penalty (projected gravity xy)."""
    base_height: RewardTerm = _term(-1.0, target=0.3)
    """Base height above ground penalty."""
    torques: RewardTerm = _term(-2.0e-4)
    """Joint torque penalty."""
    joint_acc: RewardTerm = _term(-2.5e-7)
    """Joint acceleration penalty."""
    action_rate: RewardTerm = _term(-0.01)
    """Action change penalty."""
    joint_pos_limits: RewardTerm = _term(-10.0)
    """Soft joint limit penalty."""
    collision: RewardTerm = _term(-1.0, groups=["trunk", "thigh", "calf"], threshold=1.0)
    """Contacts of trunk, thighs and shins."""
    feet_air_time: RewardTerm = _term(1.0, threshold=0.5)
    """Long steps."""
    feet_in_pit: RewardTerm = _term(0.0, below_m=0.03, threshold=1.0)
    """Feet on a pit's floor or walls (gap tiles: ground at z = 0); off by default, on for leaping."""
    stall: RewardTerm = _term(0.0, min_command=0.2, ratio=0.25)
    """Not moving along a command to go; off by default, on for the specialists."""
    penetration_depth: RewardTerm = _term(0.0, speed_floor=1e-3)
    """Penetrable bodies' depth in the terrain times (speed + floor) (``sim.penetrable_bodies``); off by default."""
    penetration_volume: RewardTerm = _term(0.0, speed_floor=1e-3)
    """Penetrable bodies' points inside the terrain times (speed + floor); off by default."""
    trunk_clearance: RewardTerm = _term(0.0, margin=0.1)
    """The trunk's sample points closer than ``margin`` to the terrain, summed shortfall; off by default."""
    termination: RewardTerm = _term(0.0)
    """Penalty on terminated (not truncated) episodes."""

    def terms(self) -> dict[str, RewardTerm]:
        """The terms by name, in field order."""
        return {f.name: getattr(self, f.name) for f in fields(self)}


@dataclass
class DomainRandConfig:
    """Randomisation ranges of paper Table I (uniform)."""

    enabled: bool = True
    """False: every world gets the nominal values and zero latency."""
    added_base_mass_kg: tuple[float, float] = (-2.0, 2.0)
    """Mass added to the trunk, per world, sampled once at start [kg] (inertia scaled with it)."""
    friction: tuple[float, float] = (0.25, 1.75)
    """Foot friction coefficient, per world, sampled once at start (feet have MuJoCo priority over the ground)."""
    friction_log_uniform: bool = False
    """Draw the friction log-uniformly in its range, a training lever: more low-friction worlds (on [0.25, 1.75]
    the median moves from 1.0 to 0.66, the share below 0.6 from 23% to 45%). The evaluations draw uniformly."""
    motor_latency_s: tuple[float, float] = (0.0, 0.03)
    """Action latency, per world, resampled at each reset [s]; applied per physics substep."""
    map_latency_s: tuple[float, float] = (0.06, 0.12)
    """3-layer map latency, per world, resampled at each reset [s]; rounded to policy steps."""
    motor_offset_rad: tuple[float, float] = (-0.02, 0.02)
    """Joint target offset, per world and joint, resampled at each reset [rad]."""
    motor_strength: tuple[float, float] = (0.9, 1.1)
    """Factor on kp and kd (so on the PD torque), per world, sampled once at start."""


@dataclass
class TerminationsConfig:
    """When an episode ends."""

    episode_length_s: float = 20.0
    """Time-out [s] (truncation: the value bootstraps)."""
    contact_groups: tuple[str, ...] = ("trunk", "thigh")
    """Shape groups whose contact terminates ("trunk", "hip", "thigh", "calf", "foot")."""
    contact_threshold_n: float = 1.0
    """Contact force that counts as a contact [N]."""
    max_gravity_z: float = -0.5
    """Fall when the projected gravity z exceeds this (tilt beyond 60 degrees)."""
    min_base_height_m: float = 0.12
    """Fall when the base is lower than this above the lowest ground under the trunk's footprint [m]."""
    low_base_footprint_m: tuple[float, float] = (0.2, 0.1)
    """Half length and half width of the trunk's footprint [m] (base frame) whose lowest ground "base low" measures
    from (the centre, front, back and side points); (0, 0): the ground under the base only. A base that has just
    crossed a block's edge, front feet up, rear feet down, is over the block's top but not low: measured from under
    the base alone, 40 of 100 trials at 0.30 m of the kept climb policy ended there (2026-12-21, ninth)."""
    min_base_z_m: float | None = None
    """Fall when the base is lower than this in the world [m] (None: off). On terrain walked at z = 0 (the gap
    tiles) 0.0 ends an episode that drops into a pit deeper than the base stands (~0.3 m), where a robot could
    only stand on the pit floor: a drop in ends the episode instead of penalizing the rest of it."""
    terrain_margin_m: float = 0.5
    """Truncate when the base comes within this of the height field's edge [m]."""
    diverged_speed: float = 50.0
    """A world whose base moves faster than this [m/s, rad/s] or a joint faster than 10x this [rad/s] has diverged
    (the solver blew up): like a non-finite state, its row is zeroed, it is truncated and reset."""


@dataclass
class TerrainConfig:
    """The curriculum terrain, built with ``quadwarp.terrain.curriculum.curriculum_layout``."""

    kinds: tuple[str, ...] = ("flat", "rough", "slope", "stairs_up", "stairs_down")
    """Tile kinds, one per column group."""
    rows: int = 10
    """Difficulty levels (rows along x)."""
    cols_per_kind: int = 4
    """Columns of each kind."""
    tile_size_m: float = 8.0
    """Tile side [m]."""
    resolution: float = 0.1
    """Height-field sample spacing [m]."""
    border_m: float = 2.0
    """Flat border around the grid [m]."""
    seed: int = 0
    """Terrain generator seed."""
    tile_params: dict[str, dict[str, Any]] = field(default_factory=dict)
    """Generator keywords per kind, as ``{boxes_climb: {top_max_m: 0.6}}`` (the defaults of
    ``quadwarp.terrain.generators`` for the others)."""

    def layout(self):
        """The terrain scene these fields describe (``curriculum_layout``): what the env builds."""
        from ..terrain.curriculum import curriculum_layout

        return curriculum_layout(list(self.kinds), self.rows, self.cols_per_kind, self.tile_size_m, self.resolution,
                                 self.seed, border_m=self.border_m, tile_params=self.tile_params)


@dataclass
class CurriculumConfig:
    """legged_gym terrain curriculum: up a row after walking out of the tile, down after walking < half the command."""

    enabled: bool = True
    """False: each reset picks a random row."""
    max_init_level: int = 4
    """Worlds start on rows 0 .. this."""
    spawn_jitter_m: float = 1.0
    """Uniform xy offset of the spawn point around the tile centre [m]; on tiles with obstacles near the start (gap,
    enclosure, boxes) at most what keeps the robot off them (``quadwarp.terrain.curriculum.spawn_jitter``)."""
    demote_by: str = "path"
    """What a robot's displacement is held against for going down a row: ``path``, half the commanded path length
    (the integral of the commanded speed, as legged_gym); ``net``, half the displacement the commands ask for (the
    integral of the commanded velocity turned by the base's yaw), so that a command that turns back (a second
    heading, a backward speed) does not demote a robot that followed it (``quadwarp eval rows --commands train``:
    the climb policy of 2026-12-22f went down from 5 of 16 robots on row 0 with ``path``)."""

    hard_fraction: float = 0.0
    """Share of the worlds (drawn once, with the env's generator) that leave the curriculum: each of their episodes
    starts on a random one of the last ``hard_rows`` rows, whatever the last one did, so that some robots keep
    practising the heights the level has not reached (0: none; the mean row ``terrain_level`` leaves them out)."""
    hard_rows: int = 3
    """How many of the last rows the ``hard_fraction`` worlds start on."""

    def __post_init__(self):
        from ..terrain.curriculum import DEMOTE_BY

        if self.demote_by not in DEMOTE_BY:
            raise ValueError(f"env.curriculum.demote_by must be one of {', '.join(DEMOTE_BY)}, got {self.demote_by!r}")
        if not 0.0 <= self.hard_fraction < 1.0:
            raise ValueError(f"env.curriculum.hard_fraction must lie in [0, 1), got {self.hard_fraction!r}")
        if self.hard_rows < 1:
            raise ValueError(f"env.curriculum.hard_rows must be at least 1, got {self.hard_rows!r}")


@dataclass
class MapConfig:
    """The 3-layer elevation map observation (``quadwarp.kernels.layers.MultiLayerMap``)."""

    size: tuple[float, float] = (2.0, 1.0)
    """Extent along the base's forward and left axes [m]: 20 x 10 cells at 0.1 m."""
    resolution: float = 0.1
    """Cell size [m]."""
    layers: int = 3
    """Layers, 1 + 2N."""
    box_cell_m: float = 1.0
    """Grid cell for bucketing the scene's boxes on the device [m]."""
    floor_m: float | None = None
    """Map heights more than this far below the base (negative [m], e.g. -0.6: 0.3 m under a standing robot's
    ground) read as this, so every pit deeper than that looks alike (a leap policy trained on shallow pits then sees
    deep ones as it saw those); None: as measured."""
    source: str = "ground_truth"
    """What feeds the map observation: "ground_truth" (the scene's exact layers) or "compressor" (simulated LiDAR ->
    occupancy -> terrain compressor, ``quadwarp.envs.perceived_map``; needs a 20 x 10 map at 0.1 m)."""
    compressor_checkpoint: str | None = None
    """Compressor checkpoint (``quadwarp compressor train``'s best.pt / last.pt); required when source is "compressor"."""
    compressor_precision: str = "auto"
    """Compressor inference precision: "fp32", "bf16" or "auto" (bf16 on CUDA, fp32 on CPU)."""
    compressor_cuda_graph: bool = True
    """On CUDA, run the compressor as one CUDA graph captured for ``num_envs`` grids (eager if capture fails)."""
    compressor_pad_channels: int = 0
    """Zero-pad the compressor's input bins to a multiple of this (8 suits tensor cores; 0: none)."""
    compressor_compile: bool = False
    """Run the compressor through ``torch.compile`` (a one-time compile at env construction; the fastest path on a
    GPU with ``compressor_pad_channels`` 8, see checkpoints/compressor/README.md)."""
    lidar_rate_hz: float = 10.0
    """LiDAR frame rate with source "compressor": one frame every round(1 / (rate * policy dt)) policy steps."""
    lidar_points_per_frame: int = 4000
    """Rays per robot per LiDAR frame with source "compressor"."""


@dataclass
class LocomotionEnvConfig:
    """Velocity-tracking locomotion on a terrain curriculum (paper III-C)."""

    num_envs: int = 4096
    """Parallel worlds."""
    seed: int = 0
    """Seed of the env's random draws."""
    clip_actions: float = 5.0
    """Actions are clipped to [-clip, clip] (the action spec's bounds)."""
    action_scale: float = 0.25
    """rad per unit action: joint target = default + action_scale * action (+ motor offset)."""
    cuda_graph: bool = True
    """On GPUs, replay the step's torch bookkeeping (action latency, state, rewards, terminations, observations)
    from CUDA graphs instead of launching its few hundred small ops one by one (``quadwarp.envs.graphs``)."""
    sim: SimConfig = field(default_factory=SimConfig)
    commands: CommandsConfig = field(default_factory=CommandsConfig)
    rewards: RewardsConfig = field(default_factory=RewardsConfig)
    domain_rand: DomainRandConfig = field(default_factory=DomainRandConfig)
    terminations: TerminationsConfig = field(default_factory=TerminationsConfig)
    terrain: TerrainConfig = field(default_factory=TerrainConfig)
    curriculum: CurriculumConfig = field(default_factory=CurriculumConfig)
    map: MapConfig = field(default_factory=MapConfig)

    @classmethod
    def from_yaml(cls, path: str | Path | None, overrides: list[str] | None = None) -> LocomotionEnvConfig:
        """The config in the YAML file ``path`` (None: defaults) with ``a.b=value`` overrides applied."""
        from ..config import load_config

        return load_config(cls, path, list(overrides or []))
