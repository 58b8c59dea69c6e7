"""Profiling: ``StageTimer`` on a fake clock (fast), ``quadwarp bench env`` and ``quadwarp profile`` on 4 CPU worlds
(slow: builds Newton worlds)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import torch

from quadwarp.benchmarks.env import WALK
from quadwarp.cli import main
from quadwarp.profiling import StageTimer

TINY_PPO = ["ppo.num_steps_per_env=3", "ppo.num_learning_epochs=1", "ppo.num_mini_batches=2"]


class FakeClock:
    """Returns 0, then advances by the next of ``steps`` at every read."""

    def __init__(self, *steps: float):
        self.t, self.steps, self.reads = 0.0, list(steps), 0

    def __call__(self) -> float:
        self.reads += 1
        t = self.t
        if self.steps:
            self.t += self.steps.pop(0)
        return t


def test_stage_timer_accumulates_seconds_and_calls_on_a_fake_clock():
    syncs = []
    timer = StageTimer(enabled=True, clock=FakeClock(0.5, 1.0, 0.25, 2.0, 0.125, 4.0), sync=lambda: syncs.append(1))
    with timer.stage("physics"):   # reads at t=0, t=0.5
        pass
    with timer.stage("maps"):      # t=1.5, t=1.75
        pass
    with timer.stage("physics"):   # t=3.75, t=3.875
        with timer.stage("maps"):  # nested: part of physics, not counted twice
            pass
    assert timer.seconds == {"physics": 0.625, "maps": 0.25}
    assert timer.calls == {"physics": 2, "maps": 1}
    assert timer.total_s == 0.875
    assert len(syncs) == 6  # both edges of each (outer) stage
    timer.reset()
    assert timer.seconds == {} and timer.calls == {}


def test_stage_timer_charges_a_stage_that_raises():
    timer = StageTimer(enabled=True, clock=FakeClock(2.0))
    with pytest.raises(RuntimeError), timer.stage("physics"):
        raise RuntimeError("boom")
    assert timer.seconds == {"physics": 2.0}
    with timer.stage("maps"):  # the failed stage closed: the next one counts
        pass
    assert "maps" in timer.seconds


def test_disabled_stage_timer_adds_no_entries_and_reads_no_clock():
    clock = FakeClock(1.0)
    syncs = []
    timer = StageTimer(enabled=False, clock=clock, sync=lambda: syncs.append(1))
    for name in ("physics", "maps", "physics"):
        with timer.stage(name):
            pass
    assert timer.seconds == {} and timer.calls == {}
    assert clock.reads == 0 and syncs == []
    assert timer.stage("a") is timer.stage("b")  # one shared no-op context, nothing made per call


@pytest.mark.slow
def test_bench_env_prints_four_stages_with_positive_rates(capsys):
    assert main(["bench", "env", "--device", "cpu", "--steps", "3", *TINY_PPO]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines() if line.startswith("{")]
    assert [r["stage"] for r in rows] == ["warmup", "physics", "physics_map", "env_step", "train_iteration"]
    warm, *stages = rows
    assert warm["build_s"] > 0 and warm["warmup_s"] > 0
    for r in stages:
        assert r["bench"] == "env" and r["card"] == "cpu" and r["num_envs"] == 4
        assert r["seconds"] > 0 and r["env_steps_per_s"] > 0
        assert r["env_steps_per_s"] == pytest.approx(4 * r["steps"] / r["seconds"], rel=0.01)
    assert [r["steps"] for r in stages] == [3, 3, 3, 3]  # train: 1 iteration x num_steps_per_env=3


@pytest.mark.slow
def test_profile_stages_add_up_to_the_measured_step_time(capsys):
    assert main(["profile", str(WALK), "--device", "cpu", "--steps", "4", "--json-only",
                 *TINY_PPO]) == 0
    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    stages = report["stages"]
    for name in ("policy_inference", "physics", "maps", "observations_rewards", "ppo_update"):
        assert stages[name]["calls"] > 0 and stages[name]["ms_per_step"] > 0, name
    assert stages["physics"]["calls"] == 4 and stages["ppo_update"]["calls"] == 1
    # the env and actor stages, each timed on its own, cover the independently measured rollout loop
    assert report["stages_in_loop_s"] == pytest.approx(report["loop_s"], rel=0.10)
    assert sum(s["share"] for s in stages.values()) == pytest.approx(1.0, abs=0.01)
    assert report["env_steps_per_s"] > 0 and report["peak_gpu_memory"] is None and report["kernels"] is None


def test_host_reads_finds_value_copies_and_skips_allowed_functions():
    from quadwarp.profiling import host_reads

    x = torch.ones(3)

    def branchy():
        if x.sum() > 0:  # __bool__
            return float(x[0]) + x.tolist()[1]  # __float__, tolist
        return 0.0

    def allowed_reader():
        return x.max().item()

    calls = host_reads(lambda: (branchy(), allowed_reader(), x * 2, torch.as_tensor(x), torch.tensor([1.0, 2.0])),
                       allowed={"allowed_reader"})
    assert [c.split(":")[0] for c in calls] == ["__bool__", "__float__", "tolist", "tensor"], calls
    assert host_reads(lambda: (x * 2).sum()) == []


def test_device_synchronizer_keeps_stdout_clean():
    """A torch-only command that prints JSON (compressor eval on CUDA) starts Warp through the synchroniser: the
    Warp banner must not land on stdout (in a fresh process, where Warp is not initialized yet)."""
    import subprocess
    import sys

    code = "from quadwarp.profiling import device_synchronizer; sync = device_synchronizer('cuda:0')"
    if torch.cuda.is_available():  # and the sync works before anything else started Warp
        code += "; sync()"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         cwd=Path(__file__).resolve().parents[1])
    assert res.returncode == 0, res.stderr[-2000:]
    assert res.stdout == ""
