"""Locomotion env (quadwarp.envs): pure reward / observation terms and latency buffers on hand-set tensors (fast),
and one module-scoped 2-world Newton env on a small height field (slow: builds Newton worlds on "cpu")."""

from __future__ import annotations

import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import torch

from quadwarp.envs import rewards as R
from quadwarp.envs.config import LocomotionEnvConfig
from quadwarp.envs.delay import DelayBuffer, substep_action_lag
from quadwarp.envs.observations import quat_rotate, quat_rotate_inverse, quat_yaw, wrap_angle

WALK = Path(__file__).resolve().parent.parent / "configs" / "locomotion" / "walk.yaml"


def state(**kw):
    """A hand-set 2-world env state with every tensor the reward terms read."""
    z = lambda *s: torch.zeros(*s)  # noqa: E731
    s = dict(base_lin_vel=z(2, 3), base_ang_vel=z(2, 3), projected_gravity=torch.tensor([[0.0, 0, -1]] * 2),
             base_height=torch.full((2,), 0.3), commands=z(2, 3), heading_error=z(2), direction_aware=True,
             joint_pos=z(2, 12), joint_vel=z(2, 12), joint_acc=z(2, 12), torques=z(2, 12), actions=z(2, 12),
             prev_actions=z(2, 12), soft_joint_limits=torch.tensor([[-1.0, 1.0]] * 12),
             contact_force_norm=z(2, 19), feet_air_time=z(2, 4), feet_first_contact=torch.zeros(2, 4, dtype=torch.bool),
             terminated=torch.zeros(2, dtype=torch.bool),
             shape_groups={"trunk": torch.tensor([0, 1, 2]), "thigh": torch.tensor([4, 8]), "calf": torch.tensor([5])})
    s.update(kw)
    return SimpleNamespace(**s)


def test_direction_aware_tracking_matches_eq3():
    env = state(commands=torch.tensor([[1.0, 0.0, 0.0], [0.5, 0.2, 0.0]]),
                base_lin_vel=torch.tensor([[0.5, 0.0, 0.0], [0.5, 0.2, 0.0]]),
                heading_error=torch.tensor([0.0, math.pi / 2]))
    expect = torch.tensor([math.exp(-0.25 / 0.25) * 1.0, 1.0 * 0.5])
    torch.testing.assert_close(R.track_lin_vel_xy(env, sigma=0.25), expect)
    env.direction_aware = False  # "w/o WVR": plain exponential tracking
    torch.testing.assert_close(R.track_lin_vel_xy(env, sigma=0.25), torch.tensor([math.exp(-1.0), 1.0]))


def test_penalty_terms_on_hand_set_state():
    env = state(base_lin_vel=torch.tensor([[0.0, 0.0, 0.5], [0.0, 0.0, -1.0]]),
                base_ang_vel=torch.tensor([[0.1, 0.2, 0.3], [0.0, 0.0, 1.0]]),
                commands=torch.tensor([[0.0, 0.0, 0.3], [0.0, 0.0, 0.0]]),
                projected_gravity=torch.tensor([[0.6, 0.0, -0.8], [0.0, 0.0, -1.0]]),
                base_height=torch.tensor([0.25, 0.3]))
    torch.testing.assert_close(R.lin_vel_z(env), torch.tensor([0.25, 1.0]))
    torch.testing.assert_close(R.ang_vel_xy(env), torch.tensor([0.05, 0.0]))
    torch.testing.assert_close(R.track_ang_vel_z(env, sigma=0.5), torch.tensor([1.0, math.exp(-2.0)]))
    torch.testing.assert_close(R.flat_orientation(env), torch.tensor([0.36, 0.0]))
    torch.testing.assert_close(R.base_height(env, target=0.3), torch.tensor([0.0025, 0.0]))

    env.torques[0, :2] = torch.tensor([3.0, 4.0])
    env.joint_acc[1, 5] = 10.0
    env.actions[0, 0], env.prev_actions[0, 0] = 1.0, 0.5
    env.joint_pos[1, 0], env.joint_pos[1, 1] = 1.25, -1.5
    torch.testing.assert_close(R.torques(env), torch.tensor([25.0, 0.0]))
    torch.testing.assert_close(R.joint_acc(env), torch.tensor([0.0, 100.0]))
    torch.testing.assert_close(R.action_rate(env), torch.tensor([0.25, 0.0]))
    torch.testing.assert_close(R.joint_pos_limits(env), torch.tensor([0.0, 0.75]))

    env.contact_force_norm[0, [4, 5, 1]] = torch.tensor([5.0, 0.5, 9.0])  # thigh yes, calf below threshold, trunk
    env.contact_force_norm[1, 8] = 2.0
    torch.testing.assert_close(R.collision(env, groups=("thigh", "calf"), threshold=1.0), torch.tensor([1.0, 1.0]))
    torch.testing.assert_close(R.collision(env, groups=("trunk",), threshold=1.0), torch.tensor([1.0, 0.0]))

    env.terminated[1] = True
    torch.testing.assert_close(R.termination(env), torch.tensor([0.0, 1.0]))


