"""The loop's tick bookkeeping (:class:`TickRecord`): a command counted once, with the law
that computed it; the sample period reported once; the reports of the counts."""

from __future__ import annotations

import logging
from types import SimpleNamespace
from typing import cast

import numpy as np
from support.loop_params import Events, make_loop

from tdc_control.laws import Law
from tdc_control.loop.health import Level
from tdc_control.loop.period_check import PeriodMonitor
from tdc_control.loop.stats import TickCounters
from tdc_control.loop.supervisor import Supervisor
from tdc_control.loop.tick_record import TickRecord


def _law(unsaturated: list[float]) -> Law:
    """The one attribute of a law that record() reads."""
    return cast(Law, SimpleNamespace(effort_unsaturated=np.array(unsaturated)))


def test_a_held_command_is_counted_once_saturated_against_its_law() -> None:
    stats = TickCounters()
    record = TickRecord(stats, PeriodMonitor(1e-3), Events())
    assert record.record(_law([0.0])) is False                 # nothing held
    record.command(np.array([1.0]), np.array([0.5]), np.array([5.0]), 2e-6)
    assert record.record(_law([7.0])) is True
    assert record.record(_law([7.0])) is False
    assert stats.saturated == 1 and stats.run.ticks == 1 and stats.compute.counts.sum() == 1
    record.command(np.array([1.0]), np.array([1.0]), np.array([5.0]), 2e-6)
    record.record(_law([5.0]))
    assert stats.saturated == 1 and stats.run.ticks == 2


def test_a_sample_period_other_than_l_is_warned_once() -> None:
    events = Events()
    record = TickRecord(TickCounters(), PeriodMonitor(1e-3), events)
    for k in range(3000):
        record.stamp(k * 2_000_000)                             # 2 ms, L = 1 ms
    warnings = events.texts(logging.WARNING)
    assert len(warnings) == 1 and record.period_monitor.mismatch
    assert [key for _, _, key in events.said] == ['sample_period']


def test_the_reports_are_the_loops() -> None:
    stats = TickCounters()
    stats.ticks = 4
    supervisor = Supervisor(stats, Events())
    record = TickRecord(stats, PeriodMonitor(1e-3), Events())
    values = record.values(supervisor, 'tdc', 'trajectory')
    assert values['ticks'] == '4' and values['law'] == 'tdc'
    health = record.health(supervisor, 'tdc', 'trajectory')
    assert health.level is Level.WARN and health.message == 'waiting for joint_states'
    loop, _, _ = make_loop()
    assert loop.health().values.keys() == loop.diagnostics_values().keys()
