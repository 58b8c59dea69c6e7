"""Terrain compressor pipeline: LiDAR pattern, occupancy kernels vs NumPy, augmentation, UNet, dataset files."""

from __future__ import annotations

import json

import numpy as np
import pytest
import torch
import warp as wp

from quadwarp.kernels.reference import occupancy as ref
from quadwarp.kernels.scene_buffers import DeviceScene
from quadwarp.perception.augment import augment
from quadwarp.perception.compressor import TerrainCompressor, evaluate
from quadwarp.perception.dataset import DatasetConfig, DatasetError, build_dataset, load_split
from quadwarp.perception.lidar import Lidar, LidarSpec, yaw_poses
from quadwarp.perception.occupancy import OccupancyMapper, OccupancySpec
from quadwarp.terrain.scene import Boxes, HeightField, Scene


def flat_scene(boxes: Boxes | None = None) -> Scene:
    return Scene(HeightField((-5.0, -5.0), 0.1, np.zeros((101, 101))), boxes if boxes is not None else Boxes.empty())


def test_lidar_pattern_covers_fov_and_frames_differ(device):
    spec = LidarSpec(points_per_frame=3000, mount=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
    lidar = Lidar(DeviceScene.from_scene(flat_scene(), device), 2, spec)
    pose = yaw_poses(np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 1.0]]), np.zeros(2))
    d0 = lidar.rays(pose, 0)[1].numpy().reshape(2, -1, 3).copy()
    d1 = lidar.rays(pose, 1)[1].numpy().reshape(2, -1, 3).copy()
    el = np.degrees(np.arcsin(d0[..., 2]))
    assert el.min() >= -7.0 - 1e-3 and el.max() <= 52.0 + 1e-3
    assert el.min() < -6.0 and el.max() > 51.0
    az = np.arctan2(d0[0, :, 1], d0[0, :, 0])
    counts = np.histogram(az, bins=36, range=(-np.pi, np.pi))[0]
    assert counts.min() > 0.5 * counts.mean()  # all around, evenly
    assert np.abs(d0 - d1).max() > 0.1 and np.abs(d0[0] - d0[1]).max() > 0.1  # frames and sensors differ


def test_ray_hits_known_box(device):
    box = Boxes.make(np.array([[2.0, 0.0, 0.5]]), np.array([[0.25, 1.0, 0.5]]))
    spec = LidarSpec(points_per_frame=4000, mount=(0.0, 0.0, 0.0, 0.0, 0.0, 0.0), range_noise_m=0.0)
    lidar = Lidar(DeviceScene.from_scene(flat_scene(box), device), 1, spec)
    pts, valid = lidar.scan(yaw_poses(np.array([[0.0, 0.0, 0.5]]), np.zeros(1)), 0)
    p, v = pts.numpy()[0], valid.numpy()[0] == 1
    hit = lidar.caster.hit.numpy()
    d = lidar.directions.numpy()
    ahead = (np.abs(np.arctan2(d[:, 1], d[:, 0])) < 0.3) & (np.abs(d[:, 2]) < 0.2)
    assert ahead.sum() > 10 and np.all(hit[ahead] == 1)  # forward rays hit box 0 ...
    np.testing.assert_allclose(p[ahead, 0], 1.75, atol=1e-3)  # ... on its near face
    assert v[ahead].all()
    assert not v[d[:, 2] > 0.3].any()  # up rays miss


