"""The control loop of ``tdc_controller`` without ROS: one law, its supervisor, its reference.

:class:`ControlLoop` is to :mod:`tdc_control.ros.controller_node` what control_toolbox's
``Pid`` is to ``PidROS``: everything that decides what is commanded, testable in-process
with a fake clock. The node only maps messages to :class:`Sample` and back.

One :meth:`ControlLoop.tick` per joint_states sample:

- a repeated stamp (a lockstep plant re-sending an unanswered state) is answered with the
  same effort, without a second law step;
- a rejected sample (:class:`Rejected`: non-finite, missing joint, …, or outside the
  :class:`Envelope`) gives no effort, is counted by kind and never reaches the law;
- a pending configuration (:meth:`ControlLoop.propose`) is swapped in, the new law
  continuing from the old law's ``history()`` (bumpless);
- the :class:`Supervisor` classifies the stamp step (:class:`Transition`): the first sample
  starts the law as the in-process loop does; a stamp earlier than the last by more than
  ``max_stamp_gap`` (a simulator restart) restarts it, by less it is a late, reordered
  sample: rejected (``out_of_order``), never answered; a step above ``max_stamp_gap`` is a
  fault (counted) and the history is re-initialised from the resumed sample; a shorter step
  above 1.5·L (skipped samples) also re-initialises the history, counted but no fault;
  samples resuming after a ``state_timeout`` fault without a stamp gap continue with the
  history as it is;
- after a pause (:meth:`ControlLoop.deactivate`, :meth:`ControlLoop.activate`: the managed
  node's lifecycle) the first sample resumes the law: stamps that continue go on as if
  never paused, stamps that went on are :attr:`Transition.ACTIVATE` (history from the
  sample, commands slew-limited from its effort; not a fault);
- a non-finite effort from the law is a fault: no effort, the law restarted from the sample;
- an exception anywhere in a tick is caught in one place (:meth:`ControlLoop.tick`),
  counted by kind (``error.<kind>``), the law restarted from the sample; a non-finite effort
  or an exception :data:`MAX_TICK_FAILURES` ticks in a row is the ``tick_failures`` fault.

No ACCEPTED sample for ``state_timeout`` of wall time (:meth:`ControlLoop.check_timeout`,
called by a watchdog) is the fault state (``state_timeout``; ``no_valid_samples`` when
samples came but were all rejected or failed): a stream of bad samples faults in time.
:meth:`ControlLoop.health` is what ``/diagnostics`` reports.
"""

from __future__ import annotations

import enum
import logging
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any, NamedTuple

import numpy as np

from tdc_control.loop.config import Config, ConfigQueue, build_config
from tdc_control.loop.envelope import Rejected, Sample
from tdc_control.loop.health import EventLog, Health, silent
from tdc_control.loop.period_check import PeriodMonitor
from tdc_control.loop.reference_source import ReferenceSource
from tdc_control.loop.restarts import HistoryTransitions, initial_effort
from tdc_control.loop.sample_rules import apply_field_rules
from tdc_control.loop.stats import TickCounters
from tdc_control.loop.supervisor import LoopState, Supervisor
from tdc_control.loop.tick_record import TickRecord
from tdc_control.params import (
    Params,
    all_finite,
)
from tdc_control.reference.stream import Knot
from tdc_control.reference.trajectory import (
    Rejection,
    Trajectory,
)


class Outcome(enum.Enum):
    """What :meth:`ControlLoop.tick` did with a sample."""

    COMMAND = 'command'      # a new effort, from one law step
    REPEAT = 'repeat'        # the same stamp again: the last effort, no law step
    REJECTED = 'rejected'    # a bad sample: no effort
    LAW_ERROR = 'law_error'  # the law refused the step: no effort
    FAULT = 'fault'          # the law produced a non-finite effort: no effort


class TickResult(NamedTuple):
    """The answer to one sample: the effort to command (None: command nothing)."""

    effort: np.ndarray | None
    outcome: Outcome
    detail: str = ''


