"""How the plant node moves its model in time, without ROS: lockstep or real time.

A driver owns the model's clock (the step index, sim time k·L), the effort in effect, the
run-time parameter changes waiting for the next step and the counters ``/diagnostics``
reports. The node feeds it commands (already parsed: the effort in joint order and the
stamp of the state they answer, None for a Float64MultiArray) and the wall clock, and does
what the returned :class:`Action` says: publish the state, re-send it, finish.

- :class:`LockstepDriver`: publish the state of period k, wait for the command answering it
  (matched by stamp, else the first after the state), step one period. An unanswered state
  is re-sent after ``lockstep_timeout``, doubling up to :data:`MAX_BACKOFF_S`.
- :class:`RealtimeDriver`: a wall-clock tick at L steps the model, each command applied
  from the moment it arrived (piecewise zero-order hold) and the period's mean reported; a
  brake until the first command; with no command for ``command_timeout`` the drive's
  watchdog acts (``on_command_timeout``, :data:`ON_COMMAND_TIMEOUT`): ``brake`` (default, as
  a drive does: the arm stopped where it is and held by the brake, the model not stepped,
  as before the first command), ``hold`` (the static holding effort at the position where
  commands stopped) or ``zero`` (no effort: a gravity-loaded arm falls). It times itself:
  tick lateness, state → answer round trip. The watchdog counts the model's time (the
  periods stepped), as a drive's counts its own cycles: a simulator that stalled (a loaded
  host) took no commands while it stalled either, and ``tdc sim --latency bag-sequence``
  replays the same trips from the recorded arrivals.

:class:`StateFaults` (test only) loses, delays, duplicates and reorders the outgoing states,
seeded, so a test can run the controller through a bad network deterministically.
"""

from __future__ import annotations

import copy
import heapq
import itertools
import logging
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Generic, TypeVar

import numpy as np

from tdc_control.loop.health import EventLog, Health, Level, silent
from tdc_control.metrics.moments import LatencyHistogram
from tdc_control.params import ParamSpec, check_choice
from tdc_plant_sim.node_specs import ON_COMMAND_TIMEOUT
from tdc_plant_sim.plant import Plant

MAX_BACKOFF_S = 1.0

FAULT_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('faults.drop', 0.0, 'double',
              'TEST ONLY: probability that a joint_states message is lost.',
              min_value=0.0, max_value=1.0),
    ParamSpec('faults.delay', 0.0, 'double',
              'TEST ONLY: every joint_states message is published this much later (s).',
              min_value=0.0, max_value=10.0),
    ParamSpec('faults.duplicate', 0.0, 'double',
              'TEST ONLY: probability that a joint_states message is published twice.',
              min_value=0.0, max_value=1.0),
    ParamSpec('faults.reorder', 0.0, 'double',
              'TEST ONLY: probability that a joint_states message is held back and published '
              'after the next one.', min_value=0.0, max_value=1.0),
    ParamSpec('faults.seed', 0, 'integer',
              'TEST ONLY: seed of the fault draws (the same run loses the same states).',
              read_only=True),
)

State = TypeVar('State')


class StateFaults(Generic[State]):
    """Test-only faults on the outgoing states, drawn from a seeded generator; all off by
    default. Per state, in order: lost (``faults.drop``), else published twice
    (``faults.duplicate``); held back until the next state (``faults.reorder``); every
    published state ``faults.delay`` seconds late. :meth:`send` says what to publish now,
    :meth:`due` what a delay released since."""

    def __init__(self, drop: float = 0.0, delay_s: float = 0.0, duplicate: float = 0.0,
                 reorder: float = 0.0, seed: int = 0) -> None:
        self._rng = np.random.default_rng(seed)
        self.drop = self.duplicate = self.reorder = self.delay_s = 0.0
        self.update({'faults.drop': drop, 'faults.delay': delay_s,
                     'faults.duplicate': duplicate, 'faults.reorder': reorder})
        self._held: list[State] = []
        self._delayed: list[tuple[float, int, State]] = []
        self._order = itertools.count()
        self.counts = {'dropped': 0, 'duplicated': 0, 'reordered': 0, 'delayed': 0}

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> StateFaults[State]:
        return cls(float(params.get('faults.drop', 0.0)), float(params.get('faults.delay', 0.0)),
                   float(params.get('faults.duplicate', 0.0)),
                   float(params.get('faults.reorder', 0.0)), int(params.get('faults.seed', 0)))

    def update(self, params: Mapping[str, Any]) -> None:
        """Take the ``faults.*`` among ``params`` (run-time changes: a burst of losses);
        ValueError names a value out of its range."""
        for name, attr, high in (('faults.drop', 'drop', 1.0), ('faults.delay', 'delay_s', 10.0),
                                 ('faults.duplicate', 'duplicate', 1.0),
                                 ('faults.reorder', 'reorder', 1.0)):
            if name in params:
                value = float(params[name])
                if not 0.0 <= value <= high:
                    raise ValueError(f'{name}: {params[name]!r} must be in [0, {high:g}]')
                setattr(self, attr, value)

    @property
    def active(self) -> bool:
        return bool(self.drop or self.duplicate or self.reorder or self.delay_s
                    or self._held or self._delayed)

    def send(self, now_s: float, state: State) -> list[State]:
        """The states to publish now, ``state`` just produced at wall time ``now_s``."""
        lost, twice, held = self._rng.random(3)
        out: list[State] = []
        if lost < self.drop:
            self.counts['dropped'] += 1
        else:
            out = [state, state] if twice < self.duplicate else [state]
            self.counts['duplicated'] += len(out) - 1
        if self._held:                      # the one held back goes after this one
            out, self._held = out + self._held, []
        elif out and held < self.reorder:
            self.counts['reordered'] += 1
            out, self._held = [], out
        if not self.delay_s:
            return out
        for item in out:
            self.counts['delayed'] += 1
            heapq.heappush(self._delayed, (now_s + self.delay_s, next(self._order), item))
        return self.due(now_s)

    def due(self, now_s: float) -> list[State]:
        """Delayed states whose time has come, in the order they were sent."""
        out = []
        while self._delayed and self._delayed[0][0] <= now_s:
            out.append(heapq.heappop(self._delayed)[2])
        return out


