"""The control loop's bookkeeping off the path from sample to command: each command counted
in the run statistics once it is out (:meth:`TickRecord.record`), the measured sample period
against L, and the ``/diagnostics`` reports built from them."""

from __future__ import annotations

import logging

import numpy as np

from tdc_control.laws import Law
from tdc_control.loop.diagnostics import HealthReport, diagnostics_values
from tdc_control.loop.health import EventLog, Health
from tdc_control.loop.period_check import PeriodMonitor
from tdc_control.loop.stats import TickCounters
from tdc_control.loop.supervisor import Supervisor


class TickRecord:
    """What the loop counts and reports of its ticks (``stats``, ``period_monitor``)."""

    def __init__(self, stats: TickCounters, period_monitor: PeriodMonitor,
                 log: EventLog) -> None:
        self.stats = stats
        self.period_monitor = period_monitor
        self._report = HealthReport()
        self._log = log
        # The last command's statistics, taken by record() once it is out (θ_d, θ, τ,
        # compute time): not on the path from sample to command.
        self._unrecorded: tuple[np.ndarray, np.ndarray, np.ndarray, float] | None = None

    def stamp(self, stamp_ns: int) -> None:
        """An accepted sample's stamp: the measured sample period against L, reported once
        (:mod:`tdc_control.loop.period_check`)."""
        text = self.period_monitor.add(stamp_ns)
        if text:
            self._log(logging.WARNING, text, 'sample_period')

    def command(self, reference: np.ndarray, position: np.ndarray, effort: np.ndarray,
                elapsed_s: float) -> None:
        """A command computed in ``elapsed_s``: held until :meth:`record`."""
        self._unrecorded = (reference, position, effort, elapsed_s)

    def record(self, law: Law) -> bool:
        """Count the held command (saturated ticks, RMS and max error, effort steps, compute
        time) with ``law``, the one that computed it; False if none was held. O(1)."""
        if self._unrecorded is None:
            return False
        reference, position, effort, elapsed_s = self._unrecorded
        self._unrecorded = None
        stats = self.stats
        if (effort != law.effort_unsaturated).any():
            stats.saturated += 1
        stats.run.add(reference - position, effort)
        stats.compute.add(elapsed_s)
        return True

    def values(self, supervisor: Supervisor, law: str, reference_mode: str) -> dict[str, str]:
        """The ``/diagnostics`` key-values of the run so far (:func:`diagnostics_values`)."""
        return diagnostics_values(self.stats, supervisor, law, reference_mode,
                                  self.period_monitor)

    def health(self, supervisor: Supervisor, law: str, reference_mode: str) -> Health:
        """The report since the last one, and the start of a new one (:class:`HealthReport`)."""
        return self._report.health(self.stats, supervisor, law, reference_mode,
                                   self.period_monitor)
