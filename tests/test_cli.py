"""The command line end to end: terrain, map, bench and demo, and how bad input is reported."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from quadwarp.cli import main


def run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "quadwarp", *args], capture_output=True, text=True, timeout=300)


def test_generate_show_and_map(tmp_path, capsys):
    scene = tmp_path / "gap.json"
    assert main(["terrain", "generate", "--kind", "gap", "--difficulty", "0.6", "--seed", "3", "--out", str(scene)]) == 0
    assert json.loads(capsys.readouterr().out)["meta"]["kind"] == "gap"
    assert main(["terrain", "show", str(scene)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["heightfield"]["samples"][0] > 10
    out = tmp_path / "m.npy"
    assert main(["map", str(scene), "--pose", "0", "0", "0", "--pose", "1", "0", "1.57", "--size", "1.6", "0.8",
                 "--res", "0.2", "--layers", "5", "--out", str(out)]) == 0
    maps = np.load(out)
    assert maps.shape == (2, 5, 8, 4) and maps.dtype == np.float32 and np.isfinite(maps).all()
    # the gap tile is a centre platform ringed by a pit: the pit shows up in the 1.6 m map somewhere
    assert maps[:, 0].min() < -0.5
    mesh = tmp_path / "gap.obj"
    assert main(["terrain", "export", str(scene), "--out", str(mesh)]) == 0
    import trimesh

    loaded = trimesh.load(mesh, force="mesh", process=False)
    nx, ny = summary["heightfield"]["samples"]
    assert len(loaded.faces) == 2 * (nx - 1) * (ny - 1) + 12 * summary["boxes"]


def test_bad_input_is_reported_without_traceback(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({"heightfield": {"origin": [0, 0], "resolution": -1, "heights": [[0, 0], [0, 0]]}}))
    r = run_cli("map", str(bad), "--pose", "0", "0", "0", "--out", str(tmp_path / "m.npy"))
    assert r.returncode == 1 and "heightfield.resolution" in r.stderr and "Traceback" not in r.stderr
    r = run_cli("map", str(tmp_path / "missing.json"), "--pose", "0", "0", "0", "--out", str(tmp_path / "m.npy"))
    assert r.returncode == 1 and "not found" in r.stderr
    r = run_cli("map", str(bad), "--pose", "0", "0", "--out", "x.npy")
    assert r.returncode == 2 and "usage:" in r.stderr
    r = run_cli("map", str(bad), "--pose", "0", "0", "0", "--res", "-0.1", "--out", "x.npy")
    assert r.returncode == 2 and "--res" in r.stderr
    r = run_cli("terrain", "generate", "--kind", "moon", "--out", "x.json")
    assert r.returncode == 2 and "invalid choice" in r.stderr
    r = run_cli("terrain", "generate", "--kind", "gap", "--difficulty", "1.5", "--out", "x.json")
    assert r.returncode == 2 and "--difficulty" in r.stderr
    r = run_cli("map", str(bad), "--pose", "0", "0", "0", "--layers", "2", "--out", "x.npy")
    assert r.returncode == 2 and "odd" in r.stderr
    r = run_cli("bench", "maps", "--device", "cuda:7")
    assert r.returncode == 2 and "no Warp device" in r.stderr


@pytest.mark.parametrize("command", [["--help"], ["terrain", "generate", "--help"], ["map", "--help"],
                                     ["bench", "maps", "--help"], ["demo", "--help"]])
def test_help(command, capsys):
    with pytest.raises(SystemExit) as e:
        main(command)
    assert e.value.code == 0
    assert "usage: quadwarp" in capsys.readouterr().out


def test_bench_maps_prints_json(capsys):
    assert main(["bench", "maps", "--envs", "4", "--boxes", "100", "--no-nav"]) == 0
    row = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert row["columns"] == 4 * 200 and row["max_abs_diff_m"] < 1e-3 and row["speedup"] > 0


def test_bench_terrain_prints_walls_and_layout(capsys):
    assert main(["bench", "terrain", "--walls", "3", "env.terrain.rows=2", "env.terrain.cols_per_kind=1",
                 "env.terrain.resolution=0.1"]) == 0
    walls, layout = (json.loads(line) for line in capsys.readouterr().out.strip().splitlines()[-2:])
    assert walls["case"] == "walls" and walls["walls"] == 3 and walls["samples_differing"] == 0
    assert walls["reference_ms"] > 0 and walls["ours_ms"] > 0 and walls["samples"] == 81 ** 2
    assert layout["case"] == "layout" and layout["tiles"] == 4 and layout["kinds"] == ["enclosure", "boxes_climb"]
    assert layout["samples"] > 0 and layout["seconds"] > 0


def test_demo_headless(tmp_path, capsys):
    assert main(["demo", "--headless", "--robots", "3", "--steps", "40", "--walk-steps", "0",
                 "--out", str(tmp_path)]) == 0
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["robots"] == 3 and summary["mean_progress_m"] > 0.3
    from quadwarp.recording import load_recording

    rec = load_recording(tmp_path / "recording.npz")
    assert rec.poses.shape == (40, 3, 4) and rec.maps.shape == (40, 1, 3, 20, 10)


@pytest.mark.slow
def test_demo_walks_the_shipped_policy_in_physics(tmp_path):
    assert main(["demo", "--headless", "--robots", "2", "--steps", "5", "--walk-robots", "2", "--walk-steps", "15",
                 "--out", str(tmp_path)]) == 0
    walk = json.loads((tmp_path / "summary.json").read_text())["walk"]
    assert walk["mean_lin_vel_error_mps"] >= 0 and 0 <= walk["fall_rate"] <= 1
    from quadwarp.recording import load_recording

    rec = load_recording(tmp_path / "walk" / "recording.npz")
    assert rec.poses.shape == (15, 2, 7) and rec.load_scene().heightfield.shape[0] > 10


def test_demo_serves_the_viewer(tmp_path):
    r = run_cli("demo", "--robots", "2", "--steps", "5", "--walk-steps", "0", "--out", str(tmp_path), "--port", "0",
                "--exit-after", "1")
    assert r.returncode == 0, r.stderr
    assert "viewer at http://127.0.0.1:" in r.stdout
