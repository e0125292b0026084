"""The effort limits of a law: saturation, and the doubling slew limit after a switch."""

from __future__ import annotations

import numpy as np
import pytest

from tdc_control.laws.limits import Saturation, SlewLimit
from tdc_control.laws.vectors import PathVectors

LIMIT = np.array([1.0, 2.0])


@pytest.mark.parametrize('scalar', [True, False])
def test_saturation_clamps_each_joint_to_its_limit(scalar: bool) -> None:
    saturation = Saturation(LIMIT, PathVectors(2, scalar))
    inside = [0.5, -1.5] if scalar else np.array([0.5, -1.5])
    assert np.asarray(saturation.clamp(inside)).tolist() == [0.5, -1.5]
    raw = [3.0, -5.0] if scalar else np.array([3.0, -5.0])
    assert np.asarray(saturation.clamp(raw)).tolist() == [1.0, -2.0]


def test_within_the_smallest_limit_the_float_path_does_not_clamp() -> None:
    raw = [0.5, -0.9]
    assert Saturation(LIMIT, PathVectors(2, True)).clamp(raw) is raw


def test_no_finite_limit_leaves_the_effort_as_computed() -> None:
    saturation = Saturation(np.full(2, np.inf), PathVectors(2, True))
    assert not saturation.limited
    raw = [1e30, -1e30]
    assert saturation.clamp(raw) is raw


@pytest.mark.parametrize('scalar', [True, False])
def test_slew_limit_doubles_per_tick_from_the_last_step(scalar: bool) -> None:
    effort_prev = np.zeros(2)
    slew: SlewLimit | None = SlewLimit.start(np.array([0.01, 0.02]), effort_prev, 64)
    moves = []
    while slew is not None and len(moves) < 3:
        effort, slew = slew.apply([10.0, -10.0], effort_prev, np.full(2, 100.0), scalar)
        assert isinstance(effort, tuple if scalar else np.ndarray)
        moves.append(np.asarray(effort) - effort_prev)
        effort_prev = np.asarray(effort, dtype=float)
    assert np.allclose(moves, [[0.01, -0.02], [0.02, -0.04], [0.04, -0.08]])


def test_slew_limit_ends_after_its_ticks_or_beyond_the_effort_range() -> None:
    zero = np.zeros(1)
    _, after = SlewLimit.start(np.array([1.0]), zero, 1).apply([5.0], zero, np.full(1, 9.0),
                                                                False)
    assert after is None                                   # its one tick is used
    _, after = SlewLimit.start(np.array([1.0]), zero, 64).apply([5.0], zero, np.full(1, 0.9),
                                                                False)
    assert after is None                                   # 2·limit already exceeds 2·0.9


def test_a_zero_step_still_gets_moving() -> None:
    slew = SlewLimit.start(np.zeros(1), np.array([3.0]), 64)
    assert slew.limit.tolist() == [3e-6]                   # the floor, 1e-6 of the effort
