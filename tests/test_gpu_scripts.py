"""experiments/gpu: bring_home.sh puts a segment's tars into its run folder under .gpu/resume (run in a scratch dir);
aot_cache.py compiles a loaded Warp module for sm_90 (PTX and CUBIN) on the CPU and packs it."""

from __future__ import annotations

import subprocess
import tarfile
from pathlib import Path

SCRIPT = Path(__file__).resolve().parents[1] / "experiments" / "gpu" / "bring_home.sh"


def _tar(tmp: Path, run_name: str | None) -> Path:
    seg = tmp / "seg" / "leap"
    seg.mkdir(parents=True)
    for name, text in (("metrics.csv", "iteration,env_steps\n7,70\n"), ("config.yaml", "env: {}\n"),
                       ("latest.pt", "L"), ("policy.pt", "P"), ("segments.jsonl", "{}\n")):
        (seg / name).write_text(text)
    if run_name:
        (seg / "RUN").write_text(run_name + "\n")
    out = tmp / "leap.tar"
    with tarfile.open(out, "w") as t:
        t.add(seg, arcname="leap")
    return out


def test_bring_home_fills_the_run_folder(tmp_path):
    tar = _tar(tmp_path, "20261213-194300")
    res = subprocess.run(["bash", str(SCRIPT), str(tar)], cwd=tmp_path, capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    run = tmp_path / ".gpu" / "resume" / "leap" / "20261213-194300"
    assert (run / "checkpoints" / "latest.pt").read_text() == "L" and (run / "checkpoints" / "policy.pt").is_file()
    assert (run / "segments.jsonl").is_file() and "iteration 7" in res.stdout


def test_bring_home_without_a_run_name_says_so(tmp_path):
    res = subprocess.run(["bash", str(SCRIPT), str(_tar(tmp_path, None))], cwd=tmp_path, capture_output=True,
                         text=True)
    assert res.returncode == 1 and "no RUN file" in res.stderr and not (tmp_path / ".gpu").exists()


def test_bring_home_puts_a_segments_snapshots_beside_its_run(tmp_path):
    """climb_snapshots.tar (train_segment.sh: RUN and snapshots/policy_<it>.pt) lands in RUN/snapshots/, before or
    after the run's own tar."""
    snap = tmp_path / "snap" / "leap"
    (snap / "snapshots").mkdir(parents=True)
    (snap / "RUN").write_text("20261213-194300\n")
    for it in (100, 200):
        (snap / "snapshots" / f"policy_{it}.pt").write_text(str(it))
    tar = tmp_path / "leap_snapshots.tar"
    with tarfile.open(tar, "w") as t:
        t.add(snap, arcname="leap")
    res = subprocess.run(["bash", str(SCRIPT), str(tar), str(_tar(tmp_path, "20261213-194300"))], cwd=tmp_path,
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stderr
    run = tmp_path / ".gpu" / "resume" / "leap" / "20261213-194300"
    assert (run / "snapshots" / "policy_200.pt").read_text() == "200" and (run / "checkpoints" / "policy.pt").is_file()
    assert "policy_100.pt policy_200.pt" in res.stdout and "iteration 7" in res.stdout


def test_aot_cache_compiles_a_loaded_module_for_sm90_and_packs_it(tmp_path):
    import importlib.util

    import numpy as np
    import warp as wp

    spec = importlib.util.spec_from_file_location("aot_cache", SCRIPT.parent / "aot_cache.py")
    aot = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(aot)

    @wp.kernel
    def _triple(a: wp.array(dtype=wp.float32)):
        a[wp.tid()] = a[wp.tid()] * 3.0

    a = wp.array(np.ones(4, np.float32), device="cpu")
    wp.launch(_triple, dim=4, inputs=[a], device="cpu")
    module = _triple.module
    assert module in aot.loaded_modules()
    out = tmp_path / "mod"
    summary = aot.compile_modules([module], 90, module_dir=str(out))
    assert summary["modules"] == 1 and summary["failed"] == []
    ident = module.get_module_identifier()
    assert (out / f"{ident}.sm90.ptx").stat().st_size > 0 and (out / f"{ident}.sm90.cubin").stat().st_size > 0
    tar = tmp_path / "cache.tar.xz"
    aot.pack(out, tar)
    listing = subprocess.run(["tar", "-tJf", str(tar)], capture_output=True, text=True, check=True).stdout
    assert f"./{ident}.sm90.cubin" in listing.split() and not list(tmp_path.glob("*.tmp"))  # no temp file left