def test_feet_in_pit_counts_pressed_feet_below_the_surface():
    feet = torch.tensor([10, 11, 12, 13])
    pos = torch.zeros(2, 4, 3)
    pos[0, :, 2] = torch.tensor([-0.5, -0.5, 0.02, -0.01])  # two feet down a pit, one on the ground, one at the rim
    pos[1, :, 2] = -0.5
    force = torch.zeros(2, 19)
    force[0, [10, 12, 13]] = 50.0  # foot 11 is in the pit but in the air
    env = state(contact_force_norm=force, feet_idx=feet, feet_pos_w=pos)
    torch.testing.assert_close(R.feet_in_pit(env, below_m=0.03), torch.tensor([1.0, 0.0]))
    torch.testing.assert_close(R.feet_in_pit(env, below_m=0.005), torch.tensor([2.0, 0.0]))


def test_stall_flags_robots_not_moving_along_a_command_to_go():
    env = state(commands=torch.tensor([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, -0.8, 0.0], [0.1, 0.0, 0.0],
                                       [1.0, 0.0, 0.0]]),
                base_lin_vel=torch.tensor([[0.0, 0.0, 0.0], [0.6, 0.0, 0.0], [0.0, -0.1, 0.0], [0.0, 0.0, 0.0],
                                           [0.0, 0.9, 0.0]]))
    # standing; walking on; too slow along -y; a command to stand; fast but across the command
    torch.testing.assert_close(R.stall(env), torch.tensor([1.0, 0.0, 1.0, 0.0, 1.0]))
    torch.testing.assert_close(R.stall(env, ratio=0.1), torch.tensor([1.0, 0.0, 0.0, 0.0, 1.0]))


def test_feet_air_time_rewards_touchdowns_only_when_commanded():
    env = state(feet_air_time=torch.tensor([[0.7, 0.2, 0.0, 0.0], [0.9, 0.0, 0.0, 0.0]]),
                feet_first_contact=torch.tensor([[True, True, False, False], [True, False, False, False]]),
                commands=torch.tensor([[1.0, 0.0, 0.0], [0.05, 0.0, 0.0]]))
    torch.testing.assert_close(R.feet_air_time(env, threshold=0.5), torch.tensor([0.2 - 0.3, 0.0]))


def test_height_map_is_relative_to_the_base_and_floored_when_asked():
    from quadwarp.envs.observations import height_map

    m = torch.zeros(2, 3, 4, 2)
    m[0, :, 1, :] = -1.0  # a 1 m pit under two cells of world 0
    m[1] = -9.0  # world 1 outside the height field (void)
    env = SimpleNamespace(map_delayed=m, base_pos_w=torch.tensor([[0.0, 0.0, 0.3], [0.0, 0.0, 0.3]]))
    torch.testing.assert_close(height_map(env), m - 0.3)
    env.map_floor_m = -0.6
    out = height_map(env)
    assert out[0, :, 1].eq(-0.6).all() and out[0, :, 0].eq(-0.3).all() and out[1].eq(-0.6).all()


def test_quaternion_helpers():
    yaw = torch.tensor([0.3, -2.0])
    q = torch.stack([torch.zeros(2), torch.zeros(2), torch.sin(yaw / 2), torch.cos(yaw / 2)], 1)
    torch.testing.assert_close(quat_yaw(q), yaw)
    v = torch.tensor([[1.0, 0.0, 0.0]] * 2)
    torch.testing.assert_close(quat_rotate_inverse(q, v), torch.stack([torch.cos(yaw), -torch.sin(yaw), torch.zeros(2)], 1))
    torch.testing.assert_close(quat_rotate(q, v), torch.stack([torch.cos(yaw), torch.sin(yaw), torch.zeros(2)], 1))
    g = torch.nn.functional.normalize(torch.randn(5, 4, generator=torch.Generator().manual_seed(0)), dim=1)
    w = torch.randn(5, 3, generator=torch.Generator().manual_seed(1))
    torch.testing.assert_close(quat_rotate_inverse(g, quat_rotate(g, w)), w)
    torch.testing.assert_close(wrap_angle(torch.tensor([3 * math.pi / 2, -3 * math.pi / 2])),
                               torch.tensor([-math.pi / 2, math.pi / 2]))


