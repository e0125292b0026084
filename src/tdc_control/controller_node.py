"""``tdc_controller``: a control law on ROS 2 topics (``ros2 run tdc_control tdc_controller``).

Thin by design: parameters, topics and timing. The law comes from
:func:`tdc_control.laws.build_law`, the reference from :class:`tdc_control.reference.Reference`
or :mod:`tdc_control.reference_stream`; nothing of the control math is here.

Each ``joint_states`` message is one control tick: joints matched by name (any order, extra
joints ignored), θ_d sampled at the tick's stamp, one law step, one ``effort_commands``
message stamped with the state's stamp, one ``~/controller_state`` (layout in
:mod:`tdc_control.state_layout`). The generator's time is the tick's stamp minus the first
tick's stamp, so in lockstep with ``tdc_plant_sim`` (sim time from 0) it is the in-process
``k·L`` and the run reproduces ``tdc sim``.

Safety: a sample with a non-finite value, a missing joint, duplicate names or mismatched
array lengths gives no command (counted by kind). A stamp step above ``max_stamp_gap`` (default
1.5·L: one missed sample) is a gap: fault counted and the history re-initialised from the
resumed sample (its measured velocity, the reference one period earlier) so no difference
quotient of the time-delay estimate spans the gap. No
sample for ``state_timeout`` (wall time) is the fault state: nothing to answer, diagnostics
ERROR until samples resume (then with a stamp gap the history is re-initialised, without one
it is still valid). A stamp earlier than the last (a simulator restart) resets the
controller as at start-up. A repeated stamp (a lockstep plant re-sending an unanswered
state) is answered with the same command again, without a second law step.

Parameter changes go through the standard services: the on-set callback builds and checks
the complete new configuration (a new law object) and either rejects it with the field,
value and rule, or queues it; it is applied at the next tick, the new law continuing from
the old law's ``history()`` (bumpless).

Timing: ``joint_states`` is taken by a thread of its own (:class:`DedicatedSubscription`),
not by the executor, whose per-wake-up overhead is most of a millisecond here; the
executor serves parameters, references, diagnostics and the watchdog, sharing state with
the input thread under one lock. The subscription keeps only the newest state (depth 1): a
controller that fell behind answers the present, and the skipped sample is a stamp gap.
``/diagnostics`` also reports the run since the last start (``run_rms_error_rad``,
``run_max_error_rad``, ``run_max_effort_step``), so a run is judged without recording it.
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout
from trajectory_msgs.msg import JointTrajectory

from tdc_control import state_layout
from tdc_control.laws import Law, build_law, law_specs
from tdc_control.node_specs import COMMAND_TYPES, REFERENCE_MODES
from tdc_control.node_specs import CONTROLLER_NODE_SPECS as NODE_SPECS
from tdc_control.params import Params, check_choice, finite_float, positive_float
from tdc_control.realtime import (
    LatencyHistogram,
    RunningMoments,
    apply_process_settings,
)
from tdc_control.reference import REFERENCE_SPECS, Reference, ReferenceSample, tick_time_s
from tdc_control.reference_stream import Knot, ReferenceStream, TrajectorySampler, make_knot
from tdc_control.ros_params import (
    CheckedParameters,
    DedicatedSubscription,
    check_types,
    declare_specs,
    parameters_to_dict,
    run_node,
)
from tdc_control.validation import validate_params

NODE_NAME = 'tdc_controller'
@dataclass
class Config:
    """A checked configuration: the law object and reference generator built from it."""

    params: Params
    law: Law
    generator: Reference
    mode: str
    reference_timeout: float
    state_timeout: float
    max_stamp_gap_ns: int
    use_measured_effort: bool


def build_config(params: Params, n_joints: int) -> Config:
    """Build and check everything a configuration implies; ValueError names what is wrong."""
    law = build_law(params, n_joints)
    generator = Reference.from_params(params, n_joints)
    mode = check_choice('reference.mode', params['reference.mode'], REFERENCE_MODES)
    gap = finite_float('max_stamp_gap', params['max_stamp_gap'])
    if gap < 0.0:
        gap = 10.0 * law.sample_period
    return Config(params, law, generator, mode,
                  positive_float('reference.timeout', params['reference.timeout']),
                  positive_float('state_timeout', params['state_timeout']),
                  int(round(gap * 1e9)), bool(params['use_measured_effort']))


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


class Stats:
    """Counters and timing windows for /diagnostics."""

    def __init__(self) -> None:
        self.ticks = 0
        self.repeats = 0
        self.saturated = 0
        self.resets = 0
        self.skipped = 0
        self.configs_applied = 0
        self.rejected: dict[str, int] = {}
        self.faults: dict[str, int] = {}
        self.reference: dict[str, int] = {}
        # timing of the ticks since the last report: O(1) per tick, nothing to copy and
        # sort under the lock when /diagnostics is built
        self.compute = LatencyHistogram()
        self.periods = RunningMoments()
        self.last_wall: float | None = None
        self.run = RunStats()

    @staticmethod
    def bump(table: dict[str, int], key: str) -> None:
        table[key] = table.get(key, 0) + 1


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


@dataclass
class Sample:
    """One accepted joint_states message, in ``joints`` order."""

    stamp_ns: int
    position: np.ndarray
    velocity: np.ndarray | None
    effort: np.ndarray | None


def stamp_to_ns(stamp: Time) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


class ControllerNode(CheckedParameters):
    """The ROS side of one law; see the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self._specs = {spec.name: spec for spec in (NODE_SPECS + law_specs() + REFERENCE_SPECS)}
        params = declare_specs(self, self._specs.values())
        self.joints = tuple(params['joints'])
        if not self.joints or len(set(self.joints)) != len(self.joints):
            raise ValueError(f'joints: {list(self.joints)!r} must be distinct joint names')
        self.n = len(self.joints)
        self.command_type = check_choice('command_type', params['command_type'], COMMAND_TYPES)
        validate_params(params, self.n, self._specs.values(), build_active_law=False)
        self.config = build_config(params, self.n)
        self.law = self.config.law
        self._pending: Config | None = None
        self.stats = Stats()
        self.state = 'waiting'            # waiting → running ⇄ fault
        self._fault_reason = ''
        self._fault_latched = False
        self._origin_ns: int | None = None
        self._last_ns: int | None = None  # last answered stamp
        self._last_command: Any = None
        self._last_reference: ReferenceSample | None = None
        self._map = JointMap(self.joints)
        self._reference_map = JointMap(self.joints)
        self._warned_at = (0, 0)           # rejected samples, stale references at last diag
        self._stream = ReferenceStream(self.n, self.config.reference_timeout)
        self._trajectory: TrajectorySampler | None = None
        self._pending_trajectory: JointTrajectory | None = None

        layout = state_layout.layout_for(self.joints)
        self._state_msg = Float64MultiArray(layout=MultiArrayLayout(dim=[
            MultiArrayDimension(label=layout.field_label, size=layout.n_fields,
                                stride=layout.n_fields * layout.n_joints),
            MultiArrayDimension(label=layout.joint_label, size=layout.n_joints,
                                stride=layout.n_joints)], data_offset=0))

        # joint_states: best effort so reliable (joint_state_broadcaster) and sensor-data
        # publishers both match; effort_commands reliable (what effort controllers take).
        # Depth 1: a controller that fell behind must answer the newest state, not work
        # through a queue of stale ones (answers late by the queue length destabilise the
        # time-delay estimate); a skipped sample is a stamp gap, handled as such.
        sensor = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                            reliability=ReliabilityPolicy.BEST_EFFORT)
        reliable = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                              reliability=ReliabilityPolicy.RELIABLE)
        stream = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                            reliability=ReliabilityPolicy.RELIABLE)
        command_msg = JointState if self.command_type == 'joint_state' else Float64MultiArray
        # A deep history on the 1 kHz publishers: a reliable reader that stalls (a bag
        # recorder on a busy host) is re-sent what it missed instead of losing it once ten
        # newer samples have replaced it. The loop's own readers are best effort: unaffected.
        self._command_pub = self.create_publisher(command_msg, 'effort_commands', stream)
        self._command_msg = (JointState(name=list(self.joints)) if command_msg is JointState
                             else Float64MultiArray())
        self._state_pub = self.create_publisher(Float64MultiArray, '~/controller_state', stream)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', reliable)
        # One lock for the state the input thread and the executor's callbacks share.
        self._lock = threading.RLock()
        self._input = DedicatedSubscription(self, JointState, 'joint_states',
                                            self._on_joint_states, sensor,
                                            int(params['thread_priority']),
                                            (self._watchdog_period(), self._check_timeout))
        self.create_subscription(JointState, '~/reference', self._on_reference, stream)
        self.create_subscription(JointTrajectory, '~/joint_trajectory', self._on_trajectory,
                                 reliable)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_timer(1.0, self._publish_diagnostics)
        # every thread exists now
        self._cpu_latency = apply_process_settings(params, self.get_logger())
        self.get_logger().info(
            f'law {self.law.name} on {", ".join(self.joints)}, L = '
            f'{self.law.sample_period * 1e3:g} ms, reference {self.config.mode}, commands '
            f'{self.command_type}')

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        with self._lock:
            return self._check_parameters(parameters)

    def _check_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        try:
            check_types(self._specs, parameters)
            changes = parameters_to_dict(parameters)
            base = (self._pending or self.config).params
            # the whole set: every parameter's rule, in use or not (issue 16 item 8)
            validate_params({**base, **changes}, self.n, self._specs.values(),
                            build_active_law=False)      # build_config builds it
            config = build_config({**base, **changes}, self.n)
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._pending = config
        return SetParametersResult(successful=True)

    def _apply_pending(self, stamp_ns: int) -> None:
        """Swap in a queued configuration at this tick, bumpless from the old law's state."""
        config, self._pending = self._pending, None
        assert config is not None
        if self.state != 'waiting':
            config.law.restore(self.law.history())
        old = self.config
        self.config, self.law = config, config.law
        self.stats.configs_applied += 1
        if config.reference_timeout != old.reference_timeout:
            self._stream.timeout = config.reference_timeout
        changed = sorted(k for k, v in config.params.items() if old.params.get(k) != v)
        self.get_logger().info(f'configuration applied at stamp {stamp_ns * 1e-9:.9f} s: '
                               f'{", ".join(changed) or "no change"} (law {self.law.name})')

    def _watchdog_period(self) -> float:
        # Fixed at start-up (timers are not re-created from the input thread): a later,
        # shorter state_timeout is detected to within this period.
        return max(0.005, min(0.05, self.config.state_timeout / 10.0))

    # ------------------------------------------------------------------ inputs
    def _on_reference(self, msg: JointState) -> None:
        index, error = self._reference_map.lookup(msg.name)
        try:
            if index is None:
                raise ValueError(f'reference.name: {error}')
            velocity = np.asarray(msg.velocity)[index] if len(msg.velocity) else None
            if len(msg.position) != len(msg.name) or (
                    velocity is not None and len(msg.velocity) != len(msg.name)):
                raise ValueError('reference: array lengths do not match the names')
            knot = make_knot(stamp_to_ns(msg.header.stamp) * 1e-9, self.n,
                             np.asarray(msg.position)[index], velocity)
            with self._lock:
                self._stream.add(knot)
        except ValueError as exc:
            self.stats.bump(self.stats.reference, 'rejected')
            self.get_logger().warning(f'~/reference sample rejected: {exc}',
                                      throttle_duration_sec=1.0)

    def _on_trajectory(self, msg: JointTrajectory) -> None:
        missing = [j for j in self.joints if j not in msg.joint_names]
        if missing or not msg.points:
            self.stats.bump(self.stats.reference, 'trajectory_rejected')
            self.get_logger().warning(
                f'~/joint_trajectory rejected: joints {missing} missing' if missing
                else '~/joint_trajectory rejected: no points')
            return
        self._pending_trajectory = msg   # activated at the next tick (its time is "now")

    def _activate_trajectory(self, msg: JointTrajectory, now_ns: int,
                             current: ReferenceSample) -> None:
        index = [list(msg.joint_names).index(j) for j in self.joints]
        start_ns = stamp_to_ns(msg.header.stamp) or now_ns   # zero stamp: start now
        start_s = start_ns * 1e-9
        try:
            points = []
            for i, point in enumerate(msg.points):
                offset = point.time_from_start.sec + point.time_from_start.nanosec * 1e-9

                def pick(values: Sequence[float]) -> Any:
                    return [values[j] for j in index] if len(values) else None
                if len(point.positions) != len(msg.joint_names):
                    raise ValueError(f'joint_trajectory.points[{i}].positions: '
                                     f'{len(point.positions)} values for '
                                     f'{len(msg.joint_names)} joints')
                points.append(make_knot(start_s + offset, self.n, pick(point.positions),
                                        pick(point.velocities), pick(point.accelerations),
                                        field=f'joint_trajectory.points[{i}]'))
            # The segment from the present reference to the first point interpolates with
            # what the first point gives, like joint_trajectory_controller.
            first, zeros = points[0], np.zeros(self.n)
            velocity = current.velocity if current.velocity is not None else zeros
            acceleration = current.acceleration if current.acceleration is not None else zeros
            start = Knot(start_s, current.position,
                         velocity if first.velocity is not None else None,
                         acceleration if first.acceleration is not None else None)
            self._trajectory = TrajectorySampler(start, points)
        except (ValueError, IndexError) as exc:
            self.stats.bump(self.stats.reference, 'trajectory_rejected')
            self.get_logger().warning(f'~/joint_trajectory rejected: {exc}')
            return
        self.stats.bump(self.stats.reference, 'trajectories')

    def _parse(self, msg: JointState) -> Sample | str:
        """The sample in ``joints`` order, or the reason it is rejected."""
        index, error = self._map.lookup(msg.name)
        if index is None:
            return error
        count = len(msg.name)
        if len(msg.position) != count or len(msg.velocity) not in (0, count) or len(
                msg.effort) not in (0, count):
            return 'length_mismatch'
        position = np.asarray(msg.position, dtype=float)[index]
        velocity = np.asarray(msg.velocity, dtype=float)[index] if len(msg.velocity) else None
        effort = np.asarray(msg.effort, dtype=float)[index] if len(msg.effort) else None
        total = position.sum()
        if velocity is not None:
            total += velocity.sum()
        if effort is not None:
            total += effort.sum()
        if not math.isfinite(total):
            return 'non_finite'
        return Sample(stamp_to_ns(msg.header.stamp), position, velocity, effort)

    # ------------------------------------------------------------------ one tick
    def close(self) -> None:
        """Stop the input thread, withdraw the CPU latency request (before destroy_node)."""
        self._input.close()
        self._cpu_latency.close()

    def _on_joint_states(self, msg: JointState) -> None:
        with self._lock:
            self._tick(msg)

    def _tick(self, msg: JointState) -> None:
        started = time.perf_counter()
        stats = self.stats
        if stats.last_wall is not None:
            stats.periods.add(started - stats.last_wall)
        stats.last_wall = started
        stamp_ns = stamp_to_ns(msg.header.stamp)
        if stamp_ns == self._last_ns and self._last_command is not None:
            stats.repeats += 1            # a re-sent state: the same answer, no second step
            self._command_pub.publish(self._last_command)
            return
        sample = self._parse(msg)
        if isinstance(sample, str):
            stats.bump(stats.rejected, sample)
            self.get_logger().warning(f'joint_states rejected ({sample}); no command',
                                      throttle_duration_sec=1.0)
            return
        if self._pending is not None:
            self._apply_pending(stamp_ns)
        if self.state == 'waiting' or self._last_ns is None:
            self._start(sample)
        elif stamp_ns < self._last_ns:
            stats.resets += 1
            self.get_logger().warning(
                f'joint_states stamp went back {(self._last_ns - stamp_ns) * 1e-9:.6g} s: '
                'reset (simulator restart?)')
            self._start(sample)
        elif self.config.max_stamp_gap_ns and (
                stamp_ns - self._last_ns > self.config.max_stamp_gap_ns):
            self._fault('stamp_gap', f'stamp gap of {(stamp_ns - self._last_ns) * 1e-9:.6g} s')
            self._resume(sample)
        elif 2 * (stamp_ns - self._last_ns) > 3 * self._period_ns():
            stats.skipped += 1                # one or a few samples missed: not a fault
            self._resume(sample)
        elif self.state == 'fault':
            self._clear_fault()            # no stamp gap: the history is still valid
        self._step(sample, started)

    def _start(self, sample: Sample) -> None:
        """Start as the in-process loop does: θ(k−1) = θ(k−2) = θ, τ(k−1) = applied."""
        self._origin_ns = sample.stamp_ns
        self._last_reference = None
        self.stats.run = RunStats()
        previous = None
        if self.config.mode != 'generator':
            # θ_d(k−1) from the stream, so TDCIM's θ_d difference does not see the step from
            # "reference = position" to the stream's first value. (The generator starts at
            # θ_d(0) = θ(0) as the in-process loop does, and must stay identical to it.)
            self._activate_trajectory_if_pending(sample)
            previous = self._reference(sample.stamp_ns - self._period_ns(), sample).position
        self.law.reset(sample.position, self._initial_effort(sample), reference=previous)
        if self.state == 'fault':
            self._clear_fault()
        self.state = 'running'

    def _resume(self, sample: Sample) -> None:
        """Re-initialise the sample history after a gap: θ(k−1), θ(k−2) as if the arm moved
        at its measured velocity (at rest if none), θ_d(k−1), θ_d(k−2) from the reference
        one and two periods earlier, τ(k−1) the measured effort. The law's other state
        (TDCIM's Σe*, filter states) is kept: it is an integral, not a difference quotient,
        and dropping it on every missed sample would lose the disturbance estimate."""
        period = self.law.sample_period
        period_ns = self._period_ns()
        velocity = sample.velocity if sample.velocity is not None else np.zeros(self.n)
        history = self.law.history()
        history.position_prev = sample.position - velocity * period
        history.position_prev2 = sample.position - 2.0 * velocity * period
        history.reference_prev = self._reference(sample.stamp_ns - period_ns, sample).position
        history.reference_prev2 = self._reference(sample.stamp_ns - 2 * period_ns,
                                                  sample).position
        if sample.effort is not None:
            history.effort_prev = sample.effort.copy()
        self.law.restore(history)
        self._clear_fault()

    def _initial_effort(self, sample: Sample) -> np.ndarray:
        return sample.effort.copy() if sample.effort is not None else np.zeros(self.n)

    def _step(self, sample: Sample, started: float) -> None:
        config = self.config
        self._activate_trajectory_if_pending(sample)
        reference = self._reference(sample.stamp_ns, sample)
        applied = sample.effort if config.use_measured_effort else None
        try:
            effort = self.law.step(reference.position, sample.position, reference.velocity,
                                   reference.acceleration, applied)
        except ValueError as exc:           # cannot happen for checked samples; never die
            self.stats.bump(self.stats.rejected, 'law_error')
            self.get_logger().error(f'law step failed: {exc}', throttle_duration_sec=1.0)
            return
        if not math.isfinite(float(effort.sum())):
            self._fault('non_finite_effort', 'the law produced a non-finite effort')
            self.law.reset(sample.position, self._initial_effort(sample))
            return
        self._last_reference = reference
        self._publish(sample, effort)
        stats = self.stats
        stats.ticks += 1
        if (effort != self.law.effort_unsaturated).any():
            stats.saturated += 1
        error = reference.position - sample.position
        stats.run.add(error, effort)
        stats.compute.add(time.perf_counter() - started)

    def _period_ns(self) -> int:
        return int(round(self.law.sample_period * 1e9))

    def _activate_trajectory_if_pending(self, sample: Sample) -> None:
        if self._pending_trajectory is not None:
            current = self._last_reference or ReferenceSample(
                sample.position, np.zeros(self.n), np.zeros(self.n))
            self._activate_trajectory(self._pending_trajectory, sample.stamp_ns, current)
            self._pending_trajectory = None

    def _reference(self, stamp_ns: int, sample: Sample) -> ReferenceSample:
        """θ_d (and derivatives where known) at a tick's stamp, from the configured source."""
        mode = self.config.mode
        if mode == 'generator':
            assert self._origin_ns is not None
            return self.config.generator.sample(
                tick_time_s(stamp_ns - self._origin_ns, self.law.sample_period))
        status = 'none'
        found: ReferenceSample | None = None
        if mode == 'topic':
            found, status = self._stream.sample(stamp_ns * 1e-9)
        elif self._trajectory is not None:
            found, status = self._trajectory.sample(stamp_ns * 1e-9)
        if status in ('stale', 'empty', 'none'):
            self.stats.bump(self.stats.reference, status)
        if found is None:                   # nothing received yet: hold
            held = (self._last_reference.position if self._last_reference is not None
                    else sample.position)
            zeros = np.zeros(self.n)
            return ReferenceSample(held, zeros, zeros.copy())
        return found

    def _publish(self, sample: Sample, effort: np.ndarray) -> None:
        # One command message, refilled each tick (building a JointState costs more than
        # publishing it); it is also what a repeated state is answered with.
        command = self._command_msg
        if self.command_type == 'joint_state':
            command.effort = effort.tolist()
            command.header.stamp.sec, command.header.stamp.nanosec = divmod(
                sample.stamp_ns, 1_000_000_000)
        else:
            command.data = effort.tolist()
        self._command_pub.publish(command)
        self._last_command = command
        self._last_ns = sample.stamp_ns
        self._state_msg.data = state_layout.pack(sample.stamp_ns * 1e-9,
                                                 self.law.internals).tolist()
        self._state_pub.publish(self._state_msg)

    # ------------------------------------------------------------------ faults
    def _fault(self, kind: str, text: str, publish_now: bool = False) -> None:
        """Enter the fault state. The tick path leaves the ERROR to the 1 Hz diagnostics
        (the fault is latched until then); building and publishing a DiagnosticArray there
        would cost the loop several periods. The watchdog, off the tick path, publishes
        at once (``publish_now``)."""
        self.stats.bump(self.stats.faults, kind)
        self._fault_reason = text
        self._fault_latched = True
        if self.state != 'fault':
            self.state = 'fault'
            self.get_logger().error(f'fault: {text}', throttle_duration_sec=1.0)
            if publish_now:
                self._publish_diagnostics()

    def _clear_fault(self) -> None:
        if self.state == 'fault':
            self.get_logger().info(f'samples resumed after fault ({self._fault_reason})',
                                   throttle_duration_sec=1.0)
        self.state = 'running'

    def _check_timeout(self) -> None:
        with self._lock:
            self._check_timeout_locked()

    def _check_timeout_locked(self) -> None:
        last = self.stats.last_wall
        if self.state == 'running' and last is not None and (
                time.perf_counter() - last > self.config.state_timeout):
            self._fault('state_timeout', f'no joint_states for {self.config.state_timeout:g} s',
                        publish_now=True)

    # ------------------------------------------------------------------ diagnostics
    def diagnostics_values(self) -> dict[str, str]:
        stats = self.stats
        values = {'law': self.law.name, 'state': self.state,
                  'reference_mode': self.config.mode, 'ticks': str(stats.ticks),
                  'repeated_states': str(stats.repeats), 'saturated_ticks': str(stats.saturated),
                  'resets': str(stats.resets), 'skipped_samples': str(stats.skipped),
                  'configs_applied': str(stats.configs_applied),
                  'rejected_samples': str(sum(stats.rejected.values())),
                  'faults': str(sum(stats.faults.values()))}
        values.update(stats.run.values())
        for prefix, table in (('rejected.', stats.rejected), ('fault.', stats.faults),
                              ('reference.', stats.reference)):
            values.update({prefix + key: str(count) for key, count in sorted(table.items())})
        if stats.periods.count > 1:
            values['tick_rate_hz'] = f'{1.0 / max(stats.periods.mean, 1e-12):.6g}'
            values['period_jitter_ms'] = f'{stats.periods.std * 1e3:.4g}'
        values.update(stats.compute.summary_us('compute'))
        if self._fault_reason:
            values['last_fault'] = self._fault_reason
        return values

    def _publish_diagnostics(self) -> None:
        """Read the state under the lock (and start a new timing window); build and publish
        the message outside it, so the report holds the tick path for microseconds only."""
        with self._lock:
            values = self.diagnostics_values()
            self.stats.compute.reset()
            self.stats.periods.reset()
            if self.state == 'fault' or self._fault_latched:
                level, message = DiagnosticStatus.ERROR, f'fault: {self._fault_reason}'
            elif self.state == 'waiting':
                level, message = DiagnosticStatus.WARN, 'waiting for joint_states'
            else:
                level, message = DiagnosticStatus.OK, 'running'
            warned = (sum(self.stats.rejected.values()), self.stats.reference.get('stale', 0))
            if level == DiagnosticStatus.OK and warned != self._warned_at:
                level = DiagnosticStatus.WARN
                message = ('samples rejected' if warned[0] != self._warned_at[0]
                           else 'reference stale')
            self._warned_at = warned
            self._fault_latched = self.state == 'fault'
        status = DiagnosticStatus(level=level, name=f'{self.get_name()}: control loop',
                                  message=message, hardware_id=self.get_name(),
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(array)


def main(args: Sequence[str] | None = None) -> int:
    return run_node(ControllerNode, NODE_NAME, args)


if __name__ == '__main__':
    sys.exit(main())
