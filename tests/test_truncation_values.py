"""experiments/truncation_values.py end to end on the CPU with 2 robots (Newton worlds: slow)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

SCRIPT = Path(__file__).resolve().parents[1] / "experiments" / "truncation_values.py"


@pytest.mark.slow
def test_truncation_values_counts_a_time_out(capsys):
    spec = importlib.util.spec_from_file_location("truncation_values", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    # 0.1 s episodes: both robots time out at step 5 (and again at 10)
    r = module.main(["--num-envs", "2", "--steps", "10", "env.terrain.rows=2", "env.terrain.cols_per_kind=1",
                     "env.terrain.kinds=[flat,rough]", "env.terminations.episode_length_s=0.1"])
    assert r["steps"] == 20 and r["truncations"] == 4 and r["truncations_per_1000"] == 200.0
    assert 0 < r["abs_td_error"]["median"] <= r["abs_td_error"]["p99"]
    gap = r["truncation_value_gap"]
    assert gap["min"] <= gap["mean"] <= gap["max"] and gap["std"] >= 0
    assert r["by_cause"]["time_out"]["n"] == 4 and r["by_cause"]["terrain_edge_or_non_finite"] is None