def test_delay_buffer_returns_values_from_lag_steps_ago():
    buf = DelayBuffer(4, 3, (2,))
    buf.fill(torch.ones(3, dtype=torch.bool), torch.full((3, 2), -1.0))  # after reset: history = initial value
    lag = torch.tensor([0, 2, 3])
    seen = []
    for t in range(6):
        buf.push(torch.full((3, 2), float(t)))
        seen.append(buf.get(lag)[:, 0].clone())
    seen = torch.stack(seen)  # (time, world)
    for w, d in enumerate(lag.tolist()):
        expect = [float(t - d) if t >= d else -1.0 for t in range(6)]
        assert seen[:, w].tolist() == expect


def test_substep_action_lag():
    lag = substep_action_lag(torch.tensor([0, 1, 4, 6]), 4)
    assert lag.tolist() == [[0, 0, 0, 0], [1, 0, 0, 0], [1, 1, 1, 1], [2, 2, 1, 1]]


def test_log_uniform_draws_put_more_worlds_at_low_friction():
    from quadwarp.envs.locomotion import log_uniform

    g = torch.Generator().manual_seed(0)
    x = log_uniform(20000, (0.25, 1.75), g).numpy()
    assert x.min() >= 0.25 and x.max() <= 1.75
    np.testing.assert_allclose(np.median(x), math.sqrt(0.25 * 1.75), rtol=0.02)  # uniform's median: 1.0
    np.testing.assert_allclose((x < 0.6).mean(), math.log(0.6 / 0.25) / math.log(7.0), atol=0.015)
    with pytest.raises(ValueError, match="0 < low"):
        log_uniform(4, (0.0, 1.0), g)
    with pytest.raises(ValueError, match=r"^env\.domain_rand\.friction: .*got \(1\.0, 0\.5\)"):
        log_uniform(4, (1.0, 0.5), g, "env.domain_rand.friction")  # the error names the config key


def test_walk_yaml_is_the_defaults_and_overrides_apply():
    from quadwarp.learn.train import TrainConfig, resolve

    full = resolve(WALK, [], device="cpu")
    assert full.env == LocomotionEnvConfig(sim=full.env.sim) and full.ppo.experiment_name == "walk"
    assert full.ppo == TrainConfig(ppo=full.ppo).ppo and full.ppo.device == "cpu"
    cfg = full.env
    assert cfg.num_envs == 4096 and cfg.terrain.kinds == ("flat", "rough", "slope", "stairs_up", "stairs_down")
    cfg = resolve(WALK, ["env.num_envs=2", "env.commands.direction_aware=false", "env.rewards.lin_vel_z.weight=-1"],
                  device="cpu").env
    assert (cfg.num_envs, cfg.commands.direction_aware, cfg.rewards.lin_vel_z.weight) == (2, False, -1.0)
    assert set(cfg.rewards.terms()) <= set(R.REWARDS)
    assert resolve(WALK, [], num_envs=8, device="cpu").env.num_envs == 8
    with pytest.raises(ValueError, match="env.sim.bogus"):
        resolve(WALK, ["env.sim.bogus=1"])


# ----------------------------------------------------------------------------------------------- Newton (slow)
LOW_XY, HIGH_XY, STEP_Z = (1.5, 4.5), (4.5, 1.5), 0.15


@pytest.fixture(scope="module")
def env():
    """2 worlds on a 6 x 6 m field whose x > 3, y < 3 quarter is raised by 0.15 m; world 0 spawns on the low
    ground, world 1 on the raised quarter (a transposed height field would swap the two heights)."""
    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.terrain.scene import HeightField, Scene

    h = np.zeros((61, 61), np.float32)
    h[31:, :30] = STEP_Z
    rng = np.random.default_rng(0)
    h += rng.uniform(0.0, 0.01, h.shape).astype(np.float32)  # a little roughness
    scene = Scene(HeightField((0.0, 0.0), 0.1, h), spawns=np.array([[*LOW_XY, 0.0], [*HIGH_XY, STEP_Z]]))
    from quadwarp.learn.train import resolve

    # friction drawn log-uniformly (leap.yaml's lever): test_randomization_reports_the_draws_the_sim_holds checks it
    cfg = resolve(WALK, ["env.num_envs=2", "env.curriculum.spawn_jitter_m=0.0",
                         "env.domain_rand.friction_log_uniform=true"], device="cpu").env
    return LocomotionEnv(cfg, scene=scene)


