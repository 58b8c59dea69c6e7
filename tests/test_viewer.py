"""Recording format round trip, the viewer driven from code, and the page in a real (headless) browser."""

from __future__ import annotations

import json
import os
import shutil
import time
from pathlib import Path

import numpy as np
import pytest

from quadwarp.recording import Recording, RecordingError, cell_offsets, load_recording, save_recording
from quadwarp.terrain.scene import Boxes, HeightField, Scene, save_scene

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", "--no-first-run"]
REPO = Path(__file__).resolve().parents[1]
T, B = 12, 3
SPEC = {"size": [2.0, 1.0], "resolution": 0.1, "layers": 3}


def _scene() -> Scene:
    x = np.linspace(0, 1, 41)
    heights = 0.05 * np.sin(6 * x)[:, None] * np.ones((1, 41))
    boxes = Boxes.concat([
        Boxes.make([[3.0, 2.0, 0.25]], [0.3, 0.3, 0.25]),
        Boxes.make([[4.0, 2.0, 0.6]], [0.4, 0.8, 0.05], kind=3),  # an overhang
        Boxes.make([[6.0, 5.0, 0.1]], [0.2, 0.2, 0.1], augmentation=True),
    ])
    return Scene(HeightField((0.0, 0.0), 0.25, heights), boxes, meta={"kind": "test"})


def _recording(scene_path: str | None = "scene.json") -> Recording:
    rng = np.random.default_rng(0)
    t = np.arange(T, dtype=np.float32)[:, None]
    x = 2.0 + 0.2 * t + np.arange(B)[None] * 0.0
    y = np.broadcast_to(1.0 + np.arange(B, dtype=np.float32)[None], (T, B))
    poses = np.stack([x, y, np.full((T, B), 0.3), np.full((T, B), 0.1)], -1).astype(np.float32)
    maps = rng.uniform(0, 0.1, (T, 2, 3, 20, 10)).astype(np.float32)
    maps[:, :, 1:] = maps[:, :, :1]
    maps[:, :, 1, 5:10] = 0.55  # an overhang in front of the robots
    maps[:, :, 2, 5:10] = 0.65
    return Recording(
        dt=0.02, poses=poses, goals=np.array([[8.0, 1.0 + i, 0.0] for i in range(B)], np.float32),
        joint_angles=rng.normal(size=(T, B, 12)).astype(np.float32), maps=maps, map_robots=np.array([0, 2]),
        map_spec=SPEC, danger_points=np.array([[0.5, 0.0], [0.8, 0.2], [-0.2, 0.0]], np.float32),
        danger_scores=rng.uniform(0, 1, (T, B, 3)).astype(np.float32), p_danger=rng.uniform(0, 1, (T, B)),
        rewards=rng.normal(size=(T, B)), events=[{"step": 7, "robot": 1, "kind": "goal_reached"}],
        scene_path=scene_path, extras={"neighbours": np.ones((T, B), np.int32)}, meta={"seed": 0},
    )


