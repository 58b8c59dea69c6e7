"""PerceivedMap (quadwarp.envs.perceived_map): LiDAR cadence, rolling re-centring, per-world reset, compressor output
on a flat scene with an untrained checkpoint (fast, CPU); and a 2-world LocomotionEnv fed by it (slow)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from quadwarp.envs.config import LocomotionEnvConfig, MapConfig
from quadwarp.envs.perceived_map import PerceivedMap, check_map_config, lidar_every_steps
from quadwarp.kernels.layers import MapSpec
from quadwarp.kernels.scene_buffers import DeviceScene
from quadwarp.perception.compressor import TerrainCompressor
from quadwarp.perception.lidar import LidarSpec
from quadwarp.terrain.scene import Boxes, HeightField, Scene

BASE_Z = 0.32


def save_checkpoint(path: Path, width: int = 8, stem: str | None = None) -> Path:
    """An untrained compressor in ``train``'s checkpoint format (without ``stem``: the format from before the stem
    option); random head so the output depends on the input."""
    torch.manual_seed(0)
    cfg = {"bins": 100, "layers": 3, "width": width, **({} if stem is None else {"stem": stem})}
    model = TerrainCompressor(**cfg)
    torch.nn.init.normal_(model.head.weight, std=0.05)
    torch.save({"model": model.state_dict(), "model_cfg": cfg, "epoch": 0, "test_mae": float("nan")}, path)
    return path


@pytest.fixture(scope="module")
def ckpt(tmp_path_factory) -> Path:
    return save_checkpoint(tmp_path_factory.mktemp("compressor") / "best.pt")


@pytest.fixture(scope="module")
def scene() -> DeviceScene:
    box = Boxes.make(np.array([[1.0, 0.0, 0.2]]), np.array([[0.2, 0.5, 0.2]]))  # a block ahead of world 0
    return DeviceScene.from_scene(Scene(HeightField((-5.0, -5.0), 0.1, np.zeros((101, 101))), box), "cpu")


def make(scene, ckpt, **kw) -> PerceivedMap:
    return PerceivedMap(scene, 2, ckpt, MapSpec((2.0, 1.0), 0.1, 3), step_dt=0.02,
                        lidar=LidarSpec(points_per_frame=kw.pop("points", 2000)), **kw)


def poses(x0=0.0, x1=3.0):
    pos = torch.tensor([[x0, 0.0, BASE_Z], [x1, 2.0, BASE_Z]])
    quat = torch.tensor([[0.0, 0.0, 0.0, 1.0]] * 2)
    return pos, quat


def test_shape_finite_and_world_z(scene, ckpt):
    pm = make(scene, ckpt)
    out = pm.update(*poses(), advance=False)
    assert out.shape == (2, 3, 20, 10) and out.dtype == torch.float32
    assert torch.isfinite(out).all()
    assert pm.occupancy.shape == (2, 100, 20, 10) and int(pm.occupancy.sum()) > 0
    # world z: an untrained net sits near its height prior (z_ref + 1.0 m = base z - 0.3 m)
    assert abs(float(out.mean()) - (BASE_Z - 1.3 + 1.0)) < 0.5
    assert not pm.model.training and not any(p.requires_grad for p in pm.model.parameters())
    # the compressor sees the occupancy: world 0 (block ahead) and world 1 (flat) differ
    assert float((out[0] - out[1]).abs().max()) > 1e-4


def test_lidar_every_fifth_step_and_reset_per_world(scene, ckpt):
    assert lidar_every_steps(10.0, 0.02) == 5 and lidar_every_steps(100.0, 0.02) == 1
    pm = make(scene, ckpt)
    pos, quat = poses()
    pm.update(pos, quat, advance=False)  # first call: every world reset and scanned
    assert pm.frames == 1
    counts = [pm.occupied_voxels()]
    for _ in range(14):
        pm.update(pos, quat)
        counts.append(pm.occupied_voxels())
    assert pm.frames == 1 + 14 // 5
    for k in range(1, 15):  # standing still: the map changes on steps 5, 10 only
        changed = not np.array_equal(counts[k], counts[k - 1])
        assert changed == (k % 5 == 0), (k, counts)
        assert (counts[k] >= counts[k - 1]).all()  # accumulated, not replaced
    # reset world 0 only (moved to a new spawn): emptied and scanned once; world 1's map is kept
    before = pm.occupied_voxels()
    pos2 = pos.clone()
    pos2[0, 0] = -2.0
    pm.update(pos2, quat, torch.tensor([True, False]), advance=False)
    after = pm.occupied_voxels()
    assert pm.steps == 14 and pm.frames == 1 + 14 // 5 + 1
    assert after[1] == before[1] and 0 < after[0] < before[0]
    assert 0 < after[0] <= counts[0][0] * 1.5  # about one frame's worth


def test_maps_roll_with_the_robot(scene, ckpt):
    pm = make(scene, ckpt)
    pos, quat = poses(x0=0.025, x1=3.025)
    pm.update(pos, quat, advance=False)
    old = pm.mapper.grid.numpy().copy()
    pos[:, 0] += 0.05  # one voxel forward, between LiDAR frames: contents shift by one voxel
    pm.update(pos, quat)
    new = pm.mapper.grid.numpy()
    assert pm.frames == 1
    np.testing.assert_array_equal(new[:, :-1], old[:, 1:])
    assert not new[:, -1].any()


@pytest.mark.parametrize("pad", [0, 8])
def test_stem_checkpoint_through_the_fast_path(scene, tmp_path, pad):
    pm = make(scene, save_checkpoint(tmp_path / "stem.pt", stem="1x1"), pad_channels=pad)
    assert pm.compressor.padded_channels == (104 if pad else 100)
    assert pm.model.stem is not None and pm.compressor.precision == "fp32"  # "auto" on CPU
    pos, quat = poses()
    out = pm.update(pos, quat, advance=False).clone()
    with torch.no_grad():
        want = pm.model(pm.occupancy) + (pos[:, 2] + pm.spec.z_offset)[:, None, None, None]
    torch.testing.assert_close(out, want, rtol=0, atol=1e-5)  # folded BatchNorm, channels_last == the model
    assert float((out[0] - out[1]).abs().max()) > 1e-4


def test_config_errors_name_the_keys(scene, ckpt, tmp_path):
    with pytest.raises(ValueError, match="env.map.compressor_checkpoint"):
        check_map_config(MapConfig(source="compressor"))
    with pytest.raises(ValueError, match="env.map.compressor_checkpoint"):
        check_map_config(MapConfig(source="compressor", compressor_checkpoint=str(tmp_path / "missing.pt")))
    with pytest.raises(ValueError, match="env.map.source"):
        check_map_config(MapConfig(source="lidar"))
    check_map_config(MapConfig())  # ground truth needs nothing
    check_map_config(MapConfig(source="compressor", compressor_checkpoint=str(ckpt)))
    with pytest.raises(ValueError, match="env.map.compressor_precision"):
        check_map_config(MapConfig(source="compressor", compressor_checkpoint=str(ckpt), compressor_precision="fp16"))
    with pytest.raises(ValueError, match="env.map.compressor_pad_channels"):
        check_map_config(MapConfig(source="compressor", compressor_checkpoint=str(ckpt), compressor_pad_channels=-8))
    with pytest.raises(ValueError, match="must match|match the occupancy crop"):
        PerceivedMap(scene, 2, ckpt, MapSpec((2.0, 1.0), 0.05, 3), step_dt=0.02)
    with pytest.raises(ValueError, match="env.map.size"):
        PerceivedMap.from_config(MapConfig(size=(1.6, 1.0), source="compressor", compressor_checkpoint=str(ckpt)),
                                 scene, 2, 0.02)
    cfg = LocomotionEnvConfig.from_yaml(None, ["map.source=compressor", "map.compressor_checkpoint=x.pt"])
    assert cfg.map.source == "compressor" and cfg.map.compressor_checkpoint == "x.pt"


@pytest.mark.slow
def test_env_with_compressor_map(ckpt):
    from quadwarp.envs.locomotion import LocomotionEnv

    h = np.zeros((61, 61), np.float32)
    h[31:, :30] = 0.15
    scene = Scene(HeightField((0.0, 0.0), 0.1, h), spawns=np.array([[1.5, 4.5, 0.0], [4.5, 1.5, 0.15]]))
    cfg = LocomotionEnvConfig.from_yaml(None, ["num_envs=2", "sim.device=cpu", "curriculum.spawn_jitter_m=0.0",
                                               "map.source=compressor", f"map.compressor_checkpoint={ckpt}",
                                               "map.lidar_points_per_frame=1000"])
    env = LocomotionEnv(cfg, scene=scene)
    assert env.perceived_map is not None and env.perceived_map.lidar_every == 5
    td = env.reset()
    assert td["map"].shape == (2, 3, 20, 10) and torch.isfinite(td["map"]).all()
    frames = env.perceived_map.frames  # reset worlds were scanned at once
    for _ in range(6):
        td = env.step(td.set("action", torch.zeros(2, 12)))["next"]
        assert torch.isfinite(td["map"]).all()
    assert env.perceived_map.frames == frames + 1  # step 5 only (no world reset on the way)
    truth = env.map.torch() - env.base_pos_w[:, 2, None, None, None]
    assert float((td["map"] - truth).abs().max()) > 1e-3  # not the ground truth
    with pytest.raises(ValueError, match="env.map.compressor_checkpoint"):
        LocomotionEnv(LocomotionEnvConfig.from_yaml(None, ["num_envs=2", "sim.device=cpu", "map.source=compressor"]),
                      scene=scene)