def test_voxelize_and_crop_match_reference(device):
    spec = OccupancySpec()
    rng = np.random.default_rng(0)
    b, p = 3, 500
    poses = np.c_[rng.uniform(-1, 1, (b, 2)), rng.uniform(-np.pi, np.pi, b)].astype(np.float32)
    z_ref = rng.uniform(-1.2, -0.8, b).astype(np.float32)
    pts = np.c_[poses[:, None, :2].repeat(p, 1).reshape(-1, 2) + rng.uniform(-1.3, 1.3, (b * p, 2)),
                rng.uniform(-1.0, 2.2, b * p)].reshape(b, p, 3).astype(np.float32)
    valid = (rng.random((b, p)) < 0.8).astype(np.uint8)
    pivots = np.c_[poses[:, :2], z_ref + 1.3].astype(np.float32)
    m = OccupancyMapper(b, spec, device)
    m.reset(poses, z_ref)
    m.integrate(wp.array(pts, dtype=wp.vec3, device=device), wp.array(valid, dtype=wp.uint8, device=device),
                pivots, seed=3)
    half = (spec.map_cells - 1) // 2
    origin = ref.map_origin(poses, z_ref, spec.map_voxel, spec.bin_height, half)
    np.testing.assert_allclose(m.origin.numpy(), origin, atol=1e-5)
    jitter = m.jitter.numpy()
    assert np.abs(jitter).max() > 0
    want = ref.voxelize(pts, valid, pivots, jitter, m.origin.numpy(), spec.map_voxel, spec.bin_height, m.grid.shape)
    got = m.grid.numpy()
    assert want.sum() > 500
    assert (got != want).sum() <= 2  # float rounding on a voxel face at most
    crop_want = ref.crop(got, m.origin.numpy(), poses, z_ref, spec.nx, spec.ny, spec.bins, spec.resolution,
                         spec.bin_height, spec.map_voxel, spec.bin_height, spec.crop_subsamples)
    crop_got = m.crop().numpy()
    assert crop_want.sum() > 100
    assert (crop_got != crop_want).sum() <= 0.001 * crop_want.size


def _crop_of(points: np.ndarray, pose: np.ndarray, device: str) -> np.ndarray:
    m = OccupancyMapper(1, OccupancySpec(), device)
    m.reset(pose[None], np.array([-1.0]))
    m.integrate(wp.array(points[None], dtype=wp.vec3, device=device),
                wp.array(np.ones((1, len(points)), np.uint8), dtype=wp.uint8, device=device), np.zeros((1, 3)))
    return m.crop().numpy()[0]


def test_crop_follows_heading(device):
    # points on top of a 0.2 x 0.3 m block at x in [0.25, 0.45], y in [-0.1, 0.2], z = 0.3
    g = np.arange(0.275, 0.45, 0.05)
    h = np.arange(-0.075, 0.2, 0.05)
    pts = np.array([[x, y, 0.3] for x in g for y in h], np.float32)
    front = _crop_of(pts, np.array([0.0, 0.0, 0.0], np.float32), device)
    i, j = np.nonzero(front.any(0))
    assert front.sum() > 0 and i.min() >= 12 and j.min() >= 4  # ahead, straddling the centre line
    rot = pts @ np.array([[0, 1, 0], [-1, 0, 0], [0, 0, 1]], np.float32)  # world rotated +90 deg
    np.testing.assert_array_equal(_crop_of(rot, np.array([0, 0, np.pi / 2], np.float32), device), front)
    right = _crop_of(pts, np.array([0.0, 0.0, np.pi / 2], np.float32), device)  # block now on the right
    i, j = np.nonzero(right.any(0))
    assert right.sum() > 0 and j.max() <= 2 and abs(i.mean() - 9.5) < 2


def test_augment_shapes_and_seeding():
    occ = (torch.rand(4, 100, 20, 10, generator=torch.Generator().manual_seed(0)) < 0.03).to(torch.uint8)
    a, b, c = augment(occ, seed=1), augment(occ, seed=1), augment(occ, seed=2)
    assert a.shape == occ.shape and a.dtype == occ.dtype
    assert torch.equal(a, b) and not torch.equal(a, c) and not torch.equal(a, occ)


def test_augment_height_noise_moves_voxels_within_their_column():
    from quadwarp.perception.augment import AugmentConfig
    from quadwarp.profiling import host_reads

    occ = torch.zeros(2, 100, 20, 10, dtype=torch.uint8)
    occ[:, 50, 3, 4] = 1  # one voxel a column, in two columns of each grid
    occ[:, 10, 7, 2] = 1
    only_height = AugmentConfig(drop_prob=0.0, blobs=0, salt_prob=0.0, height_sigma_bins=2.0)
    moved = torch.stack([augment(occ, only_height, seed=s) for s in range(40)])  # (40, 2, 100, 20, 10)
    assert (moved.sum(2) == occ.sum(1)).all()  # one voxel a column, still in its column
    bins = moved[:, :, :, 3, 4].argmax(2).float() - 50
    assert bins.abs().max() <= 10 and 1.0 < bins.std() < 3.0 and bins.abs().max() > 0
    calls = host_reads(lambda: augment(occ, seed=0))  # a training step's augmentation does not sync the host
    assert not calls, calls


