"""``tdc_plant_sim``: a plant model behind ROS 2 topics, standing in for the hardware.

Thin by design: the model comes from :func:`tdc_plant_sim.build_plant`; this node only adds
parameters, topics and timing. It publishes ``joint_states`` (position; velocity where the
model measures it; effort = the effort applied over the last period) stamped with the
simulation time (and ``/clock``), and takes ``effort_commands`` (``command_type``
joint_state or float64_multi_array, as the controller sends them).

``mode``:

- ``lockstep``: publish the state of period k, wait for the command answering it (matched by
  stamp; a float64_multi_array has none, so the first command after the state), step one
  period, repeat as fast as the loop allows. Deterministic: with ``tdc_controller`` it
  reproduces the in-process ``tdc sim``. An unanswered state is re-sent after
  ``lockstep_timeout``, doubling up to 1 s, so a missing controller never deadlocks it; the
  first state waits for ``wait_for_subscribers`` joint_states subscribers.
- ``realtime``: a wall-clock timer at ``sample_period`` steps the model, each command applied
  from the moment it arrives (zero-order hold, piecewise within the period); the effort
  reported is the period's mean. A brake holds the arm until the first command arrives.
  With no command for ``command_timeout`` the plant applies zero effort and says so (a
  drive's watchdog). The plant times itself: how late each tick woke, and how long each
  state took to be answered (p50/p99/max in µs, in ``/diagnostics`` and the final log line).

Both stop after ``duration`` seconds of simulated time (0: run forever). Payload parameters
(``Plant.RUNTIME_PARAMS``: ``added_mass``, ``mass``, …) change at run time through the
parameter services, applied before the next step. Bad commands (non-finite, wrong length,
unknown or missing names) are rejected and counted; a non-finite input is never integrated.
"""

from __future__ import annotations

import copy
import math
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from tdc_control.node_specs import COMMAND_TYPES
from tdc_control.node_specs import PLANT_MODES as MODES
from tdc_control.node_specs import PLANT_NODE_SPECS as NODE_SPECS
from tdc_control.params import check_choice, positive_float
from tdc_control.realtime import (
    LatencyHistogram,
    apply_process_settings,
    set_thread_priority,
)
from tdc_control.ros_params import (
    CheckedParameters,
    DedicatedSubscription,
    check_types,
    declare_specs,
    parameters_to_dict,
    run_node,
)
from tdc_plant_sim import build_plant, plant_specs
from tdc_plant_sim.registry import MODEL_SPEC

NODE_NAME = 'tdc_plant_sim'
MAX_BACKOFF_S = 1.0
ACK_TIMEOUT_S = 1.0


