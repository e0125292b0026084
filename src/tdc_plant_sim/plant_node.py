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
  With no command for ``command_timeout`` the drive's watchdog acts and says so:
  ``on_command_timeout`` ``brake`` (default: stopped and held where it is), ``hold`` (the
  holding effort there) or ``zero``. The plant times itself: how late each tick woke, and
  how long each state took to be answered (p50/p99/max in µs, in ``/diagnostics`` and the
  final log line).

Where a command does not take effect at its sample (``realtime``, or ``lockstep`` with a
``latency``), the plant says when it did: ``~/applied_commands`` (sensor_msgs/TimeReference,
after each state, one per command that took effect in the period the state closes):
``header.stamp`` = the simulated time it took effect, ``time_ref`` = the command's stamp (the
state it answers), ``source`` = ``effort_commands``. A bag that records it replays the run
offline with its exact latencies (``tdc sim --latency bag-sequence:BAG``).

``interface: ros2_control``: the node is a stock ros2_control chain instead
(:mod:`tdc_plant_sim.ros2_control_chain`): /joint_states as joint_state_broadcaster sends it
(its joint order, NaN for the interfaces a joint lacks, SystemDefaults QoS) and
Float64MultiArray on ``/<ros2_control.controller>/commands`` as JointGroupEffortController
takes it (latest wins, written at the next update: one period of delay; in lockstep exactly
``tdc sim --latency ros2_control``). Those commands carry no stamp: in lockstep the first
command after a state answers it, so ``lockstep_timeout`` must exceed the slowest answer
(a state re-sent while its answer is on the way gets a second answer, taken for the next).

Both stop after ``duration`` seconds of simulated time (0: run forever). Payload parameters
(``Plant.RUNTIME_PARAMS``: ``added_mass``, ``mass``, …) change at run time through the
parameter services, applied before the next step. Bad commands (non-finite, wrong length,
unknown or missing names, bytes that are not a well-formed message) are rejected and
counted; a non-finite input is never integrated. The tick path is raw CDR
(:mod:`tdc_control.ros.raw_cdr`): commands are decoded from the serialized bytes, states written
into one preallocated message, ``/clock`` packed directly.

Test only: ``faults.drop``, ``faults.delay``, ``faults.duplicate``, ``faults.reorder``
(probabilities, seconds; seeded by ``faults.seed``; all off by default, changeable at run
time) lose, delay, duplicate and reorder the published joint_states
(:class:`~tdc_plant_sim.drivers.StateFaults`). Never set them on hardware-facing setups.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

from rcl_interfaces.msg import SetParametersResult
from rclpy.duration import Duration
from rclpy.parameter import Parameter
from rclpy.task import Future
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from tdc_control import interface
from tdc_control.loop.health import Health
from tdc_control.params import check_choice, period_count, positive_float
from tdc_control.ros import qos
from tdc_control.ros.events import NodeEventLog
from tdc_control.ros.input import DedicatedSubscription
from tdc_control.ros.params import (
    CheckedParameters,
    check_types,
    declare_specs,
    parameters_to_dict,
    run_node,
)
from tdc_control.ros.raw_cdr.decode import EffortCommandDecoder
from tdc_control.ros.realtime import apply_process_settings, freeze_heap, set_thread_priority
from tdc_plant_sim import build_plant, plant_specs
from tdc_plant_sim.driver_setup import build_driver
from tdc_plant_sim.drivers import (
    FAULT_SPECS,
    ON_COMMAND_TIMEOUT,
    Action,
    LockstepDriver,
    RealtimeDriver,
)
from tdc_plant_sim.node_specs import PLANT_MODES, PLANT_NODE_SPECS
from tdc_plant_sim.plant_outputs import PlantOutputs
from tdc_plant_sim.registry import MODEL_SPEC
from tdc_plant_sim.ros2_control_chain import (
    ROS2_CONTROL_SPECS,
    BroadcasterLayout,
    ForwardCommandDriver,
)

