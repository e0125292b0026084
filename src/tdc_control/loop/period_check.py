"""Is the joint_states stream at the period the controller is configured for?

A controller with ``sample_period`` L fed by a joint_state_broadcaster at another rate (the
controller manager's ``update_rate`` 500 Hz, L = 1 ms) computes every difference quotient of
the time-delay estimate with the wrong L and sees every step as skipped samples. The monitor
takes the stamp of every sample and, once the stamps span :data:`SPAN_S` with at least
:data:`MIN_STEPS` steps, compares their median step with L: off by more than
:data:`TOLERANCE` is a mismatch, reported once (:meth:`PeriodMonitor.add` returns the text),
then in ``/diagnostics`` for as long as it lasts. Repeated stamps (a lockstep plant
re-sending a state) and gaps beyond :data:`GAP_PERIODS`·L are left out; a step back (a
simulator restarted) starts the span anew from that stamp.
"""

from __future__ import annotations

import statistics

SPAN_S = 0.25              # stamps spanned before a verdict (detected well within a second)
MIN_STEPS = 20
TOLERANCE = 0.1            # relative: |median step − L| > 0.1·L is a mismatch
GAP_PERIODS = 10           # a step above this many L is a gap, not the rate


class PeriodMonitor:
    """The measured sample period against L (module docstring)."""

    def __init__(self, sample_period_s: float) -> None:
        self.period_ns = round(sample_period_s * 1e9)
        self._steps: list[int] = []
        self._first_ns: int | None = None
        self._last_ns: int | None = None
        self.measured_s: float | None = None     # the median step of the last verdict
        self.mismatch = False
        self.reported = False

    def add(self, stamp_ns: int) -> str:
        """Take one sample's stamp; the report text the first time a mismatch is found,
        else ''."""
        last, self._last_ns = self._last_ns, stamp_ns
        if self._first_ns is None or (last is not None and stamp_ns < last):
            self._first_ns = stamp_ns
            self._steps.clear()
        if last is None or not 0 < stamp_ns - last <= GAP_PERIODS * self.period_ns:
            return ''
        self._steps.append(stamp_ns - last)
        if stamp_ns - self._first_ns < SPAN_S * 1e9 or len(self._steps) < MIN_STEPS:
            return ''
        median = statistics.median(self._steps)
        self._steps.clear()
        self._first_ns = stamp_ns
        self.measured_s = median * 1e-9
        self.mismatch = abs(median - self.period_ns) > TOLERANCE * self.period_ns
        if not self.mismatch or self.reported:
            return ''
        self.reported = True
        return self.text()

    def text(self) -> str:
        assert self.measured_s is not None
        return (f'joint_states arrive every {self.measured_s * 1e3:.4g} ms '
                f'({1.0 / self.measured_s:.4g} Hz) but sample_period is '
                f'{self.period_ns * 1e-6:.4g} ms: every difference quotient of the estimate '
                "is off; set sample_period to the controller manager's update period "
                '(1/update_rate)')

    def values(self) -> dict[str, str]:
        """The /diagnostics entries: the measured period, and the mismatch while it lasts."""
        if self.measured_s is None:
            return {}
        values = {'sample_period_measured_s': f'{self.measured_s:.6g}'}
        if self.mismatch:
            values['sample_period_mismatch'] = self.text()
        return values
