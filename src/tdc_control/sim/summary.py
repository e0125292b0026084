"""The summary of a run as ``tdc sim --json`` prints it (and a campaign's row holds it): the
run's figures with its run metrics (:mod:`tdc_control.metrics.run`) and, for a step, its
step metrics (:mod:`tdc_control.metrics.step`).
"""

from __future__ import annotations

from typing import Any

from tdc_control.metrics.step import step_metrics
from tdc_control.metrics.windows import DEFAULT_CUTOFF_HZ, DEFAULT_SETTLE_S
from tdc_control.sim.simulate import SimResult


def summarise(result: SimResult, settle_s: float = DEFAULT_SETTLE_S,
              cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> dict[str, Any]:
    """The run's summary with :mod:`tdc_control.metrics.run` (key ``metrics``, and its
    CHATTER/SATURATED lines under ``warnings``); for a step reference also overshoot (%),
    2 % settling time (s) and steady-state error (rad) per joint
    (:mod:`tdc_control.metrics.step`)."""
    summary = result.summary()
    metrics = result.metrics(settle_s, cutoff_hz)
    summary['metrics'] = metrics.as_dict()
    summary['warnings'] = [f'start: {note}' for note in result.meta.get('start_notes', [])
                           ] + metrics.warnings()
    summary['events'] = result.meta.get('events', [])
    step = step_metrics(result.time_s, result.reference, result.position)
    if step is not None:
        summary['step_time_s'] = step.step_time_s
        summary['overshoot_pct'] = step.overshoot_pct
        summary['settling_time_s'] = step.settling_time_s
        summary['steady_state_error_rad'] = step.steady_state_error_rad
    return summary
