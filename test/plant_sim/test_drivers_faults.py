"""The plant drivers in-process: the real-time driver's watchdog when the controller
dies (``on_command_timeout`` brake | hold | zero) and the test-only fault injection on the
outgoing states (:class:`StateFaults`)."""

from __future__ import annotations

import numpy as np
import pytest
from support.drivers import L, arm

from tdc_control.loop.health import Level
from tdc_plant_sim.drivers import RealtimeDriver, StateFaults


def run_until_the_controller_dies(action: str) -> tuple[RealtimeDriver, float, list[float]]:
    """Commands of zero effort for 0.2 s (the horizontal arm starts to fall), then none for
    3 s: (driver, position when the watchdog tripped, positions from then on)."""
    driver = RealtimeDriver(arm(), L, 0, 0.05, 0.1, on_command_timeout=action)
    now = 0.0
    for _ in range(200):
        driver.command(np.zeros(1), None, now)
        now += L
        driver.tick(now)
    trip_position, positions = None, []
    for _ in range(3000):
        now += L
        before = float(driver.plant.measure().position[0])
        if driver.tick(now).report:
            trip_position = before
        if trip_position is not None:
            positions.append(float(driver.plant.measure().position[0]))
    assert trip_position is not None and driver.watchdog_trips == 1
    return driver, trip_position, positions


def test_brake_is_the_default_and_stops_the_arm_where_it_is() -> None:
    assert RealtimeDriver(arm(), L, 0, 0.05, 0.1).on_command_timeout == 'brake'
    driver, tripped_at, positions = run_until_the_controller_dies('brake')
    assert tripped_at < -0.05                          # it was falling when the commands stopped
    assert positions[-1] == pytest.approx(tripped_at, abs=1e-12)
    assert max(positions) - min(positions) < 1e-12
    measurement = driver.plant.measure()
    assert measurement.velocity is None or abs(float(measurement.velocity[0])) < 1e-12
    health = driver.health({})
    assert health.level is Level.ERROR and health.message == 'command timeout: brake engaged'
    # commands resume: the brake is released, the model moves again
    now = 3.3
    driver.command(np.array([50.0]), None, now)
    driver.tick(now + L)
    driver.tick(now + 2 * L)
    assert float(driver.plant.measure().position[0]) > tripped_at
    assert not driver.watchdog_active


def test_zero_lets_the_arm_fall() -> None:
    """The behaviour the issue reports (−0.09 → −1.13 rad in 3 s), kept as an option."""
    _, tripped_at, positions = run_until_the_controller_dies('zero')
    assert positions[-1] < tripped_at - 0.5


def test_hold_applies_the_holding_effort_at_the_trip_position() -> None:
    driver, tripped_at, positions = run_until_the_controller_dies('hold')
    np.testing.assert_allclose(driver.reported_effort,
                               driver.plant.holding_effort(np.array([tripped_at])), atol=1e-12)
    falling = run_until_the_controller_dies('zero')[2]
    assert abs(positions[-1] - tripped_at) < abs(falling[-1] - tripped_at)


def test_an_unknown_action_is_refused_naming_the_field() -> None:
    with pytest.raises(ValueError, match='on_command_timeout.*bogus'):
        RealtimeDriver(arm(), L, 0, 0.05, 0.1, on_command_timeout='bogus')


# ---------------------------------------------------------------------- fault injection
def test_faults_are_off_by_default() -> None:
    faults: StateFaults[int] = StateFaults()
    assert not faults.active
    assert [faults.send(0.0, k) for k in range(5)] == [[k] for k in range(5)]


def test_drops_are_seeded_and_at_the_rate_asked() -> None:
    def run(seed: int) -> list[int]:
        faults: StateFaults[int] = StateFaults(drop=0.05, seed=seed)
        return [s for k in range(10_000) for s in faults.send(k * L, k)]
    first = run(7)
    assert first == run(7) and first != run(8)          # reproducible per seed
    assert first == sorted(set(first))                  # nothing duplicated or reordered
    lost = 10_000 - len(first)
    assert abs(lost - 500) < 4 * np.sqrt(10_000 * 0.05 * 0.95), lost


def test_duplicate_reorder_and_delay() -> None:
    twice: StateFaults[int] = StateFaults(duplicate=1.0)
    assert [twice.send(0.0, k) for k in range(3)] == [[0, 0], [1, 1], [2, 2]]
    swapped: StateFaults[int] = StateFaults(reorder=1.0)
    assert [s for k in range(4) for s in swapped.send(0.0, k)] == [1, 0, 3, 2]
    late: StateFaults[int] = StateFaults(delay_s=0.01)
    assert late.send(0.0, 0) == [] and late.send(0.005, 1) == []
    assert late.due(0.0099) == [] and late.due(0.0101) == [0]
    assert late.send(0.02, 2) == [1] and late.due(0.03) == [2]
    assert late.counts['delayed'] == 3


def test_rates_change_at_run_time_and_are_checked() -> None:
    faults: StateFaults[int] = StateFaults()
    faults.update({'faults.drop': 1.0})                  # a burst: everything lost
    assert faults.send(0.0, 1) == [] and faults.counts['dropped'] == 1
    faults.update({'faults.drop': 0.0})
    assert faults.send(0.0, 2) == [2]
    with pytest.raises(ValueError, match=r'faults.drop: 1.5 must be in \[0, 1\]'):
        faults.update({'faults.drop': 1.5})