@dataclass(frozen=True)
class Action:
    """What the node does after a driver call."""

    publish: bool = False     # publish the state (joint_states, /clock)
    resend: bool = False      # publish the state again (no /clock), it was not answered
    finish: bool = False      # the run's duration is reached: stop
    report: bool = False      # publish /diagnostics now (a watchdog trip)


NOTHING = Action()
PUBLISH = Action(publish=True)
RESEND = Action(resend=True)
FINISH = Action(finish=True)


class Driver:
    """What both drivers share: the model's clock, run-time changes, counters."""

    mode = ''

    def __init__(self, plant: Plant, period_s: float, total_steps: int,
                 resend_timeout_s: float, command_timeout_s: float,
                 log: EventLog = silent, on_command_timeout: str = 'brake') -> None:
        self.plant = plant
        plant.warm_up(period_s)     # the first tick steps a ready kernel
        self.on_command_timeout = check_choice('on_command_timeout', on_command_timeout,
                                               ON_COMMAND_TIMEOUT)
        self.resend_timeout_s = resend_timeout_s      # lockstep_timeout: first re-send
        self.command_timeout_s = command_timeout_s    # realtime: the drive's watchdog
        self.period = period_s
        self.period_ns = int(round(period_s * 1e9))
        self.total_steps = total_steps
        self.step_index = 0
        self.effort = plant.measure().effort.copy()   # in effect now (holding)
        self.reported_effort = self.effort.copy()
        self.pending_runtime: dict[str, Any] = {}
        self.stale_commands = 0
        self.republished = 0
        self.answered_in_time = 0
        self.states_sent = 0
        self._answered = True
        self._sent_at = 0.0
        self._backoff = 0.0
        self.faults: StateFaults[Any] = StateFaults()   # test only; the node sets it
        # (command stamp, the sim time it took effect) (ns) of each command that took effect
        # since the node last published them (applied_commands); where a latency is in play
        self.applied: list[tuple[int, int]] = []
        self._log = log
        self._init_mode()

    def _init_mode(self) -> None:
        """The state of the mode (a subclass's), set up at construction."""

    @property
    def sim_time(self) -> float:
        return self.step_index * self.period

    @property
    def state_ns(self) -> int:
        """The stamp of the present state (sim time, ns)."""
        return self.step_index * self.period_ns

    @property
    def done(self) -> bool:
        return bool(self.total_steps) and self.step_index >= self.total_steps

    # ------------------------------------------------------------------ run-time params
    def propose_runtime(self, changes: Mapping[str, Any]) -> None:
        """Queue payload changes for the next step; ValueError (nothing queued) when the
        model refuses them. Checked on a copy: a rejected change leaves the model as is."""
        merged = {**self.pending_runtime, **changes}
        copy.deepcopy(self.plant).set_runtime_params(merged)
        self.pending_runtime.update(changes)

    def _apply_runtime(self) -> None:
        if not self.pending_runtime:
            return
        changes, self.pending_runtime = self.pending_runtime, {}
        self.plant.set_runtime_params(changes)
        self._log(logging.INFO, f'run-time parameters applied at t = {self.sim_time:.6g} s: '
                  + ', '.join(f'{k} = {v!r}' for k, v in changes.items()), None)

    # ------------------------------------------------------------------ what the node calls
    def command(self, effort: np.ndarray, stamp_ns: int | None, now_s: float) -> Action:
        """A parsed command arrived at wall time ``now_s``."""
        raise NotImplementedError

    def sent(self, now_s: float, resend: bool) -> None:
        """The node published the present state at ``now_s``."""
        self._sent_at = now_s
        if resend:
            self._backoff = min(MAX_BACKOFF_S, 2.0 * self._backoff)
        else:
            self._backoff = self.resend_timeout_s
        self._answered = False

    def values(self) -> dict[str, str]:
        return {'model': self.plant.model, 'mode': self.mode, 'sim_time': f'{self.sim_time:.9g}',
                'periods': str(self.step_index), 'states_sent': str(self.states_sent),
                'answered_in_time': str(self.answered_in_time),
                'republished': str(self.republished),
                'stale_commands': str(self.stale_commands),
                'on_command_timeout': self.on_command_timeout,
                **{f'faults.{k}': str(v) for k, v in self.faults.counts.items() if v}}

    def health(self, rejected: Mapping[str, int]) -> Health:
        values = self.values()
        values['rejected_commands'] = str(sum(rejected.values()))
        values['applied_effort'] = ', '.join(f'{v:.6g}' for v in self.reported_effort)
        values.update({f'rejected.{k}': str(v) for k, v in sorted(rejected.items())})
        values.update(self.timing_values())
        if rejected:
            return Health(Level.WARN, 'commands rejected', values)
        return Health(Level.OK, 'running', values)

    def timing_values(self) -> dict[str, str]:
        return {}