def _assert_equal(a: Recording, b: Recording) -> None:
    for name in ("poses", "goals", "joint_angles", "maps", "map_robots", "danger_points", "danger_scores",
                 "p_danger", "rewards"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert (a.dt, a.map_spec, a.events, a.scene_path, a.meta, a.pose_z) == \
        (b.dt, b.map_spec, b.events, b.scene_path, b.meta, b.pose_z)
    assert a.extras.keys() == b.extras.keys() and np.array_equal(a.extras["neighbours"], b.extras["neighbours"])


# recording format -------------------------------------------------------------------------------

def test_recording_round_trip_is_atomic(tmp_path):
    rec = _recording()
    path = save_recording(rec, tmp_path / "rec.npz")
    assert sorted(os.listdir(tmp_path)) == ["rec.npz"]  # no temporary file left behind
    back = load_recording(path)
    _assert_equal(rec, back)
    header = json.loads(str(np.load(path)["header"]))
    assert header["format"] == "quadwarp.recording" and header["version"] == 1 and "poses" in header["fields"]
    assert back.yaws()[0, 0] == pytest.approx(0.1) and back.map_index(2) == 1 and back.map_index(1) is None


def test_recording_embeds_scene_and_pose_quaternions(tmp_path):
    scene = _scene()
    rec = _recording(scene_path=None)
    quat = np.zeros((T, B, 4), np.float32)
    quat[..., 2], quat[..., 3] = np.sin(0.2), np.cos(0.2)  # yaw 0.4
    rec.poses = np.concatenate([rec.poses[..., :3], quat], -1)
    rec.scene_json = json.dumps(scene.to_dict())
    back = load_recording(save_recording(rec, tmp_path / "r.npz"))
    np.testing.assert_allclose(back.yaws(), 0.4, atol=1e-6)
    assert len(back.load_scene().boxes) == 3


def test_recording_errors_name_the_field(tmp_path):
    with pytest.raises(RecordingError, match="goals: shape"):
        Recording(dt=0.02, poses=np.zeros((4, 2, 4)), goals=np.zeros((3, 3)))
    with pytest.raises(RecordingError, match="maps: shape .* does not match map_spec"):
        Recording(dt=0.02, poses=np.zeros((4, 2, 4)), goals=np.zeros((2, 3)), maps=np.zeros((4, 1, 3, 8, 8)))
    path = save_recording(_recording(), tmp_path / "rec.npz")
    data = path.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(RecordingError, match="truncated or corrupt"):
        load_recording(tmp_path / "cut.npz")
    (tmp_path / "junk.npz").write_bytes(b"not a zip file at all")
    with pytest.raises(RecordingError, match="truncated or corrupt"):
        load_recording(tmp_path / "junk.npz")
    np.savez(tmp_path / "old.npz", trajectory=np.zeros((2, 1, 4)))
    with pytest.raises(RecordingError, match="header: missing"):
        load_recording(tmp_path / "old.npz")
    npz = dict(np.load(path))
    header = json.loads(str(npz["header"]))
    header["version"] = 99
    npz["header"] = np.array(json.dumps(header))
    np.savez(tmp_path / "future.npz", **npz)
    with pytest.raises(RecordingError, match="header.version: .* got 99"):
        load_recording(tmp_path / "future.npz")


def test_cell_offsets_match_map_spec():
    from quadwarp.kernels.layers import MapSpec

    np.testing.assert_allclose(cell_offsets(SPEC), MapSpec(size=(2.0, 1.0), resolution=0.1).cell_offsets())


# viewer from code -------------------------------------------------------------------------------

@pytest.fixture
def run_dir(tmp_path):
    run = tmp_path / "run"
    save_scene(_scene(), run / "scene.json")
    (run / "config.yaml").write_text("seed: 0\n")
    (run / "checkpoints").mkdir()
    (run / "metrics.csv").write_text("iteration,reward,loss,note\n0,0.1,2.0,a\n1,0.4,1.5,b\n2,0.9,1.1,c\n")
    rec = _recording(scene_path="../scene.json")
    save_recording(rec, run / "recordings" / "a_old.npz")
    time.sleep(0.01)
    save_recording(rec, run / "recordings" / "b_new.npz")
    return run


@pytest.fixture
def viewer():
    from quadwarp.viewer import Viewer

    v = Viewer(port=0)
    yield v
    v.close()


def test_viewer_scene_recording_frames_and_robots(viewer, run_dir):
    src = viewer.open(run_dir)
    assert src.recording.name == "b_new.npz" and viewer.metrics.keys() == {"reward", "loss"}
    h = viewer.handles
    assert {"ground", "boxes", "augmentation", "robots", "goal", "trajectory", "danger"} <= h.keys()
    rec = viewer.recording
    np.testing.assert_allclose(h["robots"].batched_positions, rec.poses[0, :, :3], atol=1e-6)
    viewer.set_frame(5)
    np.testing.assert_allclose(h["robots"].batched_positions, rec.poses[5, :, :3], atol=1e-6)
    assert viewer._gui_step.value == 5 and viewer.set_frame(10_000) == T - 1
    # robot 0: its map's ground layer sits at the map cells around its pose, overhang layers where recorded
    viewer.set_frame(3)
    ground = h["map/layer0"].points.astype(np.float32)
    assert ground.shape == (200, 3)
    np.testing.assert_allclose(ground[:, :2].mean(0), rec.poses[3, 0, :2], atol=2e-2)
    assert h["map/layer1"].visible and len(h["map/layer1"].points) == 5 * 10
    np.testing.assert_allclose(h["map/layer2"].points[:, 2], 0.65, atol=1e-3)
    viewer.set_layer_visible(2, False)
    assert not h["map/layer2"].visible and not viewer._gui_layers[2].value
    np.testing.assert_allclose(h["goal"].position[:2], rec.goals[0, :2], atol=1e-6)
    # robot 1 has no recorded map: the map hides; trajectory and goal follow the robot
    viewer.select_robot(1)
    assert viewer._gui_robot.value == "1" and not h["map/layer0"].visible
    np.testing.assert_allclose(h["goal"].position[:2], rec.goals[1, :2], atol=1e-6)
    np.testing.assert_allclose(h["trajectory"].points[0, 0, :2], rec.poses[0, 1, :2], atol=1e-6)
    assert tuple(h["robots"].batched_colors[1]) != tuple(h["robots"].batched_colors[0])
    viewer._gui_robot.value = "2"  # what the browser's dropdown does
    assert viewer.robot == 2 and h["map/layer0"].visible
    with pytest.raises(IndexError):
        viewer.select_robot(B)


def test_viewer_push_frame_live(viewer):
    viewer.load_scene(_scene())
    for k in range(3):
        poses = np.array([[1.0 + k, 1.0, 0.3, 0.0], [2.0, 2.0 + k, 0.3, 0.5]], np.float32)
        viewer.push_frame(poses, map=np.zeros((3, 20, 10), np.float32), goals=np.zeros((2, 3)))
    assert viewer.recording.num_steps == 3 and viewer.frame == 2
    np.testing.assert_allclose(viewer.handles["robots"].batched_positions[0], [3.0, 1.0, 0.3])


def test_view_cli_errors_and_help(tmp_path, capsys):
    from quadwarp.cli import main

    assert main(["view", str(tmp_path / "missing.json")]) == 1
    assert "file not found" in capsys.readouterr().err
    (tmp_path / "x.txt").write_text("hi")
    assert main(["view", str(tmp_path / "x.txt")]) == 1
    assert "expected a scene (.json), a recording (.npz) or a run folder" in capsys.readouterr().err
    assert main(["view", str(tmp_path)]) == 1
    assert "needs metrics.csv" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["view", "--help"])
    out = capsys.readouterr().out
    assert "--port" in out and "--host" in out and "127.0.0.1" in out and "exit-after" not in out


