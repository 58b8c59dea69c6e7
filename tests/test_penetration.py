"""Soft-dynamics penetration (quadwarp.envs.penetration, the penetration rewards, sim.penetrable_bodies in the env):
torch on every device against plain NumPy references and hand-worked cases; the env part builds Newton worlds."""

from pathlib import Path

import numpy as np
import pytest
import torch
from tensordict import TensorDict

from quadwarp.envs import penetration as P
from quadwarp.terrain.scene import quat_to_matrix as rot

DEVICES = ["cpu"] + (["cuda:0"] if torch.cuda.is_available() else [])
CLIMB = Path(__file__).resolve().parent.parent / "configs" / "locomotion" / "climb.yaml"


def unit_quats(rng, shape):
    q = rng.normal(size=(*shape, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def box_depth_reference(points, center, quat, half, valid):
    """Point by point, box by box: the distance to the nearest face of the deepest box holding it, else 0."""
    n, p = points.shape[:2]
    out = np.zeros((n, p))
    for i in range(n):
        for j in range(p):
            for k in range(center.shape[1]):
                if valid[i, k]:
                    local = rot(quat[i, k]).T @ (points[i, j] - center[i, k])
                    out[i, j] = max(out[i, j], np.min(half[i, k] - np.abs(local)))
    return out


def test_shape_points_of_a_box_and_of_a_sphere():
    pts = P.shape_points(True, [0.2, 0.05, 0.06], [0.1, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
    assert pts.shape == (20, 3)  # 5 x 2 x 2
    assert np.allclose(pts.min(0), [-0.1, -0.05, -0.06]) and np.allclose(pts.max(0), [0.3, 0.05, 0.06])
    assert np.allclose(sorted(set(np.round(pts[:, 0], 6))), [-0.1, 0.0, 0.1, 0.2, 0.3])
    turned = P.shape_points(True, [0.2, 0.05, 0.06], [0.0, 0.0, 0.0], [0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)])
    assert np.allclose(np.abs(turned).max(0), [0.05, 0.2, 0.06], atol=1e-6)  # yawed 90 deg: x and y swap
    assert np.allclose(P.shape_points(False, [0.05, 0, 0], [0.29, 0.0, -0.06], [0, 0, 0, 1]), [[0.29, 0.0, -0.06]])


def test_shape_radius_is_the_least_centre_to_surface_distance():
    assert P.shape_radius("box", [0.2, 0.05, 0.06]) == 0.0  # its points lie on its surface
    assert P.shape_radius("sphere", [0.047, 0.0, 0.0]) == pytest.approx(0.047)
    assert P.shape_radius("capsule", [0.02, 0.1, 0.0]) == pytest.approx(0.02)
    assert P.shape_radius("cylinder", [0.05, 0.045, 0.0]) == pytest.approx(0.045)  # the Go2's upright head cylinder
    assert P.shape_radius("cylinder", [0.03, 0.1, 0.0]) == pytest.approx(0.03)
    assert P.shape_radius("mesh", [1.0, 1.0, 1.0]) == 0.0


def test_hand_worked_depths():
    # a 1 m cube at the origin, one slot empty: points at its centre (0.5 deep), 0.1 inside its top, outside
    pts = torch.tensor([[[0.0, 0.0, 0.0], [0.2, 0.1, 0.4], [0.0, 0.0, 0.6]]])
    c = torch.tensor([[[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]])
    q = torch.tensor([[[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 1.0]]])
    h = torch.tensor([[[0.5, 0.5, 0.5], [5.0, 5.0, 5.0]]])
    d = P.box_depth(pts, c, q, h, torch.tensor([[True, False]]))
    torch.testing.assert_close(d, torch.tensor([[0.5, 0.1, 0.0]]))
    assert P.box_depth(pts, c[:, :0], q[:, :0], h[:, :0], torch.zeros(1, 0, dtype=torch.bool)).eq(0).all()
    ground = torch.tensor([[0.1, 0.5, 0.0]])
    torch.testing.assert_close(P.heightfield_depth(pts, ground), torch.tensor([[0.1, 0.1, 0.0]]))


@pytest.mark.parametrize("device", DEVICES)
@pytest.mark.parametrize("name", ["box_depth", "box_distance"])
def test_box_functions_match_their_references(device, name):
    fn, ref = getattr(P, name), {"box_depth": box_depth_reference, "box_distance": box_distance_reference}[name]
    rng = np.random.default_rng(0)
    n, p, k = 4, 9, 3
    points = rng.uniform(-1, 1, (n, p, 3))
    center, half = rng.uniform(-0.5, 0.5, (n, k, 3)), rng.uniform(0.1, 0.8, (n, k, 3))
    quat, valid = unit_quats(rng, (n, k)), rng.uniform(size=(n, k)) < 0.8
    want = ref(points, center, quat, half, valid)
    inside = want > 0 if name == "box_depth" else want < 0
    assert inside.sum() > 5 and (~inside).sum() > 5  # the draw puts points inside boxes and outside
    t = lambda a: torch.tensor(a, dtype=torch.float32, device=device)  # noqa: E731
    got = fn(t(points), t(center), t(quat), t(half), torch.tensor(valid, device=device))
    np.testing.assert_allclose(got.cpu().numpy(), want, atol=1e-5)


@pytest.mark.parametrize("device", DEVICES)
def test_points_world_matches_the_reference(device):
    rng = np.random.default_rng(1)
    n, b, p = 3, 2, 5
    pos, quat = rng.normal(size=(n, b, 3)), unit_quats(rng, (n, b))
    twist, local, body = rng.normal(size=(n, b, 6)), rng.normal(size=(p, 3)) * 0.2, rng.integers(0, b, p)
    want_x = np.array([[pos[i, body[j]] + rot(quat[i, body[j]]) @ local[j] for j in range(p)] for i in range(n)])
    want_v = np.array([[np.linalg.norm(twist[i, body[j], :3] + np.cross(twist[i, body[j], 3:],
                                                                         rot(quat[i, body[j]]) @ local[j]))
                        for j in range(p)] for i in range(n)])
    t = lambda a: torch.tensor(a, dtype=torch.float32, device=device)  # noqa: E731
    x, v = P.points_world(t(np.concatenate([pos, quat], -1)), t(twist), t(local), torch.tensor(body, device=device))
    np.testing.assert_allclose(x.cpu().numpy(), want_x, atol=1e-5)
    np.testing.assert_allclose(v.cpu().numpy(), want_v, atol=1e-5)


def _block_env(over, spawn_x, pose):
    """A 2-world climb env on a 0.45 m height-field block from x = 0.3 m, the robots reset to ``pose`` (2, 4):
    x, y, z, yaw (a spawn stands on the highest ground under its footprint: this puts a base where the test says)."""
    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.learn.train import resolve
    from quadwarp.terrain.scene import HeightField, Scene

    h = np.zeros((61, 41), np.float32)
    h[33:, :] = 0.45  # height field origin at x = -3 m
    scene = Scene(HeightField((-3.0, -2.0), 0.1, h))
    spawn = np.array([[x, 0.0, 0.0] for x in spawn_x])
    env = LocomotionEnv(resolve(CLIMB, over, device="cpu").env, scene=scene, spawn_poses=spawn)
    env.reset()
    env.sim.reset_worlds(torch.tensor([False, True]), torch.tensor(pose), env.default_joint_pos.expand(2, -1))
    env._refresh_state()
    return env, scene


@pytest.mark.slow
def test_soft_trunk_env_measures_the_trunk_inside_a_block_and_eval_makes_it_hard():
    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.envs.rewards import penetration_depth, penetration_volume
    from quadwarp.eval.skills import eval_config
    from quadwarp.learn.train import resolve

    over = ["env.num_envs=2", "env.domain_rand.enabled=false", "env.sim.boxes_per_world=0",
            "env.sim.penetrable_bodies=[base]", "env.rewards.penetration_depth.weight=-1.0",
            "env.rewards.penetration_volume.weight=-0.1"]
    # world 1 back down on the floor at x = 0.2 m: its trunk front (+0.19 m, head +0.34 m) in the face
    env, scene = _block_env(over, [-1.0, 0.2], [[-1.0, 0.0, 0.33, 0.0], [0.2, 0.0, 0.33, 0.0]])
    assert env.penetration.shape == (2, 22)  # the trunk box's 20 points, the head's cylinder and sphere
    assert float(env.penetration[0].max()) == 0.0 and float(env.penetration[1].max()) > 0.05
    inside = env.penetration[1] > 0
    assert 0 < int(inside.sum()) < 22  # only the front part is in
    assert penetration_volume(env)[1] == pytest.approx(float(((env.penetration_speed[1] + 1e-3) * inside).sum()))
    assert float(penetration_depth(env)[0]) == 0.0 and float(penetration_depth(env)[1]) > 0.0
    resting = float((env.penetration[1] * (env.penetration_speed[1] + 1.0)).sum())  # a floor of 1: depth counts
    assert float(penetration_depth(env, speed_floor=1.0)[1]) == pytest.approx(resting)
    assert resting > float(penetration_depth(env)[1]) + float(env.penetration[1].sum()) * 0.99
    td = env.step(TensorDict({"action": torch.zeros(2, 12)}, batch_size=[2]))["next"]
    assert not bool(td["terminated"][1])  # a trunk that collides with nothing never ends the episode on contact
    assert float(env.episode_sums["penetration_depth"][1]) < 0.0 and float(env.contact_force_norm[1, :3].sum()) == 0
    with pytest.raises(ValueError, match="env.rewards.penetration_depth has a weight but env.sim.penetrable_bodies"):
        LocomotionEnv(resolve(CLIMB, [o for o in over if "penetrable" not in o], device="cpu").env, scene=scene)
    hard = eval_config(CLIMB, 2, "cpu", 0, overrides=over).env  # the protocol: hard, so no penetration terms
    assert hard.sim.penetrable_bodies == [] and hard.rewards.penetration_depth.weight == 0.0
    assert hard.rewards.penetration_volume.weight == 0.0
    assert eval_config(CLIMB, 2, "cpu", 0, overrides=over, hard_dynamics=False).env.sim.penetrable_bodies == ["base"]


def box_distance_reference(points, center, quat, half, valid, far=1.0e3):
    """Point by point, box by box: the distance to the box's surface outside it, minus the depth inside; the least."""
    n, p = points.shape[:2]
    out = np.full((n, p), far)
    for i in range(n):
        for j in range(p):
            for k in range(center.shape[1]):
                if valid[i, k]:
                    e = np.abs(rot(quat[i, k]).T @ (points[i, j] - center[i, k])) - half[i, k]
                    d = np.linalg.norm(np.maximum(e, 0.0)) if (e > 0).any() else float(e.max())
                    out[i, j] = min(out[i, j], d)
    return out


def test_hand_worked_box_distances_and_clearance():
    # a 1 m cube at the origin: a point 0.2 m above its top, one 0.3 m beyond an edge along x and z, one 0.1 inside
    pts = torch.tensor([[[0.0, 0.0, 0.7], [0.8, 0.0, 0.8], [0.0, 0.0, 0.4]]])
    c, q = torch.zeros(1, 2, 3), torch.tensor([[[0.0, 0.0, 0.0, 1.0]] * 2])
    h = torch.tensor([[[0.5, 0.5, 0.5], [9.0, 9.0, 9.0]]])
    d = P.box_distance(pts, c, q, h, torch.tensor([[True, False]]))
    torch.testing.assert_close(d, torch.tensor([[0.2, 0.3 * 2.0 ** 0.5, -0.1]]))
    none = P.box_distance(pts, c[:, :0], q[:, :0], h[:, :0], torch.zeros(1, 0, dtype=torch.bool))
    assert none.eq(1.0e3).all()
    # ground 0.6 m under the first and last (nearer than the box), 0 under the second (the box is nearer)
    got = P.clearance(pts, torch.tensor([[0.6, 0.0, 0.6]]), d)
    torch.testing.assert_close(got, torch.tensor([[0.1, 0.3 * 2.0 ** 0.5, -0.2]]))


def test_trunk_clearance_reward_counts_the_shortfall_under_the_margin():
    from types import SimpleNamespace

    from quadwarp.envs.rewards import trunk_clearance

    env = SimpleNamespace(trunk_clearance=torch.tensor([[0.5, 0.02, -0.1], [0.03, 0.04, 1.0]]))
    torch.testing.assert_close(trunk_clearance(env, margin=0.03), torch.tensor([0.01 + 0.03, 0.0]))


@pytest.mark.slow
def test_trunk_clearance_env_sees_the_belly_near_a_block_edge():
    from quadwarp.envs.locomotion import LocomotionEnv
    from quadwarp.learn.train import resolve

    over = ["env.num_envs=2", "env.domain_rand.enabled=false", "env.sim.boxes_per_world=0",
            "env.rewards.trunk_clearance.weight=-10.0"]
    # world 1 just before the face, its base at the block's top: the trunk's front half over the edge, low
    env, scene = _block_env(over, [-1.0, 0.1], [[-1.0, 0.0, 0.33, 0.0], [0.1, 0.0, 0.47, 0.0]])
    assert env.trunk_clearance.shape == (2, 22)  # the trunk box's 20 points, the head's cylinder and sphere
    c0 = env.trunk_clearance[0]
    # on the flat floor each point's clearance is its height, the head's from the surface: the cylinder's bottom
    # (0.045 m under its centre) and the sphere's (0.047 m)
    pts, _ = P.points_world(env.sim.body_q, env.sim.body_qd, env._trunk_local, env._trunk_body)
    torch.testing.assert_close(c0, pts[0, :, 2] - torch.tensor([0.0] * 20 + [0.045, 0.047]), atol=1e-5, rtol=0)
    assert float(c0.min()) > 0.2  # standing on the floor: the belly ~0.27 m up
    assert float(env.trunk_clearance[1].min()) < 0.0  # the front of the belly is inside the block
    from quadwarp.envs.rewards import trunk_clearance

    r = trunk_clearance(env)
    assert float(r[0]) == 0.0 and float(r[1]) > 0.03
    off = LocomotionEnv(resolve(CLIMB, [*over[:3], "env.rewards.trunk_clearance.weight=0.0"], device="cpu").env,
                        scene=scene)
    assert off.trunk_clearance.shape == (2, 0)  # computed only with the term on