@pytest.mark.slow
def test_specs_shapes_and_standing_height(env):
    from torchrl.envs.utils import check_env_specs

    check_env_specs(env)
    from mujoco_warp import OverflowType

    # iteration-cap printfs are off, the other overflow warnings (contacts, constraints) are kept
    flags = int(env.sim.solver.mjw_model.opt.warn_overflow)
    assert not flags & int(OverflowType.ITERATIONS | OverflowType.LS_ITERATIONS) and flags & int(OverflowType.NEFC)
    td = env.reset()
    assert td["policy"].shape == (2, 45) and td["critic"].shape == (2, 48) and td["map"].shape == (2, 3, 20, 10)
    assert td["policy"].dtype == torch.float32 and td["done"].dtype == torch.bool
    torch.testing.assert_close(td["critic"][:, :45], td["policy"])
    action = torch.zeros(2, 12)
    for _ in range(50):  # 1 s of standing in the default pose
        out = env.step(td.set("action", action))["next"]
        assert not out["terminated"].any(), "a standing robot must not terminate"
    assert out["reward"].shape == (2, 1) and torch.isfinite(out["reward"]).all()
    base = env.base_pos_w
    assert torch.dist(base[0, :2], torch.tensor(LOW_XY)) < 0.2 and torch.dist(base[1, :2], torch.tensor(HIGH_XY)) < 0.2
    # standing height above the ground it stands on: 0.28 m on flat ground (assets/go2/README.md)
    rel = base[:, 2] - torch.tensor([0.0, STEP_Z])
    assert ((rel > 0.24) & (rel < 0.33)).all(), base[:, 2]
    assert (env.base_height - rel).abs().max() < 0.02
    # the map's ground layer under the base (centre cells) is the ground, relative to the base
    centre = out["map"][:, 0, 9:11, 4:6].mean(dim=(1, 2))
    torch.testing.assert_close(centre, -rel, atol=0.03, rtol=0)
    # feet carry the weight (~15 kg +- 2 kg)
    feet_fz = env.sim.shape_force[:, env.feet_idx, 2].sum(1)
    assert ((feet_fz > 110) & (feet_fz < 190)).all(), feet_fz
    # the feet stand on the ground (sphere centres a radius, 0.022 m, above it), none of them below z = 0
    feet = env.feet_pos_w
    feet_ground = torch.stack([env.ground_height(feet[:, k, 0], feet[:, k, 1]) for k in range(4)], 1)
    assert ((feet[..., 2] - feet_ground - 0.022).abs() < 0.01).all(), feet[..., 2] - feet_ground
    assert (torch.norm(feet[..., :2] - base[:, None, :2], dim=-1) < 0.4).all()
    assert torch.equal(R.feet_in_pit(env), torch.zeros(2))
    # the evaluation's termination causes: none while standing, then each condition named (state set by hand)
    assert env.termination_causes([0, 1]) == ["", ""]
    saved = [t.clone() for t in (env.contact_force_norm, env.projected_gravity, env.fall_height)]
    env.contact_force_norm[1, env.shape_groups["thigh"][0]] = 50.0
    env.projected_gravity[0, 2] = 0.0
    env.fall_height[1] = 0.05
    assert env.termination_causes([0, 1]) == ["tilted", "thigh contact + base low"]
    for t, v in zip((env.contact_force_norm, env.projected_gravity, env.fall_height), saved):
        t.copy_(v)


@pytest.mark.slow
def test_base_low_measures_from_the_lowest_ground_under_the_trunk(env):
    """The field's raised quarter (x > 3.1, y < 2.9) is a 0.15 m step: a base just past its edge is measured from
    the low ground behind it, one well inside from the step's top, whatever its heading."""
    xy = torch.tensor([[3.15, 1.5], [3.5, 1.5], [3.5, 1.5], [1.5, 1.5], [3.35, 1.5]])
    yaw = torch.tensor([0.0, 0.0, math.pi / 2, 0.3, 0.0])
    # the last base is 0.25 m past the edge: its back point (0.2 m behind) is on the step, the low ground is not
    torch.testing.assert_close(env.lowest_ground(xy, yaw), torch.tensor([0.0, STEP_Z, STEP_Z, 0.0, STEP_Z]),
                               atol=0.011, rtol=0)
    assert env.ground_height(xy[:1, 0], xy[:1, 1]) > STEP_Z - 0.011  # under the base alone: the step's top
    td = env.reset()
    env.step(td.set("action", torch.zeros(2, 12)))
    torch.testing.assert_close(env.fall_height, env.base_pos_w[:, 2] - env.lowest_ground(env.base_pos_w[:, :2],
                                                                                          env.base_yaw))