NODE_NAME = interface.PLANT_NODE
MODES = PLANT_MODES
COMMAND_TYPES = interface.COMMAND_TYPES
# the node's own, and the test-only fault injection of the drivers
NODE_SPECS = PLANT_NODE_SPECS + FAULT_SPECS + ROS2_CONTROL_SPECS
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
        self.plant.expect_steps(None)  # any compiling before the first state, not during
        self.joints = self.plant.joint_names
        self.n = self.plant.n_joints
        self.period = positive_float('sample_period', self.params['sample_period'])
        mode = check_choice('mode', self.params['mode'], MODES)
        self.command_type = check_choice('command_type', self.params['command_type'],
                                         COMMAND_TYPES)
        # a stock ros2_control chain (tdc_plant_sim.ros2_control_chain), or None
        self.chain = (BroadcasterLayout(self.joints, self.params)
                      if self.params['interface'] == 'ros2_control' else None)
        if self.chain is not None:
            self.command_type = interface.FLOAT64_MULTI_ARRAY_COMMAND
        duration = float(self.params['duration'])
        # duration 0: run until shut down; else a whole number of periods, at least one
        total_steps = period_count(duration, self.period) if duration > 0 else 0
        self.finished: Future | None = Future() if total_steps else None
        self.driver = build_driver(self.plant, self.params, mode, self.chain, self.period,
                                   total_steps, NodeEventLog(self.get_logger()))
        self.rejected: dict[str, int] = {}
        self._stopping = False

        # ~/applied_commands where a command does not take effect at its sample
        self._out = PlantOutputs(
            self, self.joints, self.chain, bool(self.params['publish_clock']),
            mode == 'realtime' or getattr(self.driver, 'delay', None) is not None)
        # commands taken best effort, which matches both kinds of publisher, depth 1
        # (zero-order hold: the newest).
        joint_state_commands = self.command_type == interface.JOINT_STATE_COMMAND
        # The input thread and the executor's callbacks share the driver: one lock.
        self._lock = threading.Lock()
        # The tick path in raw CDR (tdc_control.ros.raw_cdr): commands taken as bytes and
        # decoded straight into the joint order, states written into one preallocated
        # message; no message object is built per tick.
        # (serialize_message's slack accepted too, as in the controller)
        self._decoder = EffortCommandDecoder(self.joints, self.command_type,
                                             from_serialize_message=True)
        command_topic = (interface.EFFORT_COMMANDS if self.chain is None
                         else f'/{self.params["ros2_control.controller"]}/commands')
        self._input = DedicatedSubscription(
            self, JointState if joint_state_commands else Float64MultiArray,
            command_topic, self._on_command, qos.SENSOR if self.chain is None else qos.RELIABLE,
            int(self.params['thread_priority']), raw=True)
        if self.chain is not None:
            self.get_logger().info(
                f'ros2_control chain: joint_state_broadcaster ({", ".join(self.chain.names)}; '
                f'velocity {self.chain.has_velocity.tolist()}, effort '
                f'{self.chain.has_effort.tolist()}), effort controller on {command_topic}: '
                'each command applied at the next update')
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.create_timer(1.0, self._report)
        self._clock_thread: threading.Thread | None = None
        if isinstance(self.driver, RealtimeDriver):
            # A thread on the monotonic clock, not an executor timer: the executor's
            # overhead per wake-up is a good part of a millisecond.
            self._clock_thread = threading.Thread(target=self._realtime_loop,
                                                  args=(self.driver,), name='realtime clock',
                                                  daemon=True)
            self._clock_thread.start()
        else:
            assert isinstance(self.driver, LockstepDriver)
            lockstep = self.driver
            self.create_timer(0.005, lambda: self._lockstep_watch(lockstep))
        self._cpu_latency = apply_process_settings(self.params, self.get_logger())
        self.get_logger().info(
            f'model {model} ({", ".join(self.joints)}), {mode}, L = '
            f'{self.period * 1e3:g} ms, duration {duration:g} s')
        for note in getattr(self.plant, 'notes', ()):     # how a model file was loaded
            self.get_logger().info(f'model: {note}')

    # ------------------------------------------------------------------ parameters
    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        node_names = {s.name for s in NODE_SPECS}
        try:
            check_types(self._specs, parameters)
            changes = parameters_to_dict(parameters)
            runtime = {k: v for k, v in changes.items() if k not in node_names}
            with self._lock:
                on_timeout = check_choice(
                    'on_command_timeout',
                    changes.get('on_command_timeout', self.params['on_command_timeout']),
                    ON_COMMAND_TIMEOUT)
                if runtime:
                    self.driver.propose_runtime(runtime)
                self.driver.faults.update(changes)
                self.params.update(changes)
                self.driver.resend_timeout_s = float(self.params['lockstep_timeout'])
                self.driver.command_timeout_s = float(self.params['command_timeout'])
                self.driver.on_command_timeout = on_timeout
        except ValueError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ commands
    def _reject(self, kind: str) -> None:
        self.rejected[kind] = self.rejected.get(kind, 0) + 1
        self.get_logger().warning(f'effort command rejected ({kind})',
                                  throttle_duration_sec=1.0)

    def _on_command(self, data: bytes) -> None:
        """One effort command (serialized): applied, or rejected with the decoder's reason
        (length_mismatch, duplicate_names, unknown_joint, missing_joint, non_finite,
        malformed, unsupported_encoding)."""
        decoded = self._decoder.decode(data)
        with self._lock:
            if isinstance(decoded, str):
                self._reject(decoded)
                return
            self._act(self.driver.command(decoded, self._decoder.stamp_ns,
                                          time.perf_counter()))

    def _ready(self) -> bool:
        """``wait_for_subscribers`` joint_states subscribers and a command publisher, both
        matched (commands sent before the match would be lost, and the controller would
        integrate its error against a braked arm)."""
        wanted = int(self.params['wait_for_subscribers'])
        return self._out.state_pub.get_subscription_count() >= wanted and (
            wanted == 0 or self._input.subscription.get_publisher_count() > 0)

    # ------------------------------------------------------------------ timing
    def _lockstep_watch(self, driver: LockstepDriver) -> None:
        with self._lock:
            self._out.release_delayed(self.driver)
            self._act(driver.watch(time.perf_counter(), driver.started or self._ready()))

    def _realtime_loop(self, driver: RealtimeDriver) -> None:
        """Step every ``sample_period`` of wall time (a late period is not made up: the
        simulated time then lags, but never jumps). Starts once :meth:`_ready`."""
        set_thread_priority(int(self.params['thread_priority']), self.get_logger())
        while not self._stopping and self.context.ok() and not self._ready():
            time.sleep(0.005)
        freeze_heap()              # start-up done: no full collection walks it again
        self.get_logger().info('realtime: starting')
        deadline = time.perf_counter()
        while not self._stopping and self.context.ok():
            deadline += self.period
            delay = deadline - time.perf_counter()
            if delay > 0.0:
                time.sleep(delay)
                driver.tick_late.add(time.perf_counter() - deadline)
            else:
                driver.tick_late.add(-delay)
                deadline = time.perf_counter()
            with self._lock:
                if self.finished is not None and self.finished.done():
                    return
                self._out.release_delayed(self.driver)
                self._act(driver.tick(time.perf_counter()))
                if isinstance(driver, ForwardCommandDriver):
                    driver.advance()        # the coming period, after the state is out

    # ------------------------------------------------------------------ output
    def _act(self, action: Action) -> None:
        """Do what the driver asked (under the lock)."""
        if action.report:
            self._publish_diagnostics()
        if action.finish:
            self._finish()
        elif action.publish or action.resend:
            self._out.state(self.plant, self.driver, resend=action.resend)

    def _finish(self) -> None:
        driver = self.driver
        fraction = driver.answered_in_time / max(driver.states_sent, 1)
        self.get_logger().info(
            f'done: {driver.step_index} periods ({driver.sim_time:.6g} s), answered '
            f'{driver.answered_in_time}/{driver.states_sent} ({100.0 * fraction:.2f} %), '
            f'republished {driver.republished}, final position '
            f'{[float(v) for v in self.plant.measure().position]!r}'
            + ''.join(f', {k} {v}' for k, v in driver.timing_values().items()))
        self._publish_diagnostics()
        if self.finished is not None and not self.finished.done():
            self.finished.set_result(True)

    def _report(self) -> None:
        """The 1 Hz report: taken under the lock, published outside it, so it holds the
        real-time tick and the command input for microseconds only."""
        with self._lock:
            health = self.driver.health(self.rejected)
        self._publish_health(health)

    def _publish_diagnostics(self) -> None:
        """Report now, from the tick path (a watchdog trip, the finish): the caller holds
        the lock; these are single events, not per tick."""
        self._publish_health(self.driver.health(self.rejected))

    def _publish_health(self, health: Health) -> None:
        self._out.health(health, self.plant.model)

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
            for publisher in (self._out.state_pub, self._out.clock_pub):
                if publisher is not None:
                    try:
                        publisher.wait_for_all_acked(Duration(seconds=ACK_TIMEOUT_S))
                    except RuntimeError:    # RCLError: a SIGINT shut the context down since
                        break               # (rclpy's signal thread): nothing left to wait on


def main(args: Sequence[str] | None = None) -> int:
    return run_node(PlantNode, NODE_NAME, args)


if __name__ == '__main__':
    sys.exit(main())
