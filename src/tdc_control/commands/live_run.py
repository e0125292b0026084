"""Running the live system as processes: ``tdc_plant_sim`` and ``tdc_controller`` in lockstep
over DDS, on a private ROS_DOMAIN_ID, with a collector node in this process.

The pieces: :func:`executable` and :func:`ros_args` (a node's command line, as ``ros2 run``
would build it), :func:`private_domain` (a domain id of its own, claimed by a lock file),
:class:`Nodes` (the processes and their logs), :class:`Collector` (``~/controller_state`` and
``joint_states`` of the run), and :func:`run_live`, which runs a configuration for a given
simulated time and returns the collected :class:`~tdc_control.sim.simulate.SimResult`
(``tdc demo``,
the tests and the bench call it).
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tdc_control import interface
from tdc_control.params import period_count
from tdc_control.ros.processes import Nodes, executable, private_domain, ros_args, spin_until
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import SimResult

# the law's state layout, which the collector reads (~/controller_state carries it too where
# control_msgs is missing; both are recorded)
STATE_TOPIC = interface.LAW_STATE_TOPIC
DEMO_TOPICS = (interface.JOINT_STATES_TOPIC, interface.EFFORT_COMMANDS_TOPIC,
               interface.CONTROLLER_STATE_TOPIC, STATE_TOPIC, interface.CLOCK_TOPIC,
               interface.DIAGNOSTICS_TOPIC)
# recorded too where the plant publishes it (a latency in play: real time), so that the bag
# replays with the latencies the plant applied (tdc_control.latency.from_bag.bag_delays)
RECORDED_TOPICS = (*DEMO_TOPICS, interface.APPLIED_COMMANDS_TOPIC)


class Collector:
    """A node in this process that records ``~/controller_state`` and ``joint_states``."""

    def __init__(self, domain_id: int, state_topic: str = STATE_TOPIC) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('tdc_demo_collector', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100_000,
                          reliability=ReliabilityPolicy.RELIABLE)
        sensor = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100_000,
                            reliability=ReliabilityPolicy.BEST_EFFORT)
        self.states: list[Any] = []
        self.joint_states: list[Any] = []
        self.state_sub = self.node.create_subscription(
            Float64MultiArray, state_topic, self.states.append, deep)
        self.joint_sub = self.node.create_subscription(
            JointState, interface.JOINT_STATES, self.joint_states.append, sensor)

    def spin_until(self, done: Callable[[], bool], timeout: float) -> bool:
        """Spin until ``done()`` is true or ``timeout`` seconds passed; returns done()."""
        return spin_until(self.executor, done, timeout)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()

    def result(self, law: str, sample_period: float) -> SimResult:
        """The collected run as a :class:`SimResult` (ticks ordered by stamp, one per stamp)."""
        from tdc_control.loop.state_layout import unpack
        rows: dict[float, dict[str, np.ndarray]] = {}
        joints: tuple[str, ...] = ()
        for msg in self.states:
            joints, values = unpack(msg.layout.dim[0].label, msg.layout.dim[1].label, msg.data)
            rows[float(values['stamp'][0])] = values
        stamps = sorted(rows)
        velocity: dict[float, list[float]] = {}
        for msg in self.joint_states:
            stamp = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
            if len(msg.velocity):
                velocity[round(stamp, 9)] = list(msg.velocity)

        def column(name: str) -> np.ndarray:
            return np.array([rows[s][name] for s in stamps]).reshape(len(stamps), len(joints))
        n = len(joints)
        times = np.array(stamps) - (stamps[0] if stamps else 0.0)
        vel = np.array([velocity.get(round(s, 9), [np.nan] * n) for s in stamps]).reshape(-1, n)
        return SimResult(law, sample_period, joints, times, column('reference'),
                         column('position'), vel, column('effort'),
                         column('effort_unsaturated'), column('time_delay_estimate'))


@dataclass
class LiveRun:
    """A finished live run: the collected result and the processes' logs."""

    result: SimResult
    logs: dict[str, str]
    ticks_expected: int
    wall_time_s: float


def start_nodes(nodes: Nodes, controller_files: Sequence[str | Path],
                plant_files: Sequence[str | Path], controller_overrides: Mapping[str, Any],
                plant_overrides: Mapping[str, Any], env: Mapping[str, str], log_dir: Path,
                collector: Collector, timeout: float,
                prepare: Callable[[Any], None] | None = None,
                controller_remaps: Sequence[str] = ()) -> None:
    """Start the controller (its topics remapped by ``controller_remaps``, ``FROM:=TO``),
    wait until this process sees its state topic, call ``prepare(collector node)`` (e.g. to
    publish a reference stream), start the plant."""
    remaps = [arg for rule in controller_remaps for arg in ('-r', rule)]
    nodes.start('controller', [executable(interface.CONTROLLER_NODE)]
                + ros_args(controller_files, controller_overrides) + remaps, env, log_dir)
    if not collector.spin_until(lambda: collector.state_sub.get_publisher_count() > 0,
                                timeout):
        raise RuntimeError(f'tdc_controller did not come up within {timeout:g} s:\n'
                           + nodes.log_text('controller'))
    if prepare is not None:
        prepare(collector)
    nodes.start('plant', [executable(interface.PLANT_NODE)]
                + ros_args(plant_files, plant_overrides), env, log_dir)