@pytest.mark.slow
def test_randomization_reports_the_draws_the_sim_holds(env):
    env.reset()
    r = env.randomization()
    dr = env.cfg.domain_rand
    assert set(r) == {"friction", "added_base_mass_kg", "motor_strength", "motor_latency_s", "map_latency_s",
                      "motor_offset_rad"} and all(v.shape == (2,) for v in r.values())
    for key, lo_hi in (("friction", dr.friction), ("added_base_mass_kg", dr.added_base_mass_kg),
                       ("motor_strength", dr.motor_strength), ("map_latency_s", dr.map_latency_s)):
        assert ((r[key] >= lo_hi[0] - 1e-6) & (r[key] <= lo_hi[1] + 1e-6)).all(), key
    sim = env.sim  # the values the physics model has, not only drawn
    mu = sim.model.shape_material_mu.numpy()[: 2 * sim.shape_stride].reshape(2, -1)[:, env.feet_idx.cpu().numpy()]
    np.testing.assert_allclose(mu, r["friction"].numpy()[:, None].repeat(4, 1), rtol=1e-6)
    mass = sim.model.body_mass.numpy().reshape(2, -1)[:, 0]
    np.testing.assert_allclose(mass - sim._nominal_base_mass, r["added_base_mass_kg"].numpy(), atol=1e-5)
    torch.testing.assert_close(r["motor_latency_s"], env.motor_latency_steps.float() * env.cfg.sim.physics_dt)


@pytest.mark.slow
def test_action_latency_delays_substep_targets(env):
    td = env.reset()
    env.motor_latency_steps.copy_(torch.tensor([0, 6]))
    env.action_lag.copy_(substep_action_lag(env.motor_latency_steps, 4))
    base = env.default_joint_pos + env.motor_offset
    env.step(td.set("action", torch.ones(2, 12)))
    t = env.sim.substep_targets  # (substep, world, joint)
    torch.testing.assert_close(t[:, 0], (base[0] + 0.25).expand(4, 12))  # no latency: the new action at once
    torch.testing.assert_close(t[:, 1], base[1].expand(4, 12))  # 30 ms: still the previous (zero) action
    env.step(td.set("action", torch.ones(2, 12)))
    torch.testing.assert_close(t[2:, 1], (base[1] + 0.25).expand(2, 12))  # arrives at substep 6 = 2nd step's j=2
    torch.testing.assert_close(t[:2, 1], base[1].expand(2, 12))


@pytest.mark.slow
def test_nan_world_is_reset_counted_and_observations_stay_finite(env):
    td = env.reset()
    before = env.nan_resets
    env.sim.joint_vel[0, 3] = float("nan")
    env.sim.body_q[0, 0, 2] = float("nan")
    step, nxt = env.step_and_maybe_reset(td.set("action", torch.zeros(2, 12)))
    out = step["next"]
    assert env.nan_resets == before + 1 and env.extras["nan_resets"] == before + 1
    assert out["truncated"][0] and not out["terminated"][0] and not out["done"][1]
    for key in ("policy", "critic", "map", "reward"):
        assert torch.isfinite(out[key]).all(), key
        assert (out[key][0] == 0).all(), key  # the diverged world's row is zeroed, the other world's is not
        assert torch.isfinite(nxt[key] if key != "reward" else out[key]).all(), key
    assert out["policy"][1].abs().sum() > 0
    # reset within the same step_and_maybe_reset: the policy's next input is world 0's fresh episode
    assert not nxt["done"].any() and int(env.episode_length[0]) == 0 and int(env.episode_length[1]) > 0
    assert torch.isfinite(env.sim.joint_pos).all() and torch.isfinite(env.sim.body_q).all()


