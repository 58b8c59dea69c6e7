"""experiments/hfield_step_contacts.py: the step scenes, the poses, and end to end (MuJoCo C against MuJoCo Warp)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest


@pytest.fixture
def m(experiment):
    return experiment("hfield_step_contacts")


def test_shape_geom_reads_the_go2_sizes(m):
    assert m.shape_geom(mujoco, "FL_foot") == '<geom type="sphere" size="0.022"/>'
    kind, size = m.shape_geom(mujoco, "FL_thigh_shape").split('"')[1::2]
    assert kind == "box" and np.allclose([float(v) for v in size.split()], [0.017, 0.01225, 0.1065])
    with pytest.raises(KeyError):
        m.shape_geom(mujoco, "no_such_geom")


@pytest.mark.parametrize("terrain", ["hfield", "box"])
def test_step_model_puts_the_face_at_x_0_to_one_sample(m, terrain):
    model = m.step_model(mujoco, terrain, '<geom type="sphere" size="0.02"/>', 0.45, 0.05)
    d = mujoco.MjData(model)
    for x, touching in ((-0.03, False), (0.05, True)):  # a sphere at 0.3 m: off the face, then into it
        d.qpos[:3] = [x, 0.0, 0.3]
        mujoco.mj_forward(model, d)
        assert (d.ncon > 0) == touching, (terrain, x)
    d.qpos[:3] = [0.5, 0.0, 0.45 + 0.019]  # resting on the top: 1 mm deep
    mujoco.mj_forward(model, d)
    assert d.ncon > 0 and min(d.contact.dist[:d.ncon]) == pytest.approx(-0.001, abs=2e-4)
    with pytest.raises(ValueError, match="terrain"):
        m.step_model(mujoco, "mesh", "", 0.45, 0.05)


def test_random_poses_sit_before_the_face_at_unit_rotations(m):
    p = m.random_poses(200, 0.45, 0.05, seed=3)
    face_x = p[:, 2] / 0.45 * 0.05
    assert p.shape == (200, 7) and np.all((0.2 * 0.45 <= p[:, 2]) & (p[:, 2] <= 0.9 * 0.45))
    assert np.all((face_x - p[:, 0] >= 0.01) & (face_x - p[:, 0] <= 0.05))
    assert np.allclose(np.linalg.norm(p[:, 3:], axis=1), 1.0)
    assert np.array_equal(p, m.random_poses(200, 0.45, 0.05, seed=3))


def test_bad_arguments_are_errors(m, capsys):
    with pytest.raises(SystemExit):
        m.main(["--poses", "0"])
    assert "--poses must be at least 1" in capsys.readouterr().err


def test_box_step_agrees_with_mujoco_c(m, tmp_path):
    # the box face: MuJoCo Warp's contacts are MuJoCo C's (the height-field face is where they part)
    out = tmp_path / "s.json"
    r = m.main(["--poses", "4", "--shapes", "foot", "thigh", "--out", str(out)])
    assert out.is_file() and set(r["terrains"]) == {"hfield", "box"}
    for s in ("foot", "thigh"):
        box = r["terrains"]["box"][s]
        assert box["poses"] == 4 and box["warp_deeper"] == 0 and box["shallow_warp_deeper"] == 0
        assert box["warp_deepest_m"] == pytest.approx(box["c_deepest_m"], abs=2e-3)
