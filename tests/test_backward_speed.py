"""experiments/backward_speed.py: its speed binning and argument checks (the evaluation itself: tests/test_skills)."""

from __future__ import annotations

import numpy as np
import pytest


@pytest.fixture
def m(experiment):
    return experiment("backward_speed")


def test_speed_by_time_bins_the_backward_phase_of_counted_worlds(m):
    # 2 worlds, 6 steps: world 0 starts back at step 1 and fails after its 3rd back step; world 1 at step 2
    back = np.array([[0, 0], [1, 0], [2, 1], [3, 2], [3, 3], [3, 4]])
    vx = np.array([[0.9, 0.9], [0.1, 0.9], [-0.3, 0.2], [-0.5, -0.4], [9.0, -0.6], [9.0, -0.6]])
    counted = np.array([[1, 1], [1, 1], [1, 1], [1, 1], [0, 1], [0, 1]], bool)  # world 0 done after step 3
    speed, worlds = m.speed_by_time(back, vx, counted, steps_per_bin=2, bins=3)
    # bin 0: back steps 1-2 (0.1, -0.3 | 0.2, -0.4); bin 1: back steps 3-4 (-0.5 | -0.6, -0.6); bin 2: none
    assert speed == [round((0.1 - 0.3 + 0.2 - 0.4) / 4, 3), round((-0.5 - 0.6 - 0.6) / 3, 3), None]
    assert worlds == [2, 2, 0]  # both worlds reach back step 3, counted there


def test_bad_arguments_are_named(m):
    for bad in (["--trials", "0"], ["--bin", "0"], ["--speed", "-1"]):
        with pytest.raises(SystemExit):
            m.main(bad)


def test_miss_bands_count_the_crossed_misses_by_how_far_they_walked_back(m):
    back = np.array([0.1, 0.3, 0.95, 1.2, 0.8, -np.inf, 0.5, 2.0])
    crossed = np.array([1, 1, 1, 1, 1, 1, 1, 0], bool)
    success = np.array([0, 0, 0, 1, 0, 0, 0, 0], bool)  # 1.2: a success; 2.0: did not cross
    bands = m.miss_bands(back, crossed, success)
    # -inf (crossed, ended before a backward step: cross_x - inf) counts as 0; 0.5 opens its band
    assert bands == {"<0.25": 2, "0.25-0.5": 1, "0.5-0.75": 1, "0.75-0.9": 1, ">=0.9": 1}
    assert sum(bands.values()) == int((crossed & ~success).sum())


def test_time_to_back_reads_the_first_backward_step_at_the_distance(m):
    # 3 worlds, 4 steps, dt 0.5: world 0 reaches 1 m at back step 2, world 1 at back step 3, world 2 never
    back = np.array([[0, 0, 0], [1, 1, 1], [2, 2, 2], [3, 3, 3]])
    walked = np.array([[-np.inf] * 3, [0.4, 0.3, 0.2], [1.1, 0.8, 0.5], [1.1, 1.0, 0.6]])
    assert m.time_to_back(back, walked, np.array([1, 1, 0], bool), 0.5) == {"median": 1.25, "max": 1.5}
    assert m.time_to_back(back, walked, np.array([0, 0, 0], bool), 0.5) is None