def test_backward_fraction_worlds_draw_only_backward_commands_over_the_range():
    """commands.backward_fraction: that share of the worlds (a fixed set) draws vx from [lin_vel_x[0], 0), the rest
    from the whole range; the draws run on the env's generator and buffers (LocomotionEnv's methods, no sim)."""
    from types import SimpleNamespace

    from quadwarp.envs.config import CommandsConfig
    from quadwarp.envs.locomotion import LocomotionEnv

    n = 4000
    fake = SimpleNamespace(cfg=SimpleNamespace(commands=CommandsConfig(lin_vel_x=(-0.8, 1.0), backward_fraction=0.25),
                                               seed=0),
                           device=torch.device("cpu"), rng=torch.Generator().manual_seed(0),
                           _cmd_draws=torch.zeros(4, n), _back_vx=torch.zeros(n))
    before = fake.rng.get_state()
    fake._backward = LocomotionEnv._backward_worlds(fake, n)
    assert int(fake._backward.sum()) == 1000
    assert torch.equal(fake.rng.get_state(), before)  # the env's own stream (randomization, spawns) is not drawn from
    assert torch.equal(LocomotionEnv._backward_worlds(fake, n), fake._backward)  # the same set from the same seed
    vx = []
    for _ in range(3):
        LocomotionEnv._draw_commands(fake)
        vx.append(fake._cmd_draws[0].clone())
    vx = torch.stack(vx)
    back, rest = vx[:, fake._backward], vx[:, ~fake._backward]
    assert (back < 0).all() and back.min() >= -0.8 and back.mean() == pytest.approx(-0.4, abs=0.03)
    assert rest.min() >= -0.8 and rest.max() <= 1.0 and (rest > 0).float().mean() == pytest.approx(1.0 / 1.8, abs=0.03)
    assert (fake._cmd_draws[1:].abs() > 0).all()  # vy, yaw rate, heading drawn as before
    fake.cfg.commands.backward_fraction = 0.0
    assert LocomotionEnv._backward_worlds(fake, n) is None


def test_backward_fraction_is_checked():
    from quadwarp.envs.config import CommandsConfig

    with pytest.raises(ValueError, match="backward_fraction must lie in"):
        CommandsConfig(backward_fraction=1.5)
    with pytest.raises(ValueError, match="needs lin_vel_x to span backwards and forwards"):
        CommandsConfig(lin_vel_x=(0.0, 1.0), backward_fraction=0.2)


@pytest.mark.slow
def test_commands_are_not_resampled_at_a_time_out(env):
    """A world timing out keeps its command in its final observation (what a truncation bootstraps from); a world
    merely due for new commands gets them."""
    td = env.reset()
    every = env._resample_every()
    assert env.max_episode_length % every == 0  # walk.yaml: 10 s commands, 20 s episodes
    env.episode_length.copy_(torch.tensor([env.max_episode_length - 1, every - 1]))
    cmd, heading = env.commands[:, :2].clone(), env.heading_target.clone()
    out = env.step(td.set("action", torch.zeros(2, 12)))["next"]
    assert out["truncated"].reshape(-1).tolist() == [True, False]
    torch.testing.assert_close(env.commands[0, :2], cmd[0])
    assert env.heading_target[0] == heading[0]
    assert not torch.equal(env.commands[1, :2], cmd[1]) or env.heading_target[1] != heading[1]


def test_step_and_reset_read_nothing_back_to_the_host(env):
    """The collection loop's env call copies no tensor to the host (a device sync per step on a GPU), resets
    included: torch calls probed on the CPU (quadwarp.profiling.host_reads)."""
    from quadwarp.profiling import host_reads

    td = env.reset()
    env.episode_length[1] = 10 ** 6  # world 1 times out: the step also resets it
    calls = host_reads(lambda: env.step_and_maybe_reset(td.set("action", torch.zeros(2, 12))))
    assert not calls, calls


