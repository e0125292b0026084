"""What the control loop reports on ``/diagnostics``: the run's key-values and the level of
each report (OK; WARN while waiting, when samples were refused or arrive at another period than
``sample_period``; ERROR through a fault)."""

from __future__ import annotations

from tdc_control.loop.health import Health, Level
from tdc_control.loop.period_check import PeriodMonitor
from tdc_control.loop.stats import TickCounters
from tdc_control.loop.supervisor import LoopState, Supervisor


def diagnostics_values(stats: TickCounters, supervisor: Supervisor, law: str,
                       reference_mode: str, period: PeriodMonitor) -> dict[str, str]:
    """The key-values of a run: counts, rejections, errors and faults by kind, the tracking
    so far, the tick rate, period jitter and compute time of the present window."""
    values = {'law': law, 'state': supervisor.state.value,
              'reference_mode': reference_mode, 'ticks': str(stats.ticks),
              'repeated_states': str(stats.repeats), 'saturated_ticks': str(stats.saturated),
              'resets': str(stats.resets), 'skipped_samples': str(stats.skipped),
              'configs_applied': str(stats.configs_applied),
              'activations': str(stats.activations),
              'samples': str(stats.samples),
              'rejected_samples': str(sum(stats.rejected.values())),
              'tick_errors': str(sum(stats.errors.values())),
              'faults': str(sum(stats.faults.values()))}
    values.update(stats.run.values())
    for prefix, table in (('rejected.', stats.rejected), ('error.', stats.errors),
                          ('fault.', stats.faults), ('reference.', stats.reference)):
        values.update({prefix + key: str(count) for key, count in sorted(table.items())})
    values.update({f'non_finite.{key}': str(count)
                   for key, count in sorted(stats.non_finite.items())})
    values.update(period.values())
    if stats.periods.count > 1:
        values['tick_rate_hz'] = f'{1.0 / max(stats.periods.mean, 1e-12):.6g}'
        values['period_jitter_ms'] = f'{stats.periods.std * 1e3:.4g}'
    values.update(stats.compute.summary_us('compute'))
    if supervisor.fault_reason:
        values['last_fault'] = supervisor.fault_reason
    return values


class HealthReport:
    """Successive reports: each covers the time since the previous one."""

    def __init__(self) -> None:
        self._warned_at = (0, 0)        # refused samples, stale references at the last report

    def health(self, stats: TickCounters, supervisor: Supervisor, law: str,
               reference_mode: str, period: PeriodMonitor) -> Health:
        """ERROR while in (or since the last report through) a fault, WARN while waiting or
        when samples were refused or the reference went stale since the last report, else
        OK. Starts a new timing window (tick rate, jitter, compute time)."""
        values = diagnostics_values(stats, supervisor, law, reference_mode, period)
        stats.compute.reset()
        stats.periods.reset()
        if supervisor.state is LoopState.FAULT or supervisor.fault_latched:
            level, message = Level.ERROR, f'fault: {supervisor.fault_reason}'
        elif supervisor.state is LoopState.WAITING:
            level, message = Level.WARN, 'waiting for joint_states'
        else:
            level, message = Level.OK, 'running'
        warned = (sum(stats.rejected.values()) + sum(stats.errors.values()),
                  stats.reference.get('stale', 0))
        if level is Level.OK and warned != self._warned_at:
            level = Level.WARN
            message = 'samples rejected' if warned[0] != self._warned_at[0] else 'reference stale'
        if level is Level.OK and period.mismatch:
            level, message = Level.WARN, 'joint_states period is not sample_period'
        self._warned_at = warned
        supervisor.fault_latched = supervisor.state is LoopState.FAULT
        return Health(level, message, values)