def test_view_cli_serves_a_scene(tmp_path, capsys):
    from quadwarp.cli import main

    save_scene(_scene(), tmp_path / "s.json")
    assert main(["view", str(tmp_path / "s.json"), "--port", "0", "--exit-after", "0.3"]) == 0
    assert "at http://127.0.0.1:" in capsys.readouterr().out


# real browser -----------------------------------------------------------------------------------

def test_browser_shows_scene_and_play_button_works(viewer, run_dir, tmp_path):
    if not os.path.exists(CHROMIUM):
        pytest.skip(f"no {CHROMIUM} (apt-get install -y chromium)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright missing (pip install playwright)")
    viewer.open(run_dir)
    viewer.select_robot(0)
    viewer.set_frame(4)
    with sync_api.sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 800})
            page.goto(viewer.url)
            page.wait_for_selector("canvas", timeout=20_000)
            deadline = time.monotonic() + 20
            while not viewer.server.get_clients() and time.monotonic() < deadline:
                time.sleep(0.05)
            assert len(viewer.server.get_clients()) == 1
            # the page got the scene: robots, map and the GUI built for this recording
            assert len(viewer.handles["robots"].batched_positions) == B
            page.get_by_text("Layer 2: overhang top (blue)").wait_for(timeout=10_000)
            assert page.get_by_text("reward").count() >= 1  # the metrics plots' titles
            viewer.focus_robot(2.5)
            page.wait_for_timeout(1500)
            start = viewer.frame
            page.get_by_role("button", name="Play").click()
            deadline = time.monotonic() + 10
            while viewer.frame == start and time.monotonic() < deadline:
                time.sleep(0.05)
            assert viewer.playing and viewer.frame != start
            page.get_by_role("button", name="Pause").click()
            deadline = time.monotonic() + 5
            while viewer.playing and time.monotonic() < deadline:
                time.sleep(0.05)
            assert not viewer.playing
            viewer.set_frame(4)
            viewer.focus_robot(2.5)
            page.wait_for_timeout(1000)
            shot = tmp_path / "viewer.png"
            page.screenshot(path=str(shot))
        finally:
            browser.close()
    assert shot.stat().st_size > 10_000
    if os.environ.get("QUADWARP_SCREENSHOT"):  # refresh the README's picture: QUADWARP_SCREENSHOT=1 pytest ...
        shutil.copyfile(shot, REPO / "docs" / "viewer.png")