@pytest.mark.slow
def test_curriculum_rows_and_rng_survive_a_checkpoint(tmp_path):
    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.learn.train import resolve

    cfg = resolve(WALK, ["env.num_envs=4", "env.terrain.rows=3", "env.terrain.cols_per_kind=1",
                         "env.terrain.kinds=[flat,rough]", "env.curriculum.spawn_jitter_m=0.0"], device="cpu").env
    a = LocomotionEnv(cfg)
    a.terrain_level.copy_(torch.tensor([2, 1, 0, 2]))
    torch.save(a.state_dict(), tmp_path / "env.pt")
    state = torch.load(tmp_path / "env.pt", weights_only=True)
    assert state["rows"] == 3 and state["kinds"] == ["flat", "rough"]  # init_from of a full checkpoint checks them
    b = LocomotionEnv(cfg)
    b.load_state_dict(state)
    torch.testing.assert_close(torch.rand(3, generator=b.rng), torch.rand(3, generator=a.rng))
    b.reset()  # what the trainer's first rollout after --resume does: every world respawns on its own row
    assert b.terrain_level.tolist() == [2, 1, 0, 2]
    torch.testing.assert_close(b.spawn_xy, b._tile_origins[b.terrain_level, b.terrain_col][:, :2])
    # a run resumes after reward terms were added (an older checkpoint: one term fewer, no names)
    a._last_episode_stats.copy_(torch.arange(1.0, 2 + len(a.reward_terms)))
    older = {**a.state_dict(), "last_episode_stats": a._last_episode_stats[:-1].clone()}
    del older["reward_term_names"]
    b.load_state_dict(older)
    assert b._last_episode_stats.abs().sum() == 0  # only logged: they start over
    b.load_state_dict(a.state_dict())
    torch.testing.assert_close(b._last_episode_stats, a._last_episode_stats)
    state["terrain_level"] = torch.zeros(3, dtype=torch.long)
    with pytest.raises(ValueError, match="3 worlds saved, this env has 4"):
        b.load_state_dict(state)
    # the rows alone (policy.pt keeps them for ppo.init_from): from another number of worlds, in turn
    cur = a.curriculum_state()
    assert cur["terrain_level"].tolist() == [2, 1, 0, 2] and cur["rows"] == 3 and cur["kinds"] == ["flat", "rough"]
    b.load_curriculum_state({"terrain_level": torch.tensor([1, 2]), "rows": 3})
    assert b.terrain_level.tolist() == [1, 2, 1, 2]
    with pytest.raises(ValueError, match="saved for a terrain of 10 rows, this one has 3"):
        b.load_curriculum_state({"terrain_level": torch.tensor([1]), "rows": 10})
    with pytest.raises(ValueError, match=r"saved on terrain \['gap'\], this one is \['flat', 'rough'\]"):
        b.load_curriculum_state({**cur, "kinds": ["gap"]})
    with pytest.raises(ValueError, match=r"rows must lie in \[0, 2\]"):
        b.load_curriculum_state({"terrain_level": torch.tensor([3])})


@pytest.mark.slow
def test_contact_terminations_follow_the_config_groups():
    """A pressed trunk ends the episode with the default groups, not with none (climb.yaml); a wrong group name is
    an error naming it; ``min_base_z_m`` ends a drop into a pit (leap.yaml)."""
    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.learn.train import resolve

    base = ["env.num_envs=2", "env.terrain.rows=2", "env.terrain.cols_per_kind=1", "env.terrain.kinds=[flat]"]
    for groups, ends in (("[trunk,thigh]", True), ("[]", False)):
        env = LocomotionEnv(resolve(WALK, base + [f"env.terminations.contact_groups={groups}"], device="cpu").env)
        env.reset()
        env.contact_force_norm[0, env.shape_groups["trunk"]] = 50.0
        env._terminations_rewards()
        assert env.terminated.tolist() == [ends, False]
    # a base dropped below the walking surface (into a pit) ends the episode only with min_base_z_m set
    env.contact_force_norm.zero_()
    env.base_pos_w[1, 2] = -0.2
    env._terminations_rewards()
    assert env.terminated.tolist() == [False, False]
    env.cfg.terminations.min_base_z_m = 0.0
    env._terminations_rewards()
    assert env.terminated.tolist() == [False, True] and "base below z" in env.termination_causes([1])[0]
    with pytest.raises(ValueError, match=r"contact_groups: unknown group\(s\) \['trnk'\]"):
        LocomotionEnv(resolve(WALK, base + ["env.terminations.contact_groups=[trnk]"], device="cpu").env)


def test_episode_stats_follow_reward_terms_by_name():
    from quadwarp.envs.locomotion import _episode_stats_for

    saved = torch.tensor([5.0, 1.0, 2.0, 3.0])
    torch.testing.assert_close(_episode_stats_for(saved, ["a", "b", "c"], ["c", "new", "a"]),
                               torch.tensor([5.0, 3.0, 0.0, 1.0]))
    torch.testing.assert_close(_episode_stats_for(saved, None, ["x", "y", "z"]), saved)  # older, same size
    torch.testing.assert_close(_episode_stats_for(saved, None, ["x", "y"]), torch.zeros(3))


