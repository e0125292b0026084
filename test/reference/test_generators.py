"""Reference generators: eq. (33) of paper 000 and its closed-form derivatives."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdc_control.reference.generators import Reference, tick_time_s


def test_eq33_values_in_radians():
    ref = Reference('eq33', 1)
    for t in (0.0, 0.7, 2.5, 9.3):
        expected_deg = 10 * (1 - math.exp(-2 * math.pi * t / 5)) * math.sin(-2 * math.pi * t / 5)
        assert ref.sample(t).position[0] == pytest.approx(math.radians(expected_deg),
                                                          abs=1e-15)


@pytest.mark.parametrize('generator', ['eq33', 'sine'])
def test_derivatives_match_numerical_differentiation(generator):
    ref = Reference(generator, 2, amplitude=[0.2, 0.1], frequency=[0.2, 1.5], start_time=0.3,
                    offset=[0.1, -0.2])
    times = np.linspace(0.5, 4.0, 50)
    h = 1e-5
    pos, vel, acc = ref.sample_many(times)
    plus, _, _ = ref.sample_many(times + h)
    minus, _, _ = ref.sample_many(times - h)
    assert vel == pytest.approx((plus - minus) / (2 * h), rel=1e-6, abs=1e-8)
    assert acc == pytest.approx((plus - 2 * pos + minus) / h**2, rel=1e-4, abs=1e-4)


def test_step_and_hold():
    step = Reference('step', 1, amplitude=0.0872664626, start_time=0.5, offset=0.1)
    assert step.sample(0.49).position[0] == 0.1
    assert step.sample(0.5).position[0] == pytest.approx(0.1 + 0.0872664626)
    assert step.sample(0.5).velocity is None
    hold = Reference('hold', 2, offset=[0.3, -0.4])
    assert list(hold.sample(7.0).position) == [0.3, -0.4]


def test_before_start_time_is_the_offset():
    ref = Reference('sine', 1, amplitude=1.0, frequency=1.0, start_time=2.0, offset=0.5)
    assert ref.sample(1.0).position[0] == 0.5 and ref.sample(1.0).velocity[0] == 0.0


def test_invalid_reference_parameters():
    with pytest.raises(ValueError, match="reference.generator: 'ramp' is not one of"):
        Reference('ramp', 1)
    with pytest.raises(ValueError, match='reference.frequency: -1.0 must be >= 0'):
        Reference('sine', 1, frequency=-1.0)


@pytest.mark.parametrize('period', [1e-3, 5e-4, 2e-3, 1.0 / 3.0e3])
def test_tick_time_is_k_times_l_on_the_grid_and_one_tick_equals_the_array_path(period):
    period_ns = int(round(period * 1e9))
    ticks = np.arange(0, 200_000, 997, dtype=np.int64)
    on_grid = ticks * period_ns
    off_grid = on_grid + 12_345                     # a stamp between two ticks
    deltas = np.concatenate([on_grid, off_grid])
    many = tick_time_s(deltas, period)
    one = np.array([tick_time_s(int(d), period) for d in deltas])
    assert np.array_equal(one, many)                # bit for bit, both branches
    assert np.array_equal(many[:ticks.size], ticks * period)   # k·L as the in-process loop
    assert np.array_equal(many[ticks.size:], off_grid * 1e-9)
    assert isinstance(tick_time_s(np.int64(period_ns), period), float)