@pytest.mark.parametrize("stem", ["none", "1x1"])
def test_unet_shape_and_overfit(stem):
    torch.manual_seed(0)
    torch.set_num_threads(2)
    net = TerrainCompressor(width=8, stem=stem)
    if stem == "1x1":  # the bins go through a 1x1 conv to the width first
        assert net.stem[0].kernel_size == (1, 1) and net.stem[0].in_channels == 100 and net.enc1[0].in_channels == 8
    else:
        assert net.stem is None and net.enc1[0].in_channels == 100
    occ = (torch.rand(4, 100, 20, 10) < 0.05).to(torch.uint8)
    target = 1.0 + 0.5 * occ.float().mean(1, keepdim=True).repeat(1, 3, 1, 1) * 10 + torch.linspace(0, 0.4, 3)[:, None, None]
    assert net(occ).shape == (4, 3, 20, 10)
    opt = torch.optim.AdamW(net.parameters(), lr=1e-2)
    losses = []
    for _ in range(100):
        loss = torch.nn.functional.l1_loss(net(occ), target)
        opt.zero_grad()
        loss.backward()
        opt.step()
        losses.append(float(loss.detach()))
    assert losses[-1] < losses[0] / 5


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("ds")
    cfg = DatasetConfig(out=str(out), samples=24, robots_per_terrain=2, terrains_per_shard=4, frames=4,
                        lidar=LidarSpec(points_per_frame=1500))
    return out, build_dataset(cfg, log=lambda s: None)


def test_dataset_end_to_end(tiny_dataset):
    out, manifest = tiny_dataset
    train, test = manifest["splits"]["train"], manifest["splits"]["test"]
    assert not set(train["terrain_seeds"]) & set(test["terrain_seeds"])
    assert train["count"] + test["count"] == 24 and test["count"] > 0
    d = load_split(out, "train")
    assert d["occupancy"].shape == (train["count"], 100, 20, 10) and d["occupancy"].dtype == np.uint8
    assert d["maps"].shape == (train["count"], 3, 20, 10) and d["visible"].shape == (train["count"], 20, 10)
    assert d["occupancy"].sum() > 0 and np.all(d["maps"][:, 1] >= d["maps"][:, 0] - 1e-4)
    assert 0.5 < np.median(d["maps"][:, 0]) < 1.5  # ground about 1 m above z_ref
    seen = d["visible"] == 1
    z = d["occupancy"].argmax(1) * 0.03  # lowest occupied bin of a seen column vs the ground truth
    assert np.median(np.abs(z[seen] - d["maps"][:, 0][seen])) < 0.1
    log = []
    build_dataset(DatasetConfig(**{**manifest["spec"], "lidar": LidarSpec(points_per_frame=1500),
                                   "occupancy": OccupancySpec()}), log=log.append)
    assert all("skipped" in line for line in log)  # resumes: nothing redone


def test_validation_rows_are_whole_train_terrains(tiny_dataset):
    from quadwarp.perception.dataset import validation_rows

    out, manifest = tiny_dataset
    rows, per = manifest["splits"]["train"]["count"], manifest["spec"]["robots_per_terrain"]
    assert validation_rows(out, rows, 0.05) == per  # at least one terrain
    assert validation_rows(out, rows, 0.5) == round(rows // per * 0.5) * per
    assert validation_rows(out, rows, 0.99) == rows - per  # at least one left to train on
    assert validation_rows(out, rows, 0.0) == 0 and validation_rows(out, per, 0.5) == 0
    with pytest.raises(ValueError, match="validation fraction"):
        validation_rows(out, rows, 1.0)


def test_malformed_dataset_errors(tiny_dataset, tmp_path):
    out, manifest = tiny_dataset
    with pytest.raises(DatasetError, match="manifest.json"):
        load_split(tmp_path, "train")
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "manifest.json").write_text((out / "manifest.json").read_text())
    with pytest.raises(DatasetError, match="missing"):
        evaluate("no-such.pt", bad)
    doc = json.loads((out / "manifest.json").read_text())
    doc["shapes"]["occupancy"] = [50, 20, 10]
    (bad / "manifest.json").write_text(json.dumps(doc))
    for s in doc["splits"]["train"]["shards"]:
        (bad / s["file"]).write_bytes((out / s["file"]).read_bytes())
    with pytest.raises(DatasetError, match="shape"):
        load_split(bad, "train")