class ControlLoop:
    """One law on a stream of samples; see the module docstring.

    ``clock`` is the wall clock (s) for the tick timing and ``state_timeout``; ``log``
    receives the events a node logs; ``joint_names`` (default ``joint1`` … ``jointN``, as the
    node's default ``joints``) are what a ``~/joint_trajectory`` trajectory names. Not
    thread-safe: a node calls it under one lock.

    Example::

        loop = ControlLoop(params, n_joints=1)
        result = loop.tick(Sample(0, np.zeros(1), np.zeros(1), np.zeros(1)))
        result.effort   # τ(0)
    """

    def __init__(self, params: Params, n_joints: int,
                 clock: Callable[[], float] = time.perf_counter,
                 log: EventLog = silent, joint_names: Sequence[str] | None = None) -> None:
        if joint_names is None:
            joint_names = [f'joint{i + 1}' for i in range(n_joints)]
        if len(joint_names) != n_joints:
            raise ValueError(f'joint_names: {list(joint_names)!r} name {len(joint_names)} '
                             f'joints; expected n_joints = {n_joints}')
        self.n = n_joints
        self.joint_names = tuple(joint_names)
        self.config = build_config(params, n_joints)
        self.law = self.config.law
        self._queue = ConfigQueue()
        self.stats = TickCounters()
        self.supervisor = Supervisor(self.stats, log)
        self.reference = ReferenceSource(joint_names, self.config, self.period_ns, self.stats,
                                         log)
        self._last_effort: np.ndarray | None = None
        self._transitions = HistoryTransitions(self.reference, self.stats, self.supervisor,
                                               log, joint_names)
        self._clock = clock
        self._log = log
        self.period_monitor = PeriodMonitor(self.law.sample_period)
        self._record = TickRecord(self.stats, self.period_monitor, log)
        self._non_finite_field = ''
        if self.config.tde_note:
            log(logging.WARNING, self.config.tde_note, 'tde_effort')

    @property
    def state(self) -> LoopState:
        return self.supervisor.state

    @property
    def period_ns(self) -> int:
        return int(round(self.law.sample_period * 1e9))

    # ------------------------------------------------------------------ configuration
    def propose(self, changes: Mapping[str, Any]) -> Config:
        """Check ``changes`` on top of the newest configuration (applied, pending or
        staged) and queue the result for the next tick: :meth:`stage` then :meth:`commit`.
        ValueError (nothing queued) names what is wrong."""
        config = self.stage(changes)
        self.commit()
        return config

    def stage(self, changes: Mapping[str, Any]) -> Config:
        """Check ``changes`` on top of the newest configuration and hold the result until
        :meth:`commit` (:meth:`ConfigQueue.stage`). ValueError (nothing staged) names what
        is wrong."""
        return self._queue.stage(changes, self.config, self.n)

    def commit(self) -> None:
        """Queue the staged configuration (if any) for the next tick."""
        self._queue.commit()

    def _apply_pending(self, stamp_ns: int) -> None:
        """Swap in the queued configuration at this tick, bumpless from the old law."""
        config = self._queue.take()
        if self.state is not LoopState.WAITING:
            config.law.restore(self.law.history())
        old = self.config
        self.config, self.law = config, config.law
        self.stats.configs_applied += 1
        if config.tde_note and config.tde_note != old.tde_note:
            self._log(logging.WARNING, config.tde_note, 'tde_effort')
        self.reference.configure(config, self.period_ns)
        changed = sorted(k for k, v in config.params.items() if old.params.get(k) != v)
        self._log(logging.INFO, f'configuration applied at stamp {stamp_ns * 1e-9:.9f} s: '
                  f'{", ".join(changed) or "no change"} (law {self.law.name})', None)

    # ------------------------------------------------------------------ references
    def add_reference(self, knot: Knot) -> None:
        """A ``~/reference`` knot (topic mode interpolates between them)."""
        self.reference.stream.add(knot)

    def receive_trajectory(self, trajectory: Trajectory) -> Rejection | None:
        """A ``~/joint_trajectory`` trajectory: checked now (at the last answered stamp, as
        joint_trajectory_controller on reception), started at the next tick, replacing the
        present one. A refused one (returned) is counted by reason and logged; the present
        one goes on."""
        return self.reference.receive_trajectory(trajectory, self.supervisor.last_ns)

    def count_reference(self, kind: str) -> None:
        """Count a reference input the node could not use (``rejected``, …)."""
        self.stats.bump(self.stats.reference, kind)

    # ------------------------------------------------------------------ one tick
    def tick(self, sample: Sample | Rejected) -> TickResult:
        """The answer to one joint_states sample; see the module docstring.

        Only an accepted sample (one law step, or a repeat of a good one) refreshes the
        ``state_timeout`` clock. Every exception of the tick is caught here, counted in
        ``error.<kind>`` (``law_error`` for a ValueError), and the law restarted from the
        sample; :data:`MAX_TICK_FAILURES` in a row is a fault."""
        started = self._clock()
        self.record_tick()
        stats, supervisor = self.stats, self.supervisor
        stats.samples += 1
        reason = (sample.reason if isinstance(sample, Rejected)
                  else self.config.envelope.violation(sample))
        if reason == 'non_finite' and isinstance(sample, Sample):
            sample, reason = self._field_rules(sample)
        if not reason and isinstance(sample, Sample):
            self._record.stamp(sample.stamp_ns)
        if not reason and supervisor.out_of_order(sample.stamp_ns,
                                                  self.config.max_stamp_gap_ns):
            reason = 'out_of_order'
        if reason:
            stats.bump(stats.rejected, reason)
            supervisor.unaccepted += 1
            self._log(logging.WARNING, f'joint_states rejected ({reason}'
                      + (f' {self._non_finite_field}' if reason == 'non_finite' else '')
                      + '); no command', 'rejected')
        if sample.stamp_ns == supervisor.last_ns and self._last_effort is not None:
            # A re-sent state: the same answer, no second step, saturated under the newest
            # effort_limit (it may have been lowered since the answer was computed).
            if not reason:
                stats.repeats += 1
                supervisor.accepted(started)
            limit = (self._queue.pending or self.config).law.effort_limit
            return TickResult(np.minimum(np.maximum(self._last_effort, -limit), limit),
                              Outcome.REPEAT)
        if reason:
            return TickResult(None, Outcome.REJECTED, reason)
        assert isinstance(sample, Sample)
        try:
            if self._queue.pending is not None:
                self._apply_pending(sample.stamp_ns)
            transition = supervisor.transition(sample.stamp_ns, self.period_ns,
                                               self.config.max_stamp_gap_ns)
            self._transitions.enter(transition, sample, self.law, self.config, self.period_ns)
            result = self._step(sample, started)
        except Exception as exc:            # never die on a sample: count, restart, go on
            return self._tick_failed(sample, exc)
        if result.outcome is Outcome.COMMAND and supervisor.failures:
            supervisor.tick_succeeded()
        return result

    def _field_rules(self, sample: Sample) -> tuple[Sample, str]:
        """A sample with a non-finite value: its unread fields dropped, rejected if a read
        one is not finite (:mod:`tdc_control.loop.sample_rules`), counted by field."""
        sample, bad = apply_field_rules(sample, self.config.law.tde.reads_measured)
        if bad:
            self._non_finite_field = bad
            self.stats.bump(self.stats.non_finite, bad)
            return sample, 'non_finite'
        return sample, self.config.envelope.violation(sample)

    def _tick_failed(self, sample: Sample, exc: Exception) -> TickResult:
        kind = 'law_error' if isinstance(exc, ValueError) else type(exc).__name__
        self.stats.bump(self.stats.errors, kind)
        self._log(logging.ERROR, f'tick failed ({kind}): {exc}', kind)
        try:
            self.law.reset(sample.position, initial_effort(sample))
        except Exception as reset_exc:      # an inconsistent law: the next good sample starts
            self.stats.bump(self.stats.errors, 'reset_error')
            self._log(logging.ERROR, f'law reset failed: {reset_exc}', 'reset_error')
        self.supervisor.tick_failed()
        return TickResult(None, Outcome.LAW_ERROR, str(exc))

    def _step(self, sample: Sample, started: float) -> TickResult:
        config = self.config
        self.reference.update(sample)
        reference = self.reference.sample(config, sample.stamp_ns, sample)
        applied = sample.effort if config.use_measured_effort else None
        effort = self.law.step(reference.position, sample.position, reference.velocity,
                               reference.acceleration, applied)
        if not all_finite(effort):
            self.supervisor.enter_fault('non_finite_effort',
                                        'the law produced a non-finite effort')
            self.law.reset(sample.position, initial_effort(sample))
            self.supervisor.tick_failed()
            return TickResult(None, Outcome.FAULT, 'non_finite_effort')
        self.reference.last = reference
        self.supervisor.last_ns = sample.stamp_ns
        self._last_effort = effort
        self.stats.ticks += 1
        self.supervisor.accepted(started)
        self._record.command(reference.position, sample.position, effort,
                             self._clock() - started)
        return TickResult(effort, Outcome.COMMAND)

    def record_tick(self) -> None:
        """Count the last command in the run statistics (saturated ticks, RMS and max error,
        effort steps, compute time). The node calls it once the command is out; the next
        tick and every report call it too, so nothing is ever left uncounted. O(1)."""
        # the law is still the one that computed it: a swap or reset comes after this
        last_ns = self.supervisor.last_ns
        if self._record.record(self.law) and last_ns is not None:   # the next tick's θ_d
            self.reference.prepare(self._queue.pending or self.config, last_ns + self.period_ns)

    # ------------------------------------------------------------------ faults
    def check_timeout(self) -> bool:
        """The watchdog: no sample for ``state_timeout`` (wall clock) while running is the
        fault state. True if it entered it now (report it at once)."""
        return self.supervisor.check_timeout(self._clock(), self.config.state_timeout)

    # ------------------------------------------------------------------ pause (lifecycle)
    def deactivate(self) -> np.ndarray | None:
        """The node stops commanding (its lifecycle's deactivate): the last effort it
        commanded (None before the first), for the one command that hands the arm over to
        the drive. Nothing else changes: the law keeps its state for :meth:`activate`."""
        self.supervisor.activating = False
        if self._last_effort is None:
            return None
        limit = (self._queue.pending or self.config).law.effort_limit   # as a repeat's answer
        return np.minimum(np.maximum(self._last_effort, -limit), limit)

    def activate(self) -> None:
        """The node commands again. The first accepted sample resumes the law: if its stamp
        follows the last answered one (a lockstep plant waited) the history is valid and
        the run goes on as if never paused; if the stamps went on (the plant kept running)
        it is :attr:`Transition.ACTIVATE`, bumpless (:meth:`Supervisor.activate`). Before any
        sample it starts as at start-up. The ``state_timeout`` clock starts now, not at the
        last sample before the pause."""
        self.supervisor.activate(self._clock())

    # ------------------------------------------------------------------ diagnostics
    def diagnostics_values(self) -> dict[str, str]:
        """The ``/diagnostics`` key-values of the run so far (:meth:`TickRecord.values`)."""
        self.record_tick()
        return self._record.values(self.supervisor, self.law.name, self.config.mode)

    def health(self) -> Health:
        """The report since the last one, and the start of a new one (:class:`HealthReport`)."""
        self.record_tick()
        return self._record.health(self.supervisor, self.law.name, self.config.mode)
