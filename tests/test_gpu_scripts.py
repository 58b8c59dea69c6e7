"""experiments/gpu/bring_home.sh: a segment's tar lands in its run folder under .gpu/resume (run in a scratch dir)."""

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