@pytest.mark.slow
def test_spawns_keep_off_pits():
    """On a gap tile the spawn jitter shrinks so every robot starts on the platform (on the flat tile beside it, the
    configured 1 m): the robot's reach around its spawn stays inside the tile's ``spawn_clear_m``."""
    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.learn.train import resolve
    from quadwarp.terrain.curriculum import ROBOT_RADIUS_M

    cfg = resolve(WALK, ["env.num_envs=16", "env.terrain.rows=2", "env.terrain.cols_per_kind=1",
                         "env.terrain.kinds=[gap,flat]", "env.curriculum.spawn_jitter_m=1.0"], device="cpu").env
    env = LocomotionEnv(cfg)
    metas = env.scene.meta["tiles"]["tile_meta"]
    offsets = {"gap": [], "flat": []}
    for _ in range(4):
        env.reset()
        off = (env.spawn_xy - env._tile_origins[env.terrain_level, env.terrain_col][:, :2]).abs().amax(dim=1)
        for w in range(env.num_envs):
            m = metas[int(env.terrain_level[w]) * 2 + int(env.terrain_col[w])]
            offsets[m["kind"]].append((float(off[w]), m.get("spawn_clear_m")))
    assert offsets["gap"] and offsets["flat"]
    for o, clear in offsets["gap"]:
        assert o * math.sqrt(2) + ROBOT_RADIUS_M <= clear + 1e-5
    assert max(o for o, _ in offsets["flat"]) > 0.5  # the flat tile keeps the full jitter


@pytest.mark.slow
def test_curriculum_demotes_by_the_commanded_path_or_the_commanded_displacement():
    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.learn.train import resolve

    cfg = resolve(WALK, ["env.num_envs=2", "env.terrain.rows=3", "env.terrain.cols_per_kind=1",
                         "env.terrain.kinds=[flat,rough]", "env.curriculum.spawn_jitter_m=0.0"], device="cpu").env
    env = LocomotionEnv(cfg)
    env.reset()
    done = torch.tensor([True, False])

    def move(demote_by):
        env.cfg.curriculum.demote_by = demote_by
        env.terrain_level.fill_(1)
        env.spawn_xy.copy_(env.base_pos_w[:, :2])  # both stood still
        env.commanded_distance.fill_(10.0)  # 10 m of commanded path ...
        env.commanded_disp.copy_(torch.tensor([[0.5, 0.0], [0.5, 0.0]]))  # ... that turned back: 0.5 m net
        env._update_curriculum(done)
        return env.terrain_level.tolist()

    assert move("path") == [0, 1]  # short of 5 m of path: down (world 1's episode did not end)
    assert move("net") == [0, 1]  # short of 0.25 m net too
    env.commanded_disp.zero_()
    env.cfg.curriculum.demote_by = "net"
    env.terrain_level.fill_(1)
    env._update_curriculum(done)
    assert env.terrain_level.tolist() == [1, 1]  # told to come back where it started, and it did: it stays
    assert env.curriculum_commanded().tolist() == [0.0, 0.0]


def test_hard_fraction_worlds_start_every_episode_on_the_last_rows():
    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.learn.train import resolve

    over = ["env.num_envs=8", "env.terrain.rows=5", "env.terrain.cols_per_kind=1", "env.terrain.kinds=[flat,rough]",
            "env.curriculum.spawn_jitter_m=0.0", "env.curriculum.max_init_level=0"]
    with pytest.raises(ValueError, match="hard_fraction"):
        resolve(WALK, over + ["env.curriculum.hard_fraction=1.0"], device="cpu")
    with pytest.raises(ValueError, match="hard_rows is 6, the terrain has only 5 rows"):
        LocomotionEnv(resolve(WALK, over + ["env.curriculum.hard_fraction=0.5", "env.curriculum.hard_rows=6"],
                              device="cpu").env)
    env = LocomotionEnv(resolve(WALK, over + ["env.curriculum.hard_fraction=0.5", "env.curriculum.hard_rows=2"],
                                device="cpu").env)
    hard = env._hard.clone()
    assert int(hard.sum()) == 4
    assert set(env.terrain_level[hard].tolist()) <= {3, 4} and env.terrain_level[~hard].tolist() == [0] * 4
    assert env.extras["terrain_level"] == 0.0  # the mean row of the curriculum's worlds alone
    env.reset()
    done = torch.ones(8, dtype=torch.bool)
    seen = set()
    for _ in range(20):
        env.terrain_level.masked_fill_(~hard, 2)
        env.spawn_xy.copy_(env.base_pos_w[:, :2])  # stood still: every curriculum world goes down a row
        env.commanded_distance.fill_(10.0)
        env.commanded_disp.copy_(torch.tensor([[10.0, 0.0]]).expand(8, 2))
        env._update_curriculum(done)
        assert env.terrain_level[~hard].tolist() == [1] * 4
        seen |= set(env.terrain_level[hard].tolist())
    assert seen == {3, 4}  # a fresh draw of the last two rows for each episode, however it went
    env.load_curriculum_state({"terrain_level": torch.zeros(8, dtype=torch.long), "rows": 5})
    assert set(env.terrain_level[hard].tolist()) <= {3, 4} and env.terrain_level[~hard].tolist() == [0] * 4