class PlantNode(CheckedParameters):
    """See the module docstring."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        model = declare_specs(self, (MODEL_SPEC,), complete=False)['model']
        specs = {s.name: s for s in NODE_SPECS + plant_specs(model)}
        self._specs = specs
        self.params = declare_specs(self, specs.values())
        self.plant = build_plant(self.params)
        self.joints = self.plant.joint_names
        self.n = self.plant.n_joints
        self.period = positive_float('sample_period', self.params['sample_period'])
        self.period_ns = int(round(self.period * 1e9))
        self.mode = check_choice('mode', self.params['mode'], MODES)
        self.command_type = check_choice('command_type', self.params['command_type'],
                                         COMMAND_TYPES)
        duration = float(self.params['duration'])
        self.total_steps = int(round(duration / self.period)) if duration > 0 else 0
        self.finished: Future | None = Future() if self.total_steps else None

        self.step_index = 0
        self.effort = self.plant.measure().effort.copy()   # in effect now (holding)
        self.reported_effort = self.effort.copy()
        self.braked = True
        self.pending_runtime: dict[str, Any] = {}
        self.rejected: dict[str, int] = {}
        self.stale_commands = 0
        self.republished = 0
        self.answered_in_time = 0
        self.states_sent = 0
        self.watchdog_active = False
        self.watchdog_trips = 0
        self._answered = True
        self._stopping = False
        self._started = False
        self._sent_at = 0.0
        self._backoff = 0.0
        self._last_command_wall: float | None = None
        self._segments: list[tuple[float, np.ndarray]] = []
        # realtime timing, for /diagnostics and the final log line: how late each tick woke
        # against its wall-clock deadline, and how long each state took to be answered
        self._tick_late = LatencyHistogram()
        self._answer = LatencyHistogram()
        self._sent_wall: dict[int, float] = {}
        self._period_start = time.perf_counter()
        self._index = {name: i for i, name in enumerate(self.joints)}

        reliable = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                              reliability=ReliabilityPolicy.RELIABLE)
        # Depth 1: only the newest command matters (zero-order hold), never a backlog.
        best_effort = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                                 reliability=ReliabilityPolicy.BEST_EFFORT)
        # joint_states reliable like joint_state_broadcaster (matches both kinds of
        # subscriber); commands taken best effort, which matches both kinds of publisher.
        # A deep history on the per-period publishers: a reliable reader that stalls (a bag
        # recorder on a busy host) is re-sent what it missed instead of losing it once ten
        # newer samples have replaced it; KEEP_LAST never blocks the loop.
        stream = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                            reliability=ReliabilityPolicy.RELIABLE)
        self._state_pub = self.create_publisher(JointState, 'joint_states', stream)
        self._clock_pub = (self.create_publisher(Clock, '/clock', stream)
                           if self.params['publish_clock'] else None)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', reliable)
        command_msg = JointState if self.command_type == 'joint_state' else Float64MultiArray
        # The input thread and the executor's callbacks share the model: one lock.
        self._lock = threading.RLock()
        self._input = DedicatedSubscription(self, command_msg, 'effort_commands',
                                            self._on_command, best_effort,
                                            int(self.params['thread_priority']))
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_timer(1.0, self._publish_diagnostics)
        self._msg = JointState(name=list(self.joints))
        self._clock_thread: threading.Thread | None = None
        if self.mode == 'lockstep':
            self.create_timer(0.005, self._lockstep_watch)
        else:
            # A thread on the monotonic clock, not an executor timer: the executor's
            # overhead per wake-up is a good part of a millisecond.
            self._clock_thread = threading.Thread(target=self._realtime_loop,
                                                  name='realtime clock', daemon=True)
            self._clock_thread.start()
        self._cpu_latency = apply_process_settings(self.params, self.get_logger())
        self.get_logger().info(
            f'model {model} ({", ".join(self.joints)}), {self.mode}, L = '
            f'{self.period * 1e3:g} ms, duration {duration:g} s')

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        with self._lock:
            return self._check_parameters(parameters)

    def _check_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        try:
            check_types(self._specs, parameters)
            changes = parameters_to_dict(parameters)
            runtime = {k: v for k, v in changes.items() if k not in
                       {s.name for s in NODE_SPECS}}
            if runtime:
                # Check on a copy: a rejected change must leave the running model untouched.
                copy.deepcopy(self.plant).set_runtime_params({**self.pending_runtime,
                                                              **runtime})
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self.params.update(changes)
        self.pending_runtime.update(runtime)
        return SetParametersResult(successful=True)

    def _apply_runtime(self) -> None:
        changes, self.pending_runtime = self.pending_runtime, {}
        self.plant.set_runtime_params(changes)
        self.get_logger().info(f'run-time parameters applied at t = {self.sim_time:.6g} s: '
                               + ', '.join(f'{k} = {v!r}' for k, v in changes.items()))

    # ------------------------------------------------------------------ commands
    @property
    def sim_time(self) -> float:
        return self.step_index * self.period

    def _reject(self, kind: str) -> None:
        self.rejected[kind] = self.rejected.get(kind, 0) + 1
        self.get_logger().warning(f'effort command rejected ({kind})',
                                  throttle_duration_sec=1.0)

    def _parse(self, msg: Any) -> np.ndarray | None:
        """The command in joint order, or None (counted) if it must not be applied."""
        if self.command_type == 'joint_state':
            names, values = msg.name, msg.effort
            if len(names) != len(values):
                self._reject('length_mismatch')
                return None
            if len(set(names)) != len(names):
                self._reject('duplicate_names')
                return None
            if any(name not in self._index for name in names):
                self._reject('unknown_joint')
                return None
            if len(names) != self.n:
                self._reject('missing_joint')
                return None
            effort = np.empty(self.n)
            effort[[self._index[name] for name in names]] = values
        else:
            if len(msg.data) != self.n:
                self._reject('length_mismatch')
                return None
            effort = np.asarray(msg.data, dtype=float)
        if not math.isfinite(float(effort.sum())):
            self._reject('non_finite')
            return None
        return effort

    def close(self) -> None:
        """Stop the input and clock threads, withdraw the CPU latency request (before
        destroy_node)."""
        self._stopping = True
        self._input.close()
        if self._clock_thread is not None:
            self._clock_thread.join(2.0)
        self._cpu_latency.close()
        if self.context.ok():
            # A reliable reader (a bag recorder) must get the last states and whatever it
            # is still missing: destroying the writer now would drop the unacknowledged.
            for publisher in (self._state_pub, self._clock_pub):
                if publisher is not None:
                    publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))

    def _on_command(self, msg: Any) -> None:
        with self._lock:
            self._command(msg)

    def _command(self, msg: Any) -> None:
        effort = self._parse(msg)
        if effort is None:
            return
        now = time.perf_counter()
        if self.mode == 'realtime':
            if not self.braked and self.command_type == 'joint_state':
                stamp_ns = self._stamp_ns(msg)
                if stamp_ns == self._state_ns():
                    self.answered_in_time += 1
                sent = self._sent_wall.get(stamp_ns)
                if sent is not None:
                    self._answer.add(now - sent)
            if self.braked:
                self.braked = False
                self._period_start = now
                self.get_logger().info('first command: brake released')
                self.effort = effort
            else:
                self._segments.append((now - self._period_start, effort))
            if self.watchdog_active:
                self.watchdog_active = False
                self.get_logger().info('commands resumed')
            self._last_command_wall = now
            return
        # lockstep: only the answer to the state just sent moves the plant
        if self._answered or (self.command_type == 'joint_state'
                              and self._stamp_ns(msg) != self._state_ns()):
            self.stale_commands += 1
            return
        self._answered = True
        self.answered_in_time += 1
        self._advance(effort, self.period)
        if self.total_steps and self.step_index >= self.total_steps:
            self._finish()
            return
        self._publish_state()

    @staticmethod
    def _stamp_ns(msg: JointState) -> int:
        return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)

    def _state_ns(self) -> int:
        return self.step_index * self.period_ns

    def _advance(self, effort: np.ndarray, duration: float) -> None:
        if self.pending_runtime:
            self._apply_runtime()
        self.plant.step(effort, duration)
        self.effort = effort
        self.reported_effort = self.plant.measure().effort
        self.step_index += 1

    def _ready(self) -> bool:
        """``wait_for_subscribers`` joint_states subscribers and a command publisher, both
        matched (commands sent before the match would be lost, and the controller would
        integrate its error against a braked arm)."""
        wanted = int(self.params['wait_for_subscribers'])
        return self._state_pub.get_subscription_count() >= wanted and (
            wanted == 0 or self._input.subscription.get_publisher_count() > 0)

    # ------------------------------------------------------------------ lockstep
    def _lockstep_watch(self) -> None:
        with self._lock:
            self._lockstep_check()

    def _lockstep_check(self) -> None:
        now = time.perf_counter()
        if not self._started:
            if self._ready():
                self._started = True
                self.get_logger().info('lockstep: starting')
                self._publish_state()
            return
        if not self._answered and now - self._sent_at > self._backoff:
            self.republished += 1
            self._publish_state(resend=True)

    # ------------------------------------------------------------------ realtime
    def _realtime_loop(self) -> None:
        """Step every ``sample_period`` of wall time (a late period is not made up: the
        simulated time then lags, but never jumps). Starts once :meth:`_ready`."""
        set_thread_priority(int(self.params['thread_priority']), self.get_logger())
        while not self._stopping and self.context.ok() and not self._ready():
            time.sleep(0.005)
        self.get_logger().info('realtime: starting')
        deadline = time.perf_counter()
        while not self._stopping and self.context.ok():
            deadline += self.period
            delay = deadline - time.perf_counter()
            if delay > 0.0:
                time.sleep(delay)
                self._tick_late.add(time.perf_counter() - deadline)
            else:
                self._tick_late.add(-delay)
                deadline = time.perf_counter()
            with self._lock:
                if self.finished is not None and self.finished.done():
                    return
                self._realtime_tick()

    def _realtime_tick(self) -> None:
        now = time.perf_counter()
        if not self.braked:
            watchdog = float(self.params['command_timeout'])
            if self._last_command_wall is not None and now - self._last_command_wall > watchdog:
                if not self.watchdog_active:
                    self.watchdog_active = True
                    self.watchdog_trips += 1
                    self.get_logger().error(f'no command for {watchdog:g} s: applying zero '
                                            'effort')
                    self._publish_diagnostics()
                self.effort = np.zeros(self.n)
                self._segments.clear()
            # Piecewise zero-order hold: each command from its arrival within the period.
            elapsed, mean = 0.0, np.zeros(self.n)
            for offset, effort in self._segments:
                offset = min(max(offset, elapsed), self.period)
                if offset > elapsed:
                    self.plant.step(self.effort, offset - elapsed)
                    mean += self.effort * (offset - elapsed)
                    elapsed = offset
                self.effort = effort
            self._segments.clear()
            if self.pending_runtime:
                self._apply_runtime()
            if self.period > elapsed:
                self.plant.step(self.effort, self.period - elapsed)
                mean += self.effort * (self.period - elapsed)
            self.reported_effort = mean / self.period
        self.step_index += 1
        self._period_start = now
        if self.total_steps and self.step_index >= self.total_steps:
            self._finish()
            return
        self._publish_state()

    # ------------------------------------------------------------------ output
    def _publish_state(self, resend: bool = False) -> None:
        measurement = self.plant.measure()
        msg = self._msg
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(self._state_ns(), 1_000_000_000)
        msg.position = measurement.position.tolist()
        msg.velocity = [] if measurement.velocity is None else measurement.velocity.tolist()
        msg.effort = self.reported_effort.tolist()
        self._state_pub.publish(msg)
        if self._clock_pub is not None and not resend:
            self._clock_pub.publish(Clock(clock=msg.header.stamp))
        self._sent_at = time.perf_counter()
        if self.mode == 'realtime':
            # the last few states: an answer to one of them is timed against its send
            self._sent_wall[self._state_ns()] = self._sent_at
            self._sent_wall.pop(self._state_ns() - 8 * self.period_ns, None)
        if resend:
            self._backoff = min(MAX_BACKOFF_S, 2.0 * self._backoff)
        else:
            self._backoff = float(self.params['lockstep_timeout'])
            if self.mode == 'lockstep' or not self.braked:   # realtime: from the 1st command
                self.states_sent += 1
        self._answered = False

    def _finish(self) -> None:
        measurement = self.plant.measure()
        fraction = self.answered_in_time / max(self.states_sent, 1)
        self.get_logger().info(
            f'done: {self.step_index} periods ({self.sim_time:.6g} s), answered '
            f'{self.answered_in_time}/{self.states_sent} ({100.0 * fraction:.2f} %), '
            f'republished {self.republished}, final position '
            f'{[float(v) for v in measurement.position]!r}'
            + ''.join(f', {k} {v}' for k, v in self.timing_values().items()))
        self._publish_diagnostics()
        if self.finished is not None and not self.finished.done():
            self.finished.set_result(True)

    def timing_values(self) -> dict[str, str]:
        """realtime: p50/p99/max (µs) of tick lateness and state-to-answer round trip."""
        return {**self._tick_late.summary_us('tick_late'), **self._answer.summary_us('answer')}

    def diagnostics_values(self) -> dict[str, str]:
        values = {'model': self.plant.model, 'mode': self.mode, 'sim_time': f'{self.sim_time:.9g}',
                  'periods': str(self.step_index), 'states_sent': str(self.states_sent),
                  'answered_in_time': str(self.answered_in_time),
                  'republished': str(self.republished), 'stale_commands': str(self.stale_commands),
                  'braked': str(self.braked), 'watchdog_active': str(self.watchdog_active),
                  'watchdog_trips': str(self.watchdog_trips),
                  'rejected_commands': str(sum(self.rejected.values())),
                  'applied_effort': ', '.join(f'{v:.6g}' for v in self.reported_effort)}
        values.update({f'rejected.{k}': str(v) for k, v in sorted(self.rejected.items())})
        values.update(self.timing_values())
        return values

    def _publish_diagnostics(self) -> None:
        """Read the state under the lock; build and publish the message outside it, so the
        1 Hz report holds the real-time tick and the command input for microseconds only."""
        with self._lock:
            if self.watchdog_active:
                level, message = DiagnosticStatus.ERROR, 'command timeout: zero effort'
            elif self.rejected:
                level, message = DiagnosticStatus.WARN, 'commands rejected'
            else:
                level, message = DiagnosticStatus.OK, 'braked' if self.braked else 'running'
            values = self.diagnostics_values()
        status = DiagnosticStatus(level=level, name=f'{self.get_name()}: plant',
                                  message=message, hardware_id=self.plant.model,
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = self.get_clock().now().to_msg()
        self._diag_pub.publish(array)


def main(args: Sequence[str] | None = None) -> int:
    return run_node(PlantNode, NODE_NAME, args)


if __name__ == '__main__':
    sys.exit(main())