def wait_for_log(nodes: Nodes, name: str, lines: Sequence[str], timeout: float) -> None:
    """Wait until the log of process ``name`` contains every one of ``lines``."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        text = nodes.log_text(name)
        if all(line in text for line in lines):
            return
        if nodes.processes[name].poll() is not None:
            break
        time.sleep(0.05)
    raise RuntimeError(f'{name}: no {", ".join(map(repr, lines))} within {timeout:g} s:\n'
                       + nodes.log_text(name))


def run_live(controller_file: str | Path, plant_file: str | Path, duration: float,
             env: Mapping[str, str] | None = None,
             controller_overrides: Mapping[str, Any] | None = None,
             plant_overrides: Mapping[str, Any] | None = None,
             timeout: float = 120.0, log_dir: str | Path | None = None,
             prepare: Callable[[Any], None] | None = None,
             bag: str | Path | None = None,
             controller_remaps: Sequence[str] = ()) -> LiveRun:
    """Run plant and controller in lockstep for ``duration`` s of simulated time, collect
    (and record ``RECORDED_TOPICS`` to the new bag directory ``bag``, if given);
    ``controller_remaps``: see :func:`start_nodes`."""
    controller, plant = load_configs(str(controller_file), str(plant_file))
    period = float(controller.get('sample_period', 0.001))
    ticks = period_count(duration, period)
    # The plant's first state waits for its joint_states subscribers: the controller, the
    # collector and, when recording, the recorder (so the bag starts at tick 0).
    plant_params = {'mode': 'lockstep', 'duration': duration,
                    'wait_for_subscribers': 3 if bag is not None else 2,
                    **(plant_overrides or {})}
    with private_domain(env) as environment, tempfile.TemporaryDirectory() as tmp:
        logs_at = Path(log_dir) if log_dir is not None else Path(tmp)
        logs_at.mkdir(parents=True, exist_ok=True)
        collector = Collector(int(environment['ROS_DOMAIN_ID']))
        nodes = Nodes()
        started = time.monotonic()
        def before_plant(collector_node: Any) -> None:
            if bag is not None:     # the controller's topics are recorded from the start
                wait_for_log(nodes, 'recorder', [f'recording {topic} ' for topic in
                                                 (interface.EFFORT_COMMANDS_TOPIC,
                                                  STATE_TOPIC)], 30.0)
            if prepare is not None:
                prepare(collector_node)

        try:
            if bag is not None:
                nodes.start('recorder', [executable('tdc'), 'bag', 'record', '-o', str(bag),
                                         *RECORDED_TOPICS], environment, logs_at)
            start_nodes(nodes, [controller_file], [plant_file], controller_overrides or {},
                        plant_params, environment, logs_at, collector, 30.0, before_plant,
                        controller_remaps)
            plant_process = nodes.processes['plant']
            collector.spin_until(lambda: plant_process.poll() is not None
                                 or len(collector.states) >= ticks, timeout)
            collector.spin_until(lambda: plant_process.poll() is not None, 10.0)
            collector.spin_until(lambda: len(collector.states) >= ticks, 2.0)
            wall = time.monotonic() - started
            if bag is not None:
                collector.spin_until(lambda: False, 0.5)   # the recorder's last messages
        finally:
            nodes.stop()
            logs = {name: nodes.log_text(name) for name in nodes.logs}
            collector_result = collector
            collector.close()
        if len(collector_result.states) < ticks:
            raise RuntimeError(f'live run: {len(collector_result.states)} of {ticks} ticks '
                               f'collected within {timeout:g} s\n--- plant:\n'
                               f'{logs.get("plant", "")}\n--- controller:\n'
                               f'{logs.get("controller", "")}')
        result = collector_result.result(str(controller.get('law', 'tdcim')), period)
    return LiveRun(result, logs, ticks, wall)


def compare(live: SimResult, offline: SimResult) -> float:
    """max |Δτ| between two runs over their common ticks (N·m, or V)."""
    ticks = min(len(live.time_s), len(offline.time_s))
    return float(np.max(np.abs(live.effort[:ticks] - offline.effort[:ticks])))
