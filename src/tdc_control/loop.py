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
import operator
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tdc_control.health import EventLog, Health, Level, silent
from tdc_control.laws import Law, build_law, law_specs
from tdc_control.laws.base import SCALAR_MAX_JOINTS
from tdc_control.node_specs import LOOP_SPECS as LOOP_SPECS
from tdc_control.node_specs import MAX_SAMPLE_MAGNITUDE as MAX_SAMPLE_MAGNITUDE
from tdc_control.node_specs import REFERENCE_MODES as REFERENCE_MODES
from tdc_control.params import (
    ConfigError,
    Params,
    ParamSpec,
    all_finite,
    check_choice,
    finite_float,
    joint_array,
    positive_float,
)
from tdc_control.realtime import LatencyHistogram, RunningMoments
from tdc_control.reference import REFERENCE_SPECS, Reference, ReferenceSample, tick_time_s
from tdc_control.reference_blend import BLEND_SPECS, BlendedReference, blended, start_gap_warning
from tdc_control.reference_stream import Knot, ReferenceStream
from tdc_control.trajectory import (
    JointTrajectoryReference,
    Rejection,
    Started,
    Trajectory,
    TrajectoryOptions,
)
from tdc_control.validation import validate_params

# A non-finite effort or an exception in this many ticks in a row is a fault.
MAX_TICK_FAILURES = 10
INF = float('inf')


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


class Outcome(enum.Enum):
    """What :meth:`ControlLoop.tick` did with a sample."""

    COMMAND = 'command'      # a new effort, from one law step
    REPEAT = 'repeat'        # the same stamp again: the last effort, no law step
    REJECTED = 'rejected'    # a bad sample: no effort
    LAW_ERROR = 'law_error'  # the law refused the step: no effort
    FAULT = 'fault'          # the law produced a non-finite effort: no effort


@dataclass(frozen=True)
class Sample:
    """One accepted joint_states message, in the controller's ``joints`` order: position
    (rad), velocity (rad/s) and the applied effort where the message has them."""

    stamp_ns: int
    position: np.ndarray
    velocity: np.ndarray | None
    effort: np.ndarray | None


@dataclass(frozen=True)
class Rejected:
    """A joint_states message that gives no sample, and why (``missing_joint``,
    ``duplicate_names``, ``length_mismatch``, ``non_finite``)."""

    stamp_ns: int
    reason: str