def test_train_eval_and_figure(tiny_dataset, tmp_path):
    from quadwarp.perception.compressor import TrainConfig, load_compressor, train
    from quadwarp.perception.figure import compressor_figure

    out, _ = tiny_dataset
    run = train(TrainConfig(data=str(out), out=str(tmp_path / "runs"), epochs=2, batch_size=8, width=8),
                log=lambda s: None)
    lines = (run / "metrics.csv").read_text().splitlines()
    assert len(lines) == 3 and "val_mae" in lines[0]  # header + one row an epoch
    row = dict(zip(lines[0].split(","), lines[-1].split(",")))
    assert float(row["val_mae"]) > 0 and float(row["test_mae"]) > 0
    assert torch.load(run / "best.pt", weights_only=True)["epoch"] in (1, 2)
    ckpt = torch.load(run / "best.pt", weights_only=True)
    assert "model" in ckpt and isinstance(load_compressor(run / "best.pt"), TerrainCompressor)
    result = evaluate(run / "best.pt", out, timing_batch=64)
    assert result["inference_ms_64"] > 0
    for split in ("train", "test"):
        assert result[split]["mae"] > 0 and result[split]["mae"] == pytest.approx(
            np.mean([result[split][f"mae_layer{k}"] for k in range(3)]), rel=1e-4)
    bf16 = evaluate(run / "best.pt", out, timing_batch=8, precision="bf16")
    assert bf16["precision"] == "bf16" and abs(bf16["test"]["mae"] - result["test"]["mae"]) < 0.05
    png = compressor_figure(str(run / "best.pt"), str(tmp_path / "fig.png"), robots=1, frames=2)
    assert png.stat().st_size > 20_000


def test_cli_trains_stem_variant_and_evals_each_precision(tiny_dataset, tmp_path, capsys):
    from quadwarp.cli import main
    from quadwarp.perception.compressor import _errors, _to_device, load_compressor

    out, _ = tiny_dataset
    assert main(["compressor", "train", "--data", str(out), "--epochs", "1", "--batch-size", "8", "--width", "8",
                 "--stem", "1x1", "--out", str(tmp_path / "runs")]) == 0
    ckpt = json.loads(capsys.readouterr().out.strip().splitlines()[-1])["checkpoint"]
    assert torch.load(ckpt, weights_only=True)["model_cfg"] == {"bins": 100, "layers": 3, "width": 8, "stem": "1x1"}
    assert main(["compressor", "eval", ckpt, "--data", str(out), "--timing-batch", "8",
                 "--precision", "fp32", "bf16"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["model_cfg"]["stem"] == "1x1" and res["timing_batch"] == 8 and res["precision"] == "fp32"
    assert set(res["by_precision"]) == {"fp32", "bf16"} and res["inference_ms_8"] > 0
    for p, r in res["by_precision"].items():
        assert r["inference_ms"] > 0 and r["optimizations"]["precision"] == p
        assert r["optimizations"]["fold_batchnorm"] and not r["optimizations"]["cuda_graph"]  # CPU: eager
    assert res["test"] == res["by_precision"]["fp32"]["test"]
    plain = _errors(load_compressor(ckpt), _to_device(load_split(out, "test"), torch.device("cpu")))
    assert res["test"]["mae"] == pytest.approx(plain["mae"], abs=1e-5)  # folded fp32 == the model as trained
    assert abs(res["by_precision"]["bf16"]["test"]["mae"] - plain["mae"]) < 0.05
    with pytest.raises(SystemExit):
        main(["compressor", "train", "--data", str(out), "--stem", "3x3"])
    assert "invalid choice" in capsys.readouterr().err
