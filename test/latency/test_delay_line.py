"""The transport delay line (latency.delay_line, latency.model): each command takes effect
its latency after its sample; seeded draws."""

from __future__ import annotations

import json

import numpy as np
import pytest
from support.loop_validation import (
    CONFIG,
    PERIOD,
)

from tdc_control import cli
from tdc_control.latency.delay_line import DelayLine
from tdc_control.latency.model import LatencyModel
from tdc_plant_sim.plant import Measurement


class _RecordingPlant:
    """A plant that records (effort, duration) and reports the effort it holds."""

    n_joints = 1
    joint_names = ('j',)

    def __init__(self) -> None:
        self.effort = np.zeros(1)
        self.steps: list[tuple[float, float]] = []

    def step(self, effort: np.ndarray, duration: float) -> None:
        self.effort = np.array(effort, dtype=float)
        self.steps.append((float(effort[0]), duration))

    def measure(self) -> Measurement:
        return Measurement(np.zeros(1), None, self.effort.copy())


def test_delay_line_applies_each_command_latency_after_its_sample() -> None:
    plant = _RecordingPlant()
    line = DelayLine(LatencyModel('constant', 0.0013), PERIOD, plant)
    reported = [line.step(np.array([float(k + 1)]))[0] for k in range(4)]
    # Command k (value k + 1) arrives at k·L + 1.3 ms: in period k + 1, 0.3 ms in.
    durations = [d for _, d in plant.steps]
    values = [v for v, _ in plant.steps]
    assert values[:3] == [0.0, 0.0, 1.0]
    assert sum(durations) == pytest.approx(4 * PERIOD)
    assert durations[1] == pytest.approx(0.0003) and durations[2] == pytest.approx(0.0007)
    assert reported[0] == 0.0 and reported[1] == pytest.approx(0.7 * 1.0)
    assert reported[2] == pytest.approx(0.3 * 1.0 + 0.7 * 2.0)
    # Seeded distributions: the same seed, the same delays; no negative normal draws.
    a = LatencyModel.parse('normal:0.0003:0.0005', seed=3).generator()
    b = LatencyModel.parse('normal:0.0003:0.0005', seed=3).generator()
    draws = [a() for _ in range(200)]
    assert draws == [b() for _ in range(200)] and min(draws) >= 0.0
    with pytest.raises(ValueError, match='latency'):
        LatencyModel.parse('uniform:0.5')


def test_tdc_sim_latency_option_is_seeded(capsys) -> None:
    base = ['sim', '--controller', str(CONFIG / 'tdcim.yaml'), '--plant',
            str(CONFIG / 'arm_1dof.yaml'), '--duration', '1', '--json']
    runs = []
    for extra in ([], ['--latency', 'normal:0.0003:0.0001'],
                  ['--latency', 'normal:0.0003:0.0001'],
                  ['--latency', 'normal:0.0003:0.0001', '--latency-seed', '9']):
        assert cli.main(base + extra) == 0
        runs.append(json.loads(capsys.readouterr().out)['rms_error_rad'][0])
    assert runs[1] == runs[2] and runs[1] != runs[3] and runs[0] != runs[1]
    assert cli.main(base + ['--latency', 'gamma:1:2']) == 2
    assert 'latency' in capsys.readouterr().err


@pytest.mark.parametrize('action', ['brake', 'hold', 'zero'])
def test_delay_line_watchdog_acts_as_the_real_time_drives(action: str) -> None:
    """160 ms without a command (never arrived) on the delay line with the drive's watchdog
    and on the real-time plant node's driver fed the same arrivals: the same trip, the same
    arm tick by tick (stopped and held, held by the holding effort, or falling), the same
    recovery when commands come back."""
    from support.drivers import L, arm

    from tdc_control.latency.delay_line import Watchdog
    from tdc_control.latency.model import NEVER_ARRIVED_S
    from tdc_plant_sim.drivers import RealtimeDriver
    ticks, silent, arrival_s = 400, range(100, 260), 0.0003
    latency = tuple(NEVER_ARRIVED_S if k in silent else arrival_s for k in range(ticks))
    line_plant, drive_plant = arm(), arm()
    line = DelayLine(LatencyModel('bag_sequence', samples_s=latency, period_s=L), L,
                     line_plant, Watchdog(0.1, action))
    driver = RealtimeDriver(drive_plant, L, 0, 0.05, 0.1, on_command_timeout=action)
    driver.command(drive_plant.measure().effort.copy(), None, 0.0)     # brake released
    for k in range(ticks):
        effort = np.array([9.8 + 20.0 * np.sin(k / 20.0)])
        if k not in silent:
            driver.command(effort, None, k * L + arrival_s)
        driver.tick((k + 1) * L)
        reported = line.step(effort)
        np.testing.assert_allclose(line_plant.measure().position,
                                   drive_plant.measure().position, rtol=0, atol=1e-12)
        np.testing.assert_allclose(reported, driver.reported_effort, rtol=0, atol=1e-9)
    assert line.watchdog_trips == driver.watchdog_trips == 1
    assert not driver.watchdog_active
    # the watchdog mattered: without it the arm went on under the last command
    unguarded_plant = arm()
    unguarded = DelayLine(LatencyModel('bag_sequence', samples_s=latency, period_s=L), L,
                          unguarded_plant)
    for k in range(ticks):
        unguarded.step(np.array([9.8 + 20.0 * np.sin(k / 20.0)]))
    assert np.abs(unguarded_plant.measure().position - line_plant.measure().position) > 0.01
