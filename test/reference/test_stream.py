"""Reference streams sampled at the tick (ROS-free); trajectories: test_trajectory.py."""

from __future__ import annotations

import numpy as np
import pytest

from tdc_control.reference.stream import Knot, ReferenceStream, interpolate, make_knot


def knot(t: float, p: float, v: float | None = None, a: float | None = None) -> Knot:
    return make_knot(t, 1, [p], None if v is None else [v], None if a is None else [a])


def test_linear_with_positions_only() -> None:
    sample = interpolate(knot(1.0, 0.0), knot(3.0, 4.0), 1.5)
    assert sample.position[0] == pytest.approx(1.0)
    assert sample.velocity is not None and sample.velocity[0] == pytest.approx(2.0)
    assert sample.acceleration is None


def test_cubic_meets_both_knots_with_their_velocities() -> None:
    a, b = knot(0.0, 1.0, 0.5), knot(0.4, -2.0, 3.0)
    start, end = interpolate(a, b, 0.0), interpolate(a, b, 0.4)
    assert start.position[0] == pytest.approx(1.0) and start.velocity[0] == pytest.approx(0.5)
    assert end.position[0] == pytest.approx(-2.0) and end.velocity[0] == pytest.approx(3.0)
    # a cubic reproduces a cubic exactly: p(t) = 1 + 0.5t + c2 t² + c3 t³
    mid = interpolate(a, b, 0.1)
    h = 1e-6
    slope = (interpolate(a, b, 0.1 + h).position - interpolate(a, b, 0.1 - h).position) / (2 * h)
    assert mid.velocity[0] == pytest.approx(slope[0], rel=1e-6)


def test_quintic_matches_position_velocity_acceleration_at_both_ends() -> None:
    a, b = knot(2.0, 0.3, -1.0, 4.0), knot(2.5, 0.1, 2.0, -3.0)
    for t, expected in ((2.0, (0.3, -1.0, 4.0)), (2.5, (0.1, 2.0, -3.0))):
        s = interpolate(a, b, t)
        assert (s.position[0], s.velocity[0], s.acceleration[0]) == pytest.approx(expected)


def test_quintic_reproduces_a_quintic_polynomial() -> None:
    coefficients = np.array([0.2, -1.0, 0.5, 3.0, -2.0, 0.7])   # p(t) = Σ c_i t^i
    poly = np.polynomial.Polynomial(coefficients)
    d1, d2 = poly.deriv(1), poly.deriv(2)
    a = knot(0.0, poly(0.0), d1(0.0), d2(0.0))
    b = knot(1.3, poly(1.3), d1(1.3), d2(1.3))
    for t in np.linspace(0.0, 1.3, 7):
        s = interpolate(a, b, float(t))
        assert s.position[0] == pytest.approx(poly(t), abs=1e-12)
        assert s.acceleration[0] == pytest.approx(d2(t), abs=1e-9)


def test_stream_interpolates_between_bracketing_knots_in_any_arrival_order() -> None:
    stream = ReferenceStream(1, timeout=0.5)
    for t in (0.02, 0.0, 0.01, 0.03):
        stream.add(knot(t, 10.0 * t))
    sample, status = stream.sample(0.015)
    assert status == 'ok' and sample is not None
    assert sample.position[0] == pytest.approx(0.15)


def test_stream_holds_before_first_then_times_out_after_last() -> None:
    stream = ReferenceStream(1, timeout=0.1)
    assert stream.sample(0.0) == (None, 'empty')
    stream.add(knot(1.0, 2.0, 0.5))
    stream.add(knot(1.1, 3.0, 0.5))
    early, status = stream.sample(0.5)
    assert status == 'early' and early is not None and early.position[0] == 2.0
    hold, status = stream.sample(1.15)
    assert status == 'hold' and hold is not None and hold.position[0] == 3.0
    assert hold.velocity is not None and hold.velocity[0] == 0.0
    stale, status = stream.sample(1.3)
    assert status == 'stale' and stale is not None and stale.position[0] == 3.0


def test_stream_prunes_old_knots_but_keeps_the_bracket() -> None:
    stream = ReferenceStream(1, timeout=1.0)
    for i in range(100):
        stream.add(knot(i * 0.01, float(i)))
    sample, _ = stream.sample(0.505)
    assert sample is not None and sample.position[0] == pytest.approx(50.5)
    assert len(stream) < 60
    again, _ = stream.sample(0.505)
    assert again is not None and again.position[0] == pytest.approx(50.5)


def test_knot_validation_names_field_and_rule() -> None:
    with pytest.raises(ValueError, match='reference.position: 2 values; expected 1'):
        make_knot(0.0, 1, [1.0, 2.0])
    with pytest.raises(ValueError, match='reference.velocity.*finite'):
        make_knot(0.0, 1, [1.0], [float('nan')])
    assert make_knot(0.0, 1, [1.0], []).velocity is None


def test_smooth_stream_gives_smooth_second_differences() -> None:
    """What TDCIM sees: θ_d(k) − 2θ_d(k−1) + θ_d(k−2) over L² stays near θ̈_d for a cubic
    stream at 100 Hz sampled at 1 kHz out of step (no spikes at the knots)."""
    omega = 2.0 * np.pi * 0.2
    stream = ReferenceStream(1, timeout=1.0)
    for i in range(300):
        t = 0.0037 + 0.01 * i
        stream.add(make_knot(t, 1, [np.sin(omega * t)], [omega * np.cos(omega * t)]))
    times = 0.1 + 0.001 * np.arange(2000)
    theta = np.array([stream.sample(float(t))[0].position[0] for t in times])
    second = np.diff(theta, 2) / 1e-6
    exact = -omega**2 * np.sin(omega * times[1:-1])
    assert np.max(np.abs(second - exact)) < 0.05 * omega**2
