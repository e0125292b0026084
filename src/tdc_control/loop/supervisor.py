"""The supervisor of the control loop: what a sample's stamp step means to the law's
history (start, restart, gap, skip, recover, activate) and the loop's state.
"""

from __future__ import annotations

import enum
import logging

from tdc_control.loop.health import EventLog
from tdc_control.loop.stats import TickCounters

# A non-finite effort or an exception in this many ticks in a row is a fault.
MAX_TICK_FAILURES = 10


class LoopState(enum.Enum):
    """waiting → running ⇄ fault (the ``state`` value of ``/diagnostics``)."""

    WAITING = 'waiting'
    RUNNING = 'running'
    FAULT = 'fault'


class Transition(enum.Enum):
    """What a sample's stamp step means to the law's history (:meth:`Supervisor.classify`)."""

    START = 'start'          # the first sample: the law starts from it
    RESTART = 'restart'      # the stamp went back (simulator restart): as at start-up
    GAP = 'gap'              # a step above max_stamp_gap: fault, history re-initialised
    SKIP = 'skip'            # a few samples missed: history re-initialised, counted
    RECOVER = 'recover'      # samples back after a state_timeout, no stamp gap: continue
    CONTINUE = 'continue'    # the next sample
    # the first sample after ControlLoop.activate, stamps gone on meanwhile (the plant kept
    # running): history re-initialised from it, slew-limited from its effort, not a fault
    ACTIVATE = 'activate'


class Supervisor:
    """The loop's state (:class:`LoopState`) and what each stamp step means."""

    def __init__(self, stats: TickCounters, log: EventLog) -> None:
        self._stats = stats
        self._log = log
        self.state = LoopState.WAITING
        self.last_ns: int | None = None       # the last answered stamp
        self.last_wall: float | None = None   # wall time (s) of the last accepted sample
        self.unaccepted = 0                   # samples since then: rejected or failed
        self.failures = 0                     # failed ticks in a row
        self.fault_reason = ''
        self.fault_latched = False            # a fault not yet reported by health()
        self.activating = False               # activate() called, its first sample not yet taken

    def out_of_order(self, stamp_ns: int, max_gap_ns: int) -> bool:
        """A stamp behind the last answered one by at most ``max_gap_ns``: a late,
        reordered sample (rejected as ``out_of_order``), not a simulator restart, which
        goes back further. With the gap check off (0) every step back is a restart."""
        last = self.last_ns
        return (bool(max_gap_ns) and last is not None and self.state is not LoopState.WAITING
                and stamp_ns < last and last - stamp_ns <= max_gap_ns)

    def classify(self, stamp_ns: int, period_ns: int, max_gap_ns: int) -> Transition:
        """The transition of a sample stamped ``stamp_ns`` (max_gap_ns 0: no gap check)."""
        last = self.last_ns
        if self.state is LoopState.WAITING or last is None:
            return Transition.START
        if stamp_ns < last:
            return Transition.RESTART
        if max_gap_ns and stamp_ns - last > max_gap_ns:
            return Transition.GAP
        if 2 * (stamp_ns - last) > 3 * period_ns:
            return Transition.SKIP
        if self.state is LoopState.FAULT:
            return Transition.RECOVER
        return Transition.CONTINUE

    def transition(self, stamp_ns: int, period_ns: int, max_gap_ns: int) -> Transition:
        """:meth:`classify`, except for the first sample after :meth:`activate`: a gap or a
        skip there is :attr:`Transition.ACTIVATE` (stamps went on while paused)."""
        transition = self.classify(stamp_ns, period_ns, max_gap_ns)
        if self.activating:
            self.activating = False
            if transition in (Transition.GAP, Transition.SKIP):
                transition = Transition.ACTIVATE
        return transition

    def activate(self, now_s: float) -> None:
        """Commands again from wall time ``now_s``: the first sample resumes the law
        (:meth:`transition`), the ``state_timeout`` clock starts now."""
        self.activating = self.state is not LoopState.WAITING
        if self.last_wall is not None:
            self.last_wall = now_s
        self.unaccepted = 0

    def accepted(self, started_s: float) -> None:
        """An accepted sample at wall time ``started_s``: the timeout clock restarts."""
        if self.last_wall is not None:
            self._stats.periods.add(started_s - self.last_wall)
        self.last_wall = started_s
        self.unaccepted = 0

    def fault(self, reason: str) -> bool:
        """Enter the fault state (latched until reported); True if it was not in it."""
        self.fault_reason = reason
        self.fault_latched = True
        entered = self.state is not LoopState.FAULT
        self.state = LoopState.FAULT
        return entered

    def run(self) -> bool:
        """Enter the running state; True if it leaves the fault state."""
        left = self.state is LoopState.FAULT
        self.state = LoopState.RUNNING
        return left

    def timed_out(self, now_s: float, state_timeout_s: float) -> bool:
        return (self.state is LoopState.RUNNING and self.last_wall is not None
                and now_s - self.last_wall > state_timeout_s)

    def enter_fault(self, kind: str, text: str) -> bool:
        """Enter the fault state (counted by kind); True if newly entered. The ERROR is left
        to the next health report (the fault is latched until then)."""
        self._stats.bump(self._stats.faults, kind)
        entered = self.fault(text)
        if entered:
            self._log(logging.ERROR, f'fault: {text}', 'fault')
        return entered

    def clear_fault(self) -> None:
        """Back to running after a fault, except a ``tick_failures`` one: only a tick that
        succeeds ends it (:meth:`tick_succeeded`)."""
        if self.failures >= MAX_TICK_FAILURES:
            return
        if self.run():
            self._log(logging.INFO, f'samples resumed after fault ({self.fault_reason})',
                      'resumed')

    def tick_failed(self) -> None:
        """A tick that gave no effort for a sample that was not rejected: the timeout clock
        does not restart, and :data:`MAX_TICK_FAILURES` in a row is a fault."""
        self.unaccepted += 1
        self.failures += 1
        if self.failures == MAX_TICK_FAILURES:
            self.enter_fault('tick_failures', f'{MAX_TICK_FAILURES} failed ticks in a row')

    def tick_succeeded(self) -> None:
        """A command after failed ticks: the count restarts, a ``tick_failures`` fault ends."""
        failed_out = self.failures >= MAX_TICK_FAILURES
        self.failures = 0
        if failed_out:
            self.clear_fault()

    def check_timeout(self, now_s: float, state_timeout_s: float) -> bool:
        """No accepted sample for ``state_timeout_s`` (wall clock) while running is the fault
        state (``no_valid_samples`` when samples came but were all refused or failed).
        True if it entered it now."""
        if not self.timed_out(now_s, state_timeout_s):
            return False
        if self.unaccepted:
            return self.enter_fault('no_valid_samples',
                                    f'no valid joint_states for {state_timeout_s:g} s '
                                    f'({self.unaccepted} rejected or failed)')
        return self.enter_fault('state_timeout', f'no joint_states for {state_timeout_s:g} s')