@dataclass(frozen=True)
class Envelope:
    """The range of a plausible sample per joint: position (rad) in [low, high], |velocity|
    (rad/s) and |effort| at most their limits, every value within
    :data:`MAX_SAMPLE_MAGNITUDE`. A sample outside is rejected, never fed to the law."""

    position_low: np.ndarray
    position_high: np.ndarray
    velocity_limit: np.ndarray
    effort_limit: np.ndarray

    @classmethod
    def from_params(cls, params: Params, n_joints: int) -> Envelope:
        """From the ``envelope.*`` parameters; ConfigError names the field, value and rule."""
        name = 'envelope.position_limits'
        pairs = params.get(name, [-INF, INF])
        try:
            flat = np.array(pairs, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ConfigError(f'{name}: {pairs!r} is not a list of numbers') from None
        if flat.size == 2:
            flat = np.tile(flat, n_joints)
        if flat.size != 2 * n_joints:
            raise ConfigError(f'{name}: {pairs!r} has {flat.size} values; expected 2 (low, high '
                              f'for every joint) or {2 * n_joints} (low, high per joint)')
        low, high = flat[0::2], flat[1::2]
        if np.isnan(flat).any() or not (low < high).all():
            raise ConfigError(f'{name}: {pairs!r} must be pairs of numbers with low < high')
        velocity = joint_array('envelope.velocity_limit',
                               params.get('envelope.velocity_limit', INF), n_joints,
                               positive=True, allow_inf=True)
        effort = joint_array('envelope.effort_limit', params.get('envelope.effort_limit', INF),
                             n_joints, positive=True, allow_inf=True)
        cap = MAX_SAMPLE_MAGNITUDE
        return cls(np.maximum(low, -cap), np.minimum(high, cap), np.minimum(velocity, cap),
                   np.minimum(effort, cap))

    # Few joints: (low, high) of θ, θ̇, τ concatenated, as Python floats (numpy's per-call
    # cost on tiny arrays was 5 µs of the path from sample to command); None above.
    _scalar_bounds: tuple[tuple[float, ...], tuple[float, ...]] | None = field(
        init=False, repr=False, compare=False, default=None)

    def __post_init__(self) -> None:
        if self.position_low.size <= SCALAR_MAX_JOINTS:
            low = np.concatenate((self.position_low, -self.velocity_limit, -self.effort_limit))
            high = np.concatenate((self.position_high, self.velocity_limit, self.effort_limit))
            object.__setattr__(self, '_scalar_bounds',
                               (tuple(low.tolist()), tuple(high.tolist())))

    def violation(self, sample: Sample) -> str:
        """'' if ``sample`` is inside, else the reason: ``non_finite`` or
        ``out_of_envelope``. (NaN fails every comparison: the fast test catches it too.)"""
        bounds = self._scalar_bounds
        if bounds is not None and sample.velocity is not None and sample.effort is not None:
            # −limit ≤ x ≤ limit ⇔ |x| ≤ limit: the array test's comparisons, on floats
            values = (sample.position.tolist() + sample.velocity.tolist()
                      + sample.effort.tolist())
            if all(map(operator.le, bounds[0], values)) and all(
                    map(operator.le, values, bounds[1])):
                return ''
            return self._outside_reason(sample)
        position, velocity, effort = sample.position, sample.velocity, sample.effort
        if (((position >= self.position_low) & (position <= self.position_high)).all()
                and (velocity is None or (np.abs(velocity) <= self.velocity_limit).all())
                and (effort is None or (np.abs(effort) <= self.effort_limit).all())):
            return ''
        return self._outside_reason(sample)

    @staticmethod
    def _outside_reason(sample: Sample) -> str:
        values = [v for v in (sample.position, sample.velocity, sample.effort) if v is not None]
        if not all(np.isfinite(v).all() for v in values):
            return 'non_finite'
        return 'out_of_envelope'


@dataclass(frozen=True)
class TickResult:
    """The answer to one sample: the effort to command (None: command nothing)."""

    effort: np.ndarray | None
    outcome: Outcome
    detail: str = ''


@dataclass
class Config:
    """A checked configuration: the law object and reference generator built from it."""

    params: Params
    law: Law
    generator: Reference
    mode: str
    trajectory: TrajectoryOptions
    reference_timeout: float
    state_timeout: float
    max_stamp_gap_ns: int
    use_measured_effort: bool
    envelope: Envelope


def loop_specs() -> tuple[ParamSpec, ...]:
    """Every parameter a :class:`ControlLoop` reads: the loop's, the laws', the reference's."""
    return LOOP_SPECS + law_specs() + REFERENCE_SPECS + BLEND_SPECS


def default_params(**overrides: Any) -> Params:
    """The defaults of :func:`loop_specs`, with ``overrides`` (dotted names via a dict)."""
    return {**{spec.name: spec.default for spec in loop_specs()}, **overrides}


def build_config(params: Params, n_joints: int) -> Config:
    """Build and check everything a configuration implies; ValueError (a
    :class:`~tdc_control.params.ConfigError`) names what is wrong.

    The whole set is checked first (:func:`~tdc_control.validation.validate_params`): every
    parameter's rule, those of the laws not in use too, so that a value stored unchecked
    cannot break a later law switch. ``max_stamp_gap`` < 0 means 10·L, 0 disables the gap
    check.
    """
    # build_active_law=False: it is built just below (one LQR design per change, not two)
    validate_params(params, n_joints, build_active_law=False)
    law = build_law(params, n_joints)
    generator = Reference.from_params(params, n_joints)
    mode = check_choice('reference.mode', params['reference.mode'], REFERENCE_MODES)
    gap = finite_float('max_stamp_gap', params['max_stamp_gap'])
    if gap < 0.0:
        gap = 10.0 * law.sample_period
    return Config(params, law, generator, mode, TrajectoryOptions.from_params(params),
                  positive_float('reference.timeout', params['reference.timeout']),
                  positive_float('state_timeout', params['state_timeout']),
                  int(round(gap * 1e9)), bool(params['use_measured_effort']),
                  Envelope.from_params(params, n_joints))


class JointMap:
    """Indices of the controlled joints in a message's name list (cached per name list)."""

    def __init__(self, joints: Sequence[str]) -> None:
        self.joints = tuple(joints)
        self._names: tuple[str, ...] | None = None
        self._index: np.ndarray | None = None
        self._error = ''

    def lookup(self, names: Sequence[str]) -> tuple[np.ndarray | None, str]:
        """(indices, '') or (None, reason) with reason duplicate_names / missing_joint."""
        key = tuple(names)
        if key != self._names:
            self._names = key
            self._index, self._error = None, ''
            if len(set(key)) != len(key):
                self._error = 'duplicate_names'
            else:
                position = {name: i for i, name in enumerate(key)}
                missing = [j for j in self.joints if j not in position]
                if missing:
                    self._error = 'missing_joint'
                else:
                    self._index = np.array([position[j] for j in self.joints], dtype=np.intp)
        return self._index, self._error


class RunStats:
    """Tracking since the run started (or the last reset): a run explained by /diagnostics
    alone, without recording the 1 kHz topics."""

    def __init__(self) -> None:
        self.ticks = 0
        self.sum_sq: np.ndarray | None = None
        self.max_error: np.ndarray | None = None
        self.max_step = 0.0
        self._last_effort: np.ndarray | None = None

    def add(self, error: np.ndarray, effort: np.ndarray) -> None:
        self.ticks += 1
        if self.sum_sq is None or self.max_error is None:
            self.sum_sq, self.max_error = error * error, np.abs(error)
        else:
            self.sum_sq = self.sum_sq + error * error
            self.max_error = np.maximum(self.max_error, np.abs(error))
        if self._last_effort is not None:
            self.max_step = max(self.max_step, float(np.abs(effort - self._last_effort).max()))
        self._last_effort = effort

    def values(self) -> dict[str, str]:
        if self.sum_sq is None or self.max_error is None:
            return {}
        rms = np.sqrt(self.sum_sq / self.ticks)
        return {'run_ticks': str(self.ticks),
                'run_rms_error_rad': ', '.join(f'{v:.9g}' for v in rms),
                'run_max_error_rad': ', '.join(f'{v:.9g}' for v in self.max_error),
                'run_max_effort_step': f'{self.max_step:.9g}'}


@dataclass
class Stats:
    """Counters and timing windows for /diagnostics."""

    ticks: int = 0
    repeats: int = 0
    saturated: int = 0
    resets: int = 0
    skipped: int = 0
    configs_applied: int = 0
    activations: int = 0             # resumes after ControlLoop.activate (a pause)
    samples: int = 0                 # every tick() call
    rejected: dict[str, int] = field(default_factory=dict)
    errors: dict[str, int] = field(default_factory=dict)   # exceptions in a tick, by kind
    faults: dict[str, int] = field(default_factory=dict)
    reference: dict[str, int] = field(default_factory=dict)
    # timing of the ticks since the last report: O(1) per tick, nothing to copy and sort
    # when /diagnostics is built
    compute: LatencyHistogram = field(default_factory=LatencyHistogram)
    periods: RunningMoments = field(default_factory=RunningMoments)
    run: RunStats = field(default_factory=RunStats)

    @staticmethod
    def bump(table: dict[str, int], key: str) -> None:
        table[key] = table.get(key, 0) + 1


class Supervisor:
    """The loop's state (:class:`LoopState`) and what each stamp step means."""

    def __init__(self) -> None:
        self.state = LoopState.WAITING
        self.last_ns: int | None = None       # the last answered stamp
        self.last_wall: float | None = None   # wall time (s) of the last accepted sample
        self.unaccepted = 0                   # samples since then: rejected or failed
        self.failures = 0                     # failed ticks in a row
        self.fault_reason = ''
        self.fault_latched = False            # a fault not yet reported by health()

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


class ReferenceSource:
    """θ_d at a tick's stamp from the configured ``reference.mode``: the generator (time
    from the run's first stamp), the ``~/reference`` stream, or ``~/joint_trajectory`` as
    joint_trajectory_controller runs it
    (:class:`~tdc_control.trajectory.JointTrajectoryReference`).

    A trajectory is received as plain data (the message mapping stays in the node), checked
    against the clock of the ticks (the last answered stamp) and started at the next tick;
    a refused one is counted by reason and logged, and the previous one goes on.
    """

    def __init__(self, joints: Sequence[str], config: Config, period_ns: int, stats: Stats,
                 log: EventLog) -> None:
        self.n = len(joints)
        self.stream = ReferenceStream(self.n, config.reference_timeout)
        self.trajectory = JointTrajectoryReference(joints, config.trajectory, period_ns)
        self.origin_ns: int | None = None
        # reference.start_from_state: the generator blended from the first sample's position
        self.blend: BlendedReference | None = None
        self.last: ReferenceSample | None = None     # θ_d of the last answered tick
        # (stamp, config, origin, θ_d) made by prepare() for the tick of that stamp
        self._prepared: tuple[int, Config, int, ReferenceSample] | None = None
        self._stats = stats
        self._log = log

    def configure(self, config: Config, period_ns: int) -> None:
        """A new configuration (at a tick): the stream's timeout, JTC's options, the period."""
        self.stream.timeout = config.reference_timeout
        self.trajectory.options = config.trajectory
        self.trajectory.update_period_ns = period_ns

    def receive_trajectory(self, trajectory: Trajectory, now_ns: int | None) -> Rejection | None:
        """A ``~/joint_trajectory`` trajectory, checked at ``now_ns`` (None before the first
        tick: checked again when it starts); it starts at the next tick."""
        rejection = self.trajectory.receive(trajectory, now_ns)
        if rejection is not None:
            self._rejected(rejection)
        return rejection

    def start(self, sample: Sample) -> None:
        """At start-up or a restart: hold the measured position (JTC's activation); a
        trajectory received before starts at this tick."""
        self.trajectory.hold(sample.position, sample.stamp_ns)
        self.update(sample)

    def update(self, sample: Sample) -> None:
        """The start of a tick (JTC's update): a trajectory received since the last tick
        starts here, from the measured state (or, ``interpolate_from_desired_state``, from
        the last θ_d)."""
        # JointTrajectoryReference takes the received trajectory and clears it before it
        # starts it: a trajectory received meanwhile starts at the next tick, not dropped.
        result = self.trajectory.update(sample.stamp_ns, sample.position, sample.velocity)
        if isinstance(result, Rejection):
            self._rejected(result)
        elif isinstance(result, Started):
            self._stats.bump(self._stats.reference, 'trajectories')
            if result.late_ns:
                self._stats.bump(self._stats.reference, 'trajectory_joined_late')
                self._log(logging.WARNING,
                          f'~/joint_trajectory started {result.late_ns * 1e-9:.6g} s after its '
                          "first point's time: θ_d joins it there (a step, as "
                          'joint_trajectory_controller)', None)

    def _rejected(self, rejection: Rejection) -> None:
        stats = self._stats
        stats.bump(stats.reference, 'trajectory_rejected')
        stats.bump(stats.reference, f'trajectory_rejected.{rejection.reason}')
        self._log(logging.WARNING, f'~/joint_trajectory rejected ({rejection.reason}): '
                  f'{rejection.message}; the previous trajectory goes on', None)

    def prepare(self, config: Config, stamp_ns: int) -> None:
        """After a command is out: the generator's θ_d at ``stamp_ns`` (the next stamp on
        the grid), so that the tick of that stamp finds it ready. Only the generator is a
        function of the stamp alone; the stream and the trajectory wait for the sample."""
        if config.mode != 'generator' or self.origin_ns is None or self._ready(config,
                                                                              stamp_ns):
            return
        self._prepared = (stamp_ns, config, self.origin_ns, self._generate(config, stamp_ns))

    def _ready(self, config: Config, stamp_ns: int) -> ReferenceSample | None:
        prepared = self._prepared
        if (prepared is not None and prepared[0] == stamp_ns and prepared[1] is config
                and prepared[2] == self.origin_ns):
            return prepared[3]
        return None

    def _generate(self, config: Config, stamp_ns: int) -> ReferenceSample:
        assert self.origin_ns is not None
        blend = self.blend      # (a new configuration's generator starts unblended)
        generator = blend if blend is not None and blend.reference is config.generator else (
            config.generator)
        return generator.sample(
            tick_time_s(stamp_ns - self.origin_ns, config.law.sample_period))

    def sample(self, config: Config, stamp_ns: int, sample: Sample) -> ReferenceSample:
        """θ_d (and derivatives where known) at a tick's stamp."""
        mode = config.mode
        if mode == 'generator':
            # the same call as the prepared one: the same bits, ready or not
            return self._ready(config, stamp_ns) or self._generate(config, stamp_ns)
        status = 'none'
        found: ReferenceSample | None = None
        if mode == 'topic':
            found, status = self.stream.sample(stamp_ns * 1e-9)
        else:
            found, status = self.trajectory.sample(stamp_ns)
        if status in ('stale', 'empty', 'none'):
            self._stats.bump(self._stats.reference, status)
        if found is None:                   # nothing received yet: hold
            held = self.last.position if self.last is not None else sample.position
            zeros = np.zeros(self.n)
            return ReferenceSample(held, zeros, zeros.copy())
        return found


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
        self._pending: Config | None = None     # applied at the next tick
        self._staged: Config | None = None      # checked, waiting for commit()
        self.stats = Stats()
        # The last command's statistics, taken by record_tick() once it is out (θ_d, θ, τ,
        # compute time): not on the path from sample to command.
        self._unrecorded: tuple[np.ndarray, np.ndarray, np.ndarray, float] | None = None
        self.supervisor = Supervisor()
        self.reference = ReferenceSource(joint_names, self.config, self.period_ns, self.stats,
                                         log)
        self._last_effort: np.ndarray | None = None
        self._activating = False           # activate() called, its first sample not yet taken
        self._warned_at = (0, 0)           # rejected samples, stale references at last report
        self._clock = clock
        self._log = log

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
        :meth:`commit`: several changes that belong together (the parameters of one
        SetParameters request, which rclpy hands over one at a time) reach the law at one
        tick. ValueError (nothing staged) names what is wrong."""
        base = (self._staged or self._pending or self.config).params
        config = build_config({**base, **changes}, self.n)
        self._staged = config
        return config

    def commit(self) -> None:
        """Queue the staged configuration (if any) for the next tick."""
        if self._staged is not None:
            self._pending, self._staged = self._staged, None

    def _apply_pending(self, stamp_ns: int) -> None:
        """Swap in the queued configuration at this tick, bumpless from the old law."""
        config, self._pending = self._pending, None
        assert config is not None
        if self.state is not LoopState.WAITING:
            config.law.restore(self.law.history())
        old = self.config
        self.config, self.law = config, config.law
        self.stats.configs_applied += 1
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
        if self._unrecorded is not None:
            self.record_tick()
        stats, supervisor = self.stats, self.supervisor
        stats.samples += 1
        reason = (sample.reason if isinstance(sample, Rejected)
                  else self.config.envelope.violation(sample))
        if not reason and supervisor.out_of_order(sample.stamp_ns,
                                                  self.config.max_stamp_gap_ns):
            reason = 'out_of_order'
        if reason:
            stats.bump(stats.rejected, reason)
            supervisor.unaccepted += 1
            self._log(logging.WARNING, f'joint_states rejected ({reason}); no command',
                      'rejected')
        if sample.stamp_ns == supervisor.last_ns and self._last_effort is not None:
            # A re-sent state: the same answer, no second step, saturated under the newest
            # effort_limit (it may have been lowered since the answer was computed).
            if not reason:
                stats.repeats += 1
                self._accepted(started)
            limit = (self._pending or self.config).law.effort_limit
            return TickResult(np.minimum(np.maximum(self._last_effort, -limit), limit),
                              Outcome.REPEAT)
        if reason:
            return TickResult(None, Outcome.REJECTED, reason)
        assert isinstance(sample, Sample)
        try:
            if self._pending is not None:
                self._apply_pending(sample.stamp_ns)
            transition = supervisor.classify(sample.stamp_ns, self.period_ns,
                                             self.config.max_stamp_gap_ns)
            if self._activating:
                self._activating = False
                if transition in (Transition.GAP, Transition.SKIP):
                    transition = Transition.ACTIVATE
            self._enter(transition, sample)
            result = self._step(sample, started)
        except Exception as exc:            # never die on a sample: count, restart, go on
            return self._tick_failed(sample, exc)
        if result.outcome is Outcome.COMMAND and supervisor.failures:
            failed_out = supervisor.failures >= MAX_TICK_FAILURES
            supervisor.failures = 0
            if failed_out:              # the first good tick ends a tick_failures fault
                self._clear_fault()
        return result

    def _accepted(self, started: float) -> None:
        """An accepted sample at wall time ``started``: the timeout clock restarts."""
        supervisor = self.supervisor
        if supervisor.last_wall is not None:
            self.stats.periods.add(started - supervisor.last_wall)
        supervisor.last_wall = started
        supervisor.unaccepted = 0

    def _tick_failed(self, sample: Sample, exc: Exception) -> TickResult:
        kind = 'law_error' if isinstance(exc, ValueError) else type(exc).__name__
        self.stats.bump(self.stats.errors, kind)
        self._log(logging.ERROR, f'tick failed ({kind}): {exc}', kind)
        try:
            self.law.reset(sample.position, self._initial_effort(sample))
        except Exception as reset_exc:      # an inconsistent law: the next good sample starts
            self.stats.bump(self.stats.errors, 'reset_error')
            self._log(logging.ERROR, f'law reset failed: {reset_exc}', 'reset_error')
        self._failed()
        return TickResult(None, Outcome.LAW_ERROR, str(exc))

    def _failed(self) -> None:
        """A tick that gave no effort for a sample that was not rejected."""
        supervisor = self.supervisor
        supervisor.unaccepted += 1
        supervisor.failures += 1
        if supervisor.failures == MAX_TICK_FAILURES:
            self._fault('tick_failures', f'{MAX_TICK_FAILURES} failed ticks in a row')

    def _enter(self, transition: Transition, sample: Sample) -> None:
        """Act on a sample's transition before the law steps."""
        last_ns = self.supervisor.last_ns
        if transition is Transition.START:
            self._start(sample)
        elif transition is Transition.RESTART:
            assert last_ns is not None
            self.stats.resets += 1
            self._log(logging.WARNING,
                      f'joint_states stamp went back {(last_ns - sample.stamp_ns) * 1e-9:.6g} '
                      's: reset (simulator restart?)', None)
            self._start(sample)
        elif transition is Transition.GAP:
            assert last_ns is not None
            self._fault('stamp_gap', f'stamp gap of {(sample.stamp_ns - last_ns) * 1e-9:.6g} s')
            self._resume(sample)
        elif transition is Transition.SKIP:
            self.stats.skipped += 1           # one or a few samples missed: not a fault
            self._resume(sample)
        elif transition is Transition.RECOVER:
            self._clear_fault()               # no stamp gap: the history is still valid
        elif transition is Transition.ACTIVATE:
            self._activated(sample)

    def _start(self, sample: Sample) -> None:
        """Start as the in-process loop does: θ(k−1) = θ(k−2) = θ, τ(k−1) = applied."""
        reference = self.reference
        reference.origin_ns = sample.stamp_ns
        reference.last = None
        self.stats.run = RunStats()
        previous = None
        if self.config.mode != 'generator':
            # θ_d(k−1) from the stream, so TDCIM's θ_d difference does not see the step from
            # "reference = position" to the stream's first value. (The generator starts at
            # θ_d(0) = θ(0) as the in-process loop does, and must stay identical to it.)
            reference.start(sample)
            previous = reference.sample(self.config, sample.stamp_ns - self.period_ns,
                                        sample).position
        else:
            source = blended(self.config.generator, self.config.params, sample.position)
            reference.blend = source if isinstance(source, BlendedReference) else None
            gap = start_gap_warning(self.joint_names, sample.position,
                                    self.config.generator.sample(0.0).position)
            if gap and reference.blend is None:
                self._log(logging.WARNING, gap, None)
        self.law.reset(sample.position, self._initial_effort(sample), reference=previous)
        self._clear_fault()

    def _resume(self, sample: Sample) -> None:
        """Re-initialise the sample history after a gap: θ(k−1), θ(k−2) as if the arm moved
        at its measured velocity (at rest if none), θ_d(k−1), θ_d(k−2) from the reference
        one and two periods earlier, τ(k−1) the measured effort. The law's other state
        (TDCIM's Σe*, filter states) is kept: it is an integral, not a difference quotient,
        and dropping it on every missed sample would lose the disturbance estimate."""
        period = self.law.sample_period
        period_ns = self.period_ns
        velocity = sample.velocity if sample.velocity is not None else np.zeros(self.n)
        history = self.law.history()
        history.position_prev = sample.position - velocity * period
        history.position_prev2 = sample.position - 2.0 * velocity * period
        history.reference_prev = self.reference.sample(
            self.config, sample.stamp_ns - period_ns, sample).position
        history.reference_prev2 = self.reference.sample(
            self.config, sample.stamp_ns - 2 * period_ns, sample).position
        if sample.effort is not None:
            history.effort_prev = sample.effort.copy()
        self.law.restore(history)
        self._clear_fault()

    def _activated(self, sample: Sample) -> None:
        """The first sample after a pause in which the plant went on (its drive holding,
        braking or letting go, :meth:`deactivate`): the history is re-initialised from the
        sample as after a gap (:meth:`_resume`), and the first commands are slew-limited
        from its (the applied) effort, by the step the loop was making when it paused —
        the machinery of a bumpless law switch (``Law.limit_slew``). In trajectory mode θ_d
        holds the measured position until a new trajectory comes, as
        joint_trajectory_controller does on activation."""
        self.stats.activations += 1
        step = self.law.history().effort_step
        if self.config.mode == 'trajectory':
            self.reference.trajectory.hold(sample.position, sample.stamp_ns)
        self._resume(sample)
        if step is not None:
            self.law.limit_slew(step)
        self._log(logging.INFO, f'resumed at stamp {sample.stamp_ns * 1e-9:.9f} s after a pause '
                  'of the stamps: history from this sample, effort slew-limited', None)

    def _initial_effort(self, sample: Sample) -> np.ndarray:
        return sample.effort.copy() if sample.effort is not None else np.zeros(self.n)

    def _step(self, sample: Sample, started: float) -> TickResult:
        config = self.config
        self.reference.update(sample)
        reference = self.reference.sample(config, sample.stamp_ns, sample)
        applied = sample.effort if config.use_measured_effort else None
        effort = self.law.step(reference.position, sample.position, reference.velocity,
                               reference.acceleration, applied)
        if not all_finite(effort):
            self._fault('non_finite_effort', 'the law produced a non-finite effort')
            self.law.reset(sample.position, self._initial_effort(sample))
            self._failed()
            return TickResult(None, Outcome.FAULT, 'non_finite_effort')
        self.reference.last = reference
        self.supervisor.last_ns = sample.stamp_ns
        self._last_effort = effort
        self.stats.ticks += 1
        self._accepted(started)
        self._unrecorded = (reference.position, sample.position, effort,
                            self._clock() - started)
        return TickResult(effort, Outcome.COMMAND)

    def record_tick(self) -> None:
        """Count the last command in the run statistics (saturated ticks, RMS and max error,
        effort steps, compute time). The node calls it once the command is out; the next
        tick and every report call it too, so nothing is ever left uncounted. O(1)."""
        if self._unrecorded is None:
            return
        reference, position, effort, elapsed_s = self._unrecorded
        self._unrecorded = None
        stats = self.stats
        # the law is still the one that computed it: a swap or reset comes after this
        if (effort != self.law.effort_unsaturated).any():
            stats.saturated += 1
        stats.run.add(reference - position, effort)
        stats.compute.add(elapsed_s)
        last_ns = self.supervisor.last_ns
        if last_ns is not None:                 # the next tick's θ_d, off its path
            self.reference.prepare(self._pending or self.config, last_ns + self.period_ns)

    # ------------------------------------------------------------------ faults
    def _fault(self, kind: str, text: str) -> bool:
        """Enter the fault state (counted by kind); True if newly entered. The ERROR is left
        to the next :meth:`health` (the fault is latched until then)."""
        self.stats.bump(self.stats.faults, kind)
        entered = self.supervisor.fault(text)
        if entered:
            self._log(logging.ERROR, f'fault: {text}', 'fault')
        return entered

    def _clear_fault(self) -> None:
        if self.supervisor.failures >= MAX_TICK_FAILURES:
            return                      # only a tick that succeeds ends tick_failures
        if self.supervisor.run():
            self._log(logging.INFO,
                      f'samples resumed after fault ({self.supervisor.fault_reason})', 'resumed')

    def check_timeout(self) -> bool:
        """The watchdog: no sample for ``state_timeout`` (wall clock) while running is the
        fault state. True if it entered it now (report it at once)."""
        timeout, supervisor = self.config.state_timeout, self.supervisor
        if supervisor.timed_out(self._clock(), timeout):
            if supervisor.unaccepted:
                return self._fault('no_valid_samples',
                                   f'no valid joint_states for {timeout:g} s '
                                   f'({supervisor.unaccepted} rejected or failed)')
            return self._fault('state_timeout', f'no joint_states for {timeout:g} s')
        return False

    # ------------------------------------------------------------------ pause (lifecycle)
    def deactivate(self) -> np.ndarray | None:
        """The node stops commanding (its lifecycle's deactivate): the last effort it
        commanded (None before the first), for the one command that hands the arm over to
        the drive. Nothing else changes: the law keeps its state for :meth:`activate`."""
        self._activating = False
        if self._last_effort is None:
            return None
        limit = (self._pending or self.config).law.effort_limit   # as a repeat's answer
        return np.minimum(np.maximum(self._last_effort, -limit), limit)

    def activate(self) -> None:
        """The node commands again. The first accepted sample resumes the law: if its stamp
        follows the last answered one (a lockstep plant waited) the history is valid and
        the run goes on as if never paused; if the stamps went on (the plant kept running)
        it is :attr:`Transition.ACTIVATE`, bumpless (:meth:`_activated`). Before any sample
        it starts as at start-up. The ``state_timeout`` clock starts now, not at the last
        sample before the pause."""
        supervisor = self.supervisor
        self._activating = supervisor.state is not LoopState.WAITING
        if supervisor.last_wall is not None:
            supervisor.last_wall = self._clock()
        supervisor.unaccepted = 0

    # ------------------------------------------------------------------ diagnostics
    def diagnostics_values(self) -> dict[str, str]:
        self.record_tick()
        stats = self.stats
        values = {'law': self.law.name, 'state': self.state.value,
                  'reference_mode': self.config.mode, 'ticks': str(stats.ticks),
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
                              ('fault.', stats.faults),
                              ('reference.', stats.reference)):
            values.update({prefix + key: str(count) for key, count in sorted(table.items())})
        if stats.periods.count > 1:
            values['tick_rate_hz'] = f'{1.0 / max(stats.periods.mean, 1e-12):.6g}'
            values['period_jitter_ms'] = f'{stats.periods.std * 1e3:.4g}'
        values.update(stats.compute.summary_us('compute'))
        if self.supervisor.fault_reason:
            values['last_fault'] = self.supervisor.fault_reason
        return values

    def health(self) -> Health:
        """The report since the last one, and the start of a new one: ERROR while in (or
        since the last report through) a fault, WARN while waiting or when samples were
        rejected or the reference went stale since the last report, else OK. Starts a new
        timing window (tick rate, jitter, compute time)."""
        values = self.diagnostics_values()
        stats, supervisor = self.stats, self.supervisor
        stats.compute.reset()
        stats.periods.reset()
        if self.state is LoopState.FAULT or supervisor.fault_latched:
            level, message = Level.ERROR, f'fault: {supervisor.fault_reason}'
        elif self.state is LoopState.WAITING:
            level, message = Level.WARN, 'waiting for joint_states'
        else:
            level, message = Level.OK, 'running'
        warned = (sum(stats.rejected.values()) + sum(stats.errors.values()),
                  stats.reference.get('stale', 0))
        if level is Level.OK and warned != self._warned_at:
            level = Level.WARN
            message = 'samples rejected' if warned[0] != self._warned_at[0] else 'reference stale'
        self._warned_at = warned
        supervisor.fault_latched = self.state is LoopState.FAULT
        return Health(level, message, values)
