"""tde_effort and loop_delay changed at run time through the loop: checked, then bumpless."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from support.loop_params import default_params

from tdc_control.loop.control_loop import ControlLoop
from tdc_control.loop.envelope import Sample
from tdc_control.params import ConfigError

L_NS = 1_000_000


def _run(loop, ticks, start=0):
    """A unit inertia under the loop's commands, each one period late (the chain)."""
    efforts = []
    theta, omega, pending = getattr(loop, '_test_state', (0.0, 0.0, 0.0))
    for k in range(start, start + ticks):
        tau = float(loop.tick(Sample(k * L_NS, np.array([theta]), None, None)).effort[0])
        efforts.append(tau)
        applied, pending = pending, tau
        omega += 1e-3 * applied
        theta += 1e-3 * omega
    loop._test_state = (theta, omega, pending)
    return efforts


def test_switching_to_aligned_at_run_time_is_checked_and_bumpless():
    events = []
    loop = ControlLoop(default_params(law='tdcim', tde_effort='aligned', loop_delay=0.001,
                                      m_bar=[0.3], effort_limit=[100.0]), 1,
                       log=lambda level, text, key: events.append((level, text)))
    before = _run(loop, 1500)
    with pytest.raises(ConfigError, match='loop_delay: 0.005 s is 5 periods'):
        loop.propose({'loop_delay': 0.005})
    with pytest.raises(ConfigError, match="tde_effort: 'mean'"):
        loop.propose({'tde_effort': 'mean'})
    loop.propose({'tde_effort': 'commanded'})        # and back: every tick a law step
    around = _run(loop, 3, 1500)
    loop.propose({'tde_effort': 'aligned', 'loop_delay': 0.001})
    after = _run(loop, 1500, 1503)
    steps = np.abs(np.diff(before[-200:]))
    switch = np.abs(np.diff([before[-1], *around, *after[:5]]))
    assert switch.max() <= 3 * steps.max() + 1e-6          # no jump at either switch
    assert loop.law.tde.kind == 'aligned' and loop.stats.configs_applied == 2
    assert any('tde_effort' in text for level, text in events if level == logging.INFO)
    assert np.abs(after[-500:]).max() < 100.0               # aligned again: no chatter
