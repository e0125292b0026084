"""The plant node's drivers in-process (no DDS): lockstep matching and re-sends, the
real-time zero-order hold, brake and watchdog, run-time parameters."""

from __future__ import annotations

import copy
import logging
from pathlib import Path

import numpy as np
import pytest
from support.drivers import L, arm, silent_ticks

from tdc_control.loop.health import Level
from tdc_control.params_files import load_params_file
from tdc_plant_sim import build_plant
from tdc_plant_sim.drivers import (
    FINISH,
    NOTHING,
    PUBLISH,
    RESEND,
    LockstepDriver,
    RealtimeDriver,
)

CONFIG = Path(__file__).resolve().parents[2] / 'config'


def test_lockstep_starts_when_ready_and_steps_only_on_the_answer() -> None:
    plant, reference = arm(), arm()
    said: list[str] = []
    driver = LockstepDriver(plant, L, 3, 0.05, 0.1, lambda level, text, key: said.append(text))
    assert driver.watch(0.0, ready=False) is NOTHING
    assert driver.watch(0.0, ready=True) is PUBLISH and said == ['lockstep: starting']
    driver.sent(0.0, resend=False)
    effort = np.array([7.0])
    assert driver.command(effort, 5, 0.001) is NOTHING          # answers another state
    assert driver.stale_commands == 1 and driver.step_index == 0
    assert driver.command(effort, 0, 0.001) is PUBLISH
    reference.step(effort, L)
    np.testing.assert_array_equal(plant.measure().position, reference.measure().position)
    assert driver.command(effort, 0, 0.002) is NOTHING          # already answered
    assert driver.stale_commands == 2
    driver.sent(0.002, resend=False)
    assert driver.command(effort, None, 0.003) is PUBLISH       # no stamp: the first after
    driver.sent(0.003, resend=False)
    assert driver.command(effort, driver.state_ns, 0.004) is FINISH
    assert driver.step_index == 3 and driver.done
    assert (driver.states_sent, driver.answered_in_time) == (3, 3)


def test_lockstep_resends_an_unanswered_state_with_a_doubling_backoff() -> None:
    driver = LockstepDriver(arm(), L, 0, 0.05, 0.1)
    driver.watch(0.0, ready=True)
    driver.sent(0.0, resend=False)
    assert driver.watch(0.04, ready=True) is NOTHING
    assert driver.watch(0.06, ready=True) is RESEND
    driver.sent(0.06, resend=True)
    assert driver.watch(0.06 + 0.09, ready=True) is NOTHING      # now 0.1 s
    assert driver.watch(0.06 + 0.11, ready=True) is RESEND
    for _ in range(10):
        driver.sent(0.0, resend=True)
    assert driver._backoff == 1.0                                # capped
    assert driver.republished == 2 and driver.states_sent == 1


def test_realtime_brake_zero_order_hold_and_watchdog() -> None:
    """on_command_timeout = zero (brake is the default; see test_drivers_faults)."""
    plant, reference = arm(), arm()
    driver = RealtimeDriver(plant, L, 0, 0.05, 0.1, on_command_timeout='zero')
    holding = plant.measure().effort.copy()
    assert driver.tick(0.0) == PUBLISH                           # braked: not stepped
    np.testing.assert_array_equal(plant.measure().position, reference.measure().position)
    assert driver.health({}).message == 'braked'
    driver.sent(0.0, resend=False)
    assert driver.states_sent == 0                               # counted from the 1st command
    driver.command(np.array([1.0]), 1_000_000, 0.0)              # releases the brake
    assert not driver.braked
    driver.command(np.array([3.0]), 1_000_000, 0.00025)          # a quarter into the period
    driver.tick(0.001)
    reference.step(np.array([1.0]), 0.00025)
    reference.step(np.array([3.0]), 0.00075)
    np.testing.assert_array_equal(plant.measure().position, reference.measure().position)
    np.testing.assert_allclose(driver.reported_effort, [2.5], rtol=0, atol=1e-12)
    assert not np.array_equal(holding, driver.reported_effort)
    # no command for longer than command_timeout (of the model's time, from the last
    # arrival at 0.25 ms): zero effort, reported at once, at the period ending after 100.25 ms
    actions = silent_ticks(driver, 0.001, 100)
    assert [k for k, action in enumerate(actions) if action.report] == [99]
    tripped = actions[-1]
    assert tripped.report and tripped.publish and driver.watchdog_active
    np.testing.assert_array_equal(driver.reported_effort, [0.0])
    health = driver.health({})
    assert health.level is Level.ERROR and health.message == 'command timeout: zero effort'
    assert not driver.tick(0.201).report                         # tripped once
    driver.command(np.array([1.0]), None, 0.202)
    assert not driver.watchdog_active and driver.watchdog_trips == 1


def test_realtime_watchdog_counts_the_models_time_not_the_plants_stall() -> None:
    """A tick that woke 0.15 s late (the simulator stalled, its input with it) closes one
    period of the model's time: no command timeout; 100 ms of periods without a command
    are one."""
    driver = RealtimeDriver(arm(), L, 0, 0.05, 0.1)
    driver.command(np.array([1.0]), 1_000_000, 0.0)              # brake off
    driver.tick(0.001)
    stalled = driver.tick(0.151)
    assert not stalled.report and not driver.watchdog_active
    driver.command(np.array([1.0]), 2_000_000, 0.1512)           # taken after the stall
    actions = silent_ticks(driver, 0.151, 101)
    assert [k for k, action in enumerate(actions) if action.report] == [100]
    assert driver.watchdog_active and driver.watchdog_trips == 1