def test_occupancy_and_compressor_output_round_trip_and_show(viewer, tmp_path):
    from dataclasses import replace

    rec = _recording(scene_path=None)
    occ = np.zeros((T, 2, 100, 20, 10), np.uint8)
    occ[:, 0, 40, 3, 4] = 1  # one voxel: bin 40, cell (3, 4)
    occ[:, 0, 45, 10, 5] = 1
    rec = replace(rec, occupancy=occ, occupancy_z_ref=np.full((T, 2), -1.0, np.float32),
                  occupancy_spec={"resolution": 0.1, "bins": 100, "bin_height": 0.03},
                  predicted_maps=rec.maps + 0.01)
    back = load_recording(save_recording(rec, tmp_path / "perc.npz"))
    np.testing.assert_array_equal(back.occupancy, occ)
    np.testing.assert_allclose(back.predicted_maps, rec.maps + 0.01)
    assert back.occupancy_spec == rec.occupancy_spec
    with pytest.raises(RecordingError, match="occupancy_z_ref"):
        replace(rec, occupancy_z_ref=None)
    with pytest.raises(RecordingError, match="predicted_maps"):
        replace(rec, predicted_maps=np.zeros((T, 2, 3, 4, 4), np.float32))
    viewer.load_scene(_scene())
    viewer.load_recording(back)
    viewer.set_frame(2)
    pts = viewer.handles["occupancy"].points
    assert pts.shape == (2, 3)
    np.testing.assert_allclose(np.sort(pts[:, 2]), [-1.0 + 40.5 * 0.03, -1.0 + 45.5 * 0.03], atol=1e-3)  # viser: float16
    # cell (3, 4) sits at body offset ((3 - 9.5) * 0.1, (4 - 4.5) * 0.1), rotated by the robot's yaw
    x, y, _, yaw = back.poses[2, 0]
    off = np.array([(3 - 9.5) * 0.1, (4 - 4.5) * 0.1])
    want = [x + np.cos(yaw) * off[0] - np.sin(yaw) * off[1], y + np.sin(yaw) * off[0] + np.cos(yaw) * off[1]]
    assert np.min(np.linalg.norm(pts[:, :2] - want, axis=1)) < 5e-3
    assert viewer.handles["predicted"].visible and len(viewer.handles["predicted"].points) >= 200
    viewer.set_overlay_visible("occupancy", False)
    assert not viewer.handles["occupancy"].visible and not viewer._gui_overlays["occupancy"].value


def test_viewer_switches_between_a_folders_recordings(viewer, tmp_path):
    demo = tmp_path / "demo"
    save_scene(_scene(), demo / "scene.json")
    save_recording(_recording(scene_path="scene.json"), demo / "recording.npz")
    walk = _recording(scene_path="scene.json")
    save_scene(_scene(), demo / "walk" / "scene.json")
    save_recording(walk, demo / "walk" / "recording.npz")
    src = viewer.open(demo)
    assert src.recording.name == "recording.npz" and src.recording.parent == demo
    assert [str(p.relative_to(demo)) for p in src.recordings] == ["recording.npz", "walk/recording.npz"]
    assert viewer._gui_recording.visible and viewer._gui_recording.options == ("recording.npz", "walk/recording.npz")
    viewer.set_frame(4)
    before = viewer.recording
    viewer._gui_recording.value = "walk/recording.npz"  # what the browser's dropdown does
    assert viewer.recording is not before and viewer.frame == 0 and viewer._gui_recording.value == "walk/recording.npz"
    with pytest.raises(KeyError, match="no recording"):
        viewer.select_recording("nope.npz")
    viewer.open(demo / "recording.npz")  # a single recording: no dropdown
    assert not viewer._gui_recording.visible