class LockstepDriver(Driver):
    """See the module docstring."""

    mode = 'lockstep'

    def _init_mode(self) -> None:
        self.started = False
        # ``latency`` (tdc_control.latency.delay_line.DelayLine, set by the node): each answer
        # reaches the plant that long after its state, the previous command held until then, and
        # the next state reports the period's mean applied effort, as ``tdc sim --latency``.
        self.delay: Any = None

    def watch(self, now_s: float, ready: bool) -> Action:
        """Called every few ms: the first state once ``ready``, then re-sends."""
        if not self.started:
            if ready:
                self.started = True
                self._log(logging.INFO, 'lockstep: starting', None)
                return PUBLISH
            return NOTHING
        if not self._answered and now_s - self._sent_at > self._backoff:
            self.republished += 1
            return RESEND
        return NOTHING

    def command(self, effort: np.ndarray, stamp_ns: int | None, now_s: float) -> Action:
        # only the answer to the state just sent moves the plant
        if self._answered or (stamp_ns is not None and stamp_ns != self.state_ns):
            self.stale_commands += 1
            return NOTHING
        self._answered = True
        self.answered_in_time += 1
        self._apply_runtime()
        self.effort = effort
        if self.delay is None:
            self.plant.step(effort, self.period)
            self.reported_effort = self.plant.measure().effort
        else:
            self.reported_effort = self.delay.step(effort)
            # command i answered state i (only the answer to the state just sent is taken)
            self.applied.extend((i * self.period_ns, int(round(at_s * 1e9)))
                                for i, at_s in self.delay.applied)
        self.step_index += 1
        return FINISH if self.done else PUBLISH

    def sent(self, now_s: float, resend: bool) -> None:
        super().sent(now_s, resend)
        if not resend:
            self.states_sent += 1

    def values(self) -> dict[str, str]:
        return {**super().values(), 'braked': 'False', 'watchdog_active': 'False',
                'watchdog_trips': '0'}