def test_realtime_times_the_answers_to_recent_states() -> None:
    driver = RealtimeDriver(arm(), L, 0, 0.05, 0.1)
    driver.command(np.array([0.0]), None, 0.0)                   # brake off
    driver.tick(0.001)
    driver.sent(0.001, resend=False)
    driver.command(np.array([0.0]), driver.state_ns, 0.0013)
    assert driver.answered_in_time == 1
    assert float(driver.timing_values()['answer_max_us']) == pytest.approx(300.0, rel=0.01)


def test_realtime_records_when_each_command_took_effect() -> None:
    """driver.applied (published on applied_commands): (command stamp, the sim time it took
    effect) — the brake's release at the period's start, a command in its own period, one
    that came after the next tick (taken in that period), one past the period's end (a late
    tick: held to the end), none for a command without a stamp; a command before a tick
    that woke 0.19 s late is applied (the watchdog counts the model's time)."""
    driver = RealtimeDriver(arm(), L, 0, 0.05, 0.1, on_command_timeout='zero')
    driver.tick(0.0)
    s1 = driver.state_ns                                         # braked: time passes
    driver.command(np.array([1.0]), s1, 0.0002)                  # releases the brake
    assert driver.applied == [(s1, s1)]
    driver.tick(0.0012)
    s2 = driver.state_ns
    driver.command(np.array([2.0]), s2, 0.00155)                 # 0.35 ms into its period
    driver.tick(0.0022)
    s3 = driver.state_ns                                         # answered after the next:
    driver.tick(0.0032)
    s4 = driver.state_ns
    driver.command(np.array([3.0]), s3, 0.0033)                  # 0.1 ms into s4's period
    driver.command(np.array([4.0]), s4, 0.0036)
    driver.command(np.array([5.0]), None, 0.0037)                # no stamp: not recorded
    driver.tick(0.0042)
    s5 = driver.state_ns
    driver.command(np.array([6.0]), s5, 0.00535)                 # 1.15 ms in, the tick late
    driver.tick(0.0054)
    ms = 1_000_000
    assert driver.applied == [(s1, s1), (s2, s2 + 350_000), (s3, s4 + 100_000),
                              (s4, s4 + 400_000), (s5, s5 + ms)]
    assert s2 == s1 + ms and s5 == s4 + ms
    driver.applied.clear()
    s6 = driver.state_ns
    driver.command(np.array([7.0]), s6, 0.0056)                  # 0.2 ms into its period
    stalled = driver.tick(0.2)                     # 0.19 s late: one period of model time
    assert not stalled.report and driver.applied == [(s6, s6 + 200_000)]


def test_lockstep_with_a_latency_records_when_each_command_took_effect() -> None:
    from tdc_control.latency.delay_line import DelayLine
    from tdc_control.latency.model import LatencyModel
    driver = LockstepDriver(arm(), L, 0, 0.05, 0.1)
    driver.delay = DelayLine(LatencyModel('constant', 0.0013), L, driver.plant)
    driver.watch(0.0, ready=True)
    for k in range(3):
        driver.sent(0.0, resend=False)
        driver.command(np.array([float(k)]), driver.state_ns, 0.0)
    # command k takes effect at k·L + 1.3 ms, in the period after its own
    assert driver.applied == [(0, 1_300_000), (1_000_000, 2_300_000)]


def test_runtime_parameters_are_checked_on_a_copy_and_applied_at_the_next_step() -> None:
    plant = arm()
    said: list[tuple[int, str]] = []
    driver = LockstepDriver(plant, L, 0, 0.05, 0.1,
                            lambda lvl, text, key: said.append((lvl, text)))
    before = copy.deepcopy(plant)
    with pytest.raises(ValueError, match='not changeable at run time'):
        driver.propose_runtime({'length': 2.0})
    assert driver.pending_runtime == {}
    name = plant.RUNTIME_PARAMS[0]
    driver.propose_runtime({name: 2.0})
    assert plant.measure().position == before.measure().position
    driver.watch(0.0, ready=True)
    driver.sent(0.0, resend=False)
    driver.command(np.array([0.0]), 0, 0.0)
    assert driver.pending_runtime == {}
    assert said[-1] == (logging.INFO, f'run-time parameters applied at t = 0 s: {name} = 2.0')


def test_rejected_commands_warn() -> None:
    driver = LockstepDriver(arm(), L, 0, 0.05, 0.1)
    health = driver.health({'non_finite': 2})
    assert (health.level, health.message) == (Level.WARN, 'commands rejected')
    assert health.values['rejected_commands'] == '2'
    assert health.values['rejected.non_finite'] == '2'


def test_a_mujoco_payload_change_is_checked_and_applied_like_any_other() -> None:
    """`ros2 param set /tdc_plant_sim mujoco.payload_mass 4.0` on arm6: tried on a copy of
    the MuJoCo plant (which failed to copy before: it held the mujoco module), then applied
    at the next step; a refused value (NaN) leaves nothing queued."""
    plant = build_plant(load_params_file(CONFIG / 'arm6.yaml'))
    driver = LockstepDriver(plant, L, 0, 0.05, 0.1)
    with pytest.raises(ValueError, match='payload_mass'):
        driver.propose_runtime({'mujoco.payload_mass': float('nan')})
    assert driver.pending_runtime == {}
    driver.propose_runtime({'mujoco.payload_mass': 4.0})
    assert plant.payload_mass == 1.0                      # not before the next step
    driver.watch(0.0, ready=True)
    driver.sent(0.0, resend=False)
    driver.command(np.zeros(plant.n_joints), 0, 0.0)
    assert plant.payload_mass == 4.0 and driver.pending_runtime == {}