class RealtimeDriver(Driver):
    """See the module docstring."""

    mode = 'realtime'

    def _init_mode(self) -> None:
        self.braked = True
        self.watchdog_active = False
        self.watchdog_trips = 0
        # when the last command arrived, in the model's time (s)
        self._last_command_sim_s: float | None = None
        self._period_start = 0.0
        # (arrival from the period's start (wall s), effort, the command's stamp)
        self._segments: list[tuple[float, np.ndarray, int | None]] = []
        # how late each tick woke against its deadline, how long each state took to be
        # answered
        self.tick_late = LatencyHistogram()
        self.answer = LatencyHistogram()
        self._sent_wall: dict[int, float] = {}

    def command(self, effort: np.ndarray, stamp_ns: int | None, now_s: float) -> Action:
        if not self.braked and stamp_ns is not None:
            if stamp_ns == self.state_ns:
                self.answered_in_time += 1
            sent = self._sent_wall.get(stamp_ns)
            if sent is not None:
                self.answer.add(now_s - sent)
        if self.braked:
            self.braked = False
            self._period_start = now_s
            self._log(logging.INFO, 'first command: brake released', None)
            self.effort = effort
            if stamp_ns is not None:
                self.applied.append((stamp_ns, self.state_ns))
        else:
            self._segments.append((now_s - self._period_start, effort, stamp_ns))
        if self.watchdog_active:
            self.watchdog_active = False
            self._log(logging.INFO, 'commands resumed', None)
        self._heard(now_s)
        return NOTHING

    def _heard(self, now_s: float) -> None:
        """A command arrived at wall time ``now_s``: when that is in the model's time (its
        offset into the present period, at most the period)."""
        offset = min(max(now_s - self._period_start, 0.0), self.period)
        self._last_command_sim_s = self.sim_time + offset

    def _silent(self, end_s: float) -> bool:
        """Whether no command arrived for more than ``command_timeout`` of model time up to
        ``end_s``."""
        return (self._last_command_sim_s is not None
                and end_s - self._last_command_sim_s > self.command_timeout_s)

    def tick(self, now_s: float) -> Action:
        """One period of wall time has passed: step the model over it."""
        report = False
        if not self.braked:
            if self._silent(self.sim_time + self.period):
                if not self.watchdog_active:
                    report = True
                    self._trip()
                self._segments.clear()
            if self.watchdog_active and self.on_command_timeout == 'brake':
                pass                  # braked: the model is not stepped, as at start-up
            else:
                self._hold_period()
        self.step_index += 1
        self._period_start = now_s
        if self.done:
            return Action(finish=True, report=report)
        return Action(publish=True, report=report)

    def _trip(self) -> None:
        """The drive's watchdog: no command for command_timeout (see the module docstring)."""
        self.watchdog_active = True
        self.watchdog_trips += 1
        action = self.on_command_timeout
        position = self.plant.measure().position
        if action == 'brake':
            self.plant.reset(position)        # stopped where it is, held by the brake
            self.effort = self.plant.measure().effort.copy()
            self.reported_effort = self.effort.copy()
        elif action == 'hold':
            self.effort = np.asarray(self.plant.holding_effort(position), dtype=float)
        else:
            self.effort = np.zeros(self.plant.n_joints)
        self._log(logging.ERROR, f'no command for {self.command_timeout_s:g} s: {action} '
                  f'({WATCHDOG_TEXT[action]})', None)

    def _hold_period(self) -> None:
        """Piecewise zero-order hold: each command from its arrival within the period."""
        elapsed, mean = 0.0, np.zeros(self.plant.n_joints)
        for offset, effort, stamp_ns in self._segments:
            offset = min(max(offset, elapsed), self.period)
            if offset > elapsed:
                self.plant.step(self.effort, offset - elapsed)
                mean += self.effort * (offset - elapsed)
                elapsed = offset
            self.effort = effort
            if stamp_ns is not None:
                self.applied.append((stamp_ns, self.state_ns + int(round(elapsed * 1e9))))
        self._segments.clear()
        self._apply_runtime()
        if self.period > elapsed:
            self.plant.step(self.effort, self.period - elapsed)
            mean += self.effort * (self.period - elapsed)
        self.reported_effort = mean / self.period

    def sent(self, now_s: float, resend: bool) -> None:
        super().sent(now_s, resend)
        # the last few states: an answer to one of them is timed against its send
        self._sent_wall[self.state_ns] = now_s
        self._sent_wall.pop(self.state_ns - 8 * self.period_ns, None)
        if not resend and not self.braked:          # counted from the first command
            self.states_sent += 1

    def values(self) -> dict[str, str]:
        return {**super().values(), 'braked': str(self.braked),
                'watchdog_active': str(self.watchdog_active),
                'watchdog_trips': str(self.watchdog_trips)}

    def health(self, rejected: Mapping[str, int]) -> Health:
        health = super().health(rejected)
        if self.watchdog_active:
            return Health(Level.ERROR,
                          f'command timeout: {WATCHDOG_TEXT[self.on_command_timeout]}',
                          health.values)
        if health.level is Level.OK and self.braked:
            return Health(Level.OK, 'braked', health.values)
        return health

    def timing_values(self) -> dict[str, str]:
        """p50/p99/max (µs) of tick lateness and state-to-answer round trip."""
        return {**self.tick_late.summary_us('tick_late'), **self.answer.summary_us('answer')}


WATCHDOG_TEXT = {'brake': 'brake engaged', 'hold': 'holding effort', 'zero': 'zero effort'}

DRIVERS: dict[str, type[Driver]] = {LockstepDriver.mode: LockstepDriver,
                                    RealtimeDriver.mode: RealtimeDriver}
