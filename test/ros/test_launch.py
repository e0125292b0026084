"""The launch files (launch/*.launch.py) run as ``ros2 launch`` runs them: a
``launch.LaunchService`` in a process of its own (support/run_launch.py), checked from this
process by an independent node, stopped with SIGINT as Ctrl-C stops ``ros2 launch``.

- tdc_loop.launch.py: plant and controller in a namespace, joint states and commands flowing
  under the namespaced names, the loop recorded to a bag that is complete after the stop;
- tdc_controller.launch.py: the controller alone, its topics remapped, configured and
  activated by the launch (ChangeState events), answering the states of a fake drive on the
  remapped topics; with autostart:=false left unconfigured until told;
- every stop: the launch process exits, every process it started ended on the SIGINT the
  launch passed on (no escalation to SIGTERM/SIGKILL), nothing of its session left running.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import pytest
import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from support import vendor
from support.ros import REPO, Lifecycle, joint_state, stamp_ns

from tdc_control.bag.reader import BagReader
from tdc_control.ros.processes import spin_until

vendor.require('launch.launch_service', 'launch_ros')

pytestmark = pytest.mark.ros

LAUNCH_DIR = REPO / 'launch'
RUNNER = REPO / 'test' / 'support' / 'run_launch.py'
UP_S = 60.0          # start-up of a launch and its node processes on a loaded 2-core host
STOP_S = 30.0        # the launch's own SIGINT -> SIGTERM escalation comes after 5 s per process
BASE_NS = 1_000 * 1_000_000_000
PERIOD_NS = 1_000_000


def session_processes(session: int) -> list[str]:
    """``pid cmdline`` of every live process of ``session`` (from /proc)."""
    found = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / 'stat').read_text()
            cmdline = (entry / 'cmdline').read_bytes().replace(b'\0', b' ').decode()
        except OSError:
            continue                            # ended meanwhile
        fields = stat.rsplit(')', 1)[1].split()
        if int(fields[3]) == session and fields[0] != 'Z':
            found.append(f'{entry.name} {cmdline.strip()}')
    return found


class LaunchProcess:
    """``ros2 launch FILE ARGS``: the launch service in a new session (so that everything it
    starts can be found, and killed in ``finally``)."""

    def __init__(self, launch_file: str, arguments: Sequence[str], env: Mapping[str, str],
                 log: Path) -> None:
        self.log_path = log
        with open(log, 'wb') as out:
            self.proc = subprocess.Popen(
                [sys.executable, str(RUNNER), str(LAUNCH_DIR / launch_file), *arguments],
                env={**env, 'PYTHONUNBUFFERED': '1'}, stdout=out, stderr=subprocess.STDOUT,
                start_new_session=True)

    def log(self) -> str:
        return self.log_path.read_text(errors='replace')

    def interrupt(self) -> int:
        """SIGINT to the launch process (as Ctrl-C); its exit code."""
        self.proc.send_signal(signal.SIGINT)
        try:
            return self.proc.wait(STOP_S)
        except subprocess.TimeoutExpired:
            self.proc.send_signal(signal.SIGUSR1)      # run_launch.py: its threads' stacks
            time.sleep(1.0)
            raise AssertionError(f'launch still running {STOP_S:g} s after SIGINT:\n'
                                 + self.log()) from None

    def leftovers(self) -> list[str]:
        return session_processes(self.proc.pid)

    def kill_all(self) -> None:
        try:
            os.killpg(self.proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        self.proc.wait(10.0)


@pytest.fixture
def launched(ros_env: dict[str, str], tmp_path: Path
             ) -> Iterator[Callable[..., LaunchProcess]]:
    started: list[LaunchProcess] = []

    def start(launch_file: str, *arguments: str) -> LaunchProcess:
        process = LaunchProcess(launch_file, arguments, ros_env, tmp_path / 'launch.log')
        started.append(process)
        return process

    try:
        yield start
    finally:
        for process in started:
            process.kill_all()


class Checker:
    """An independent node on the test's domain: counts what the graph carries."""

    def __init__(self, env: Mapping[str, str]) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=int(env['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node('launch_checker', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.received: dict[str, list[Any]] = {}

    def listen(self, topic: str, msg_type: Any) -> list[Any]:
        messages: list[Any] = []
        self.received[topic] = messages
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT)
        self.node.create_subscription(msg_type, topic, messages.append, qos)
        return messages

    def spin_until(self, done: Callable[[], bool], timeout: float) -> bool:
        return spin_until(self.executor, done, timeout, step_s=0.005)

    def nodes(self) -> set[str]:
        return {f'{ns.rstrip("/")}/{name}'
                for name, ns in self.node.get_node_names_and_namespaces()}

    def topics(self) -> set[str]:
        return {name for name, _ in self.node.get_topic_names_and_types()}

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def assert_clean_stop(launch: LaunchProcess, processes: int) -> None:
    """SIGINT: the launch exits, each of its ``processes`` ended on that SIGINT, nothing of
    the launch's session is left."""
    code = launch.interrupt()
    log = launch.log()
    assert code == 0, log
    deadline = time.monotonic() + 10.0         # the kernel reaps after the launch's wait
    while launch.leftovers() and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not launch.leftovers(), (launch.leftovers(), log)
    # launch escalates to SIGTERM, then SIGKILL, for a process that ignores SIGINT
    assert "sending signal 'SIGTERM'" not in log and "'SIGKILL'" not in log, log
    finished = log.count('process has finished cleanly')
    assert finished == processes, log


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_loop_launch_runs_the_namespaced_loop_and_records_a_complete_bag(
        ros_env: dict[str, str], tmp_path: Path, launched: Callable[..., LaunchProcess],
        mode: str) -> None:
    bag = tmp_path / 'bag'
    checker = Checker(ros_env)
    try:
        commands = checker.listen('/tdc_test/effort_commands', JointState)
        # the law's layout (~/controller_state is control_msgs' type where it is installed)
        controller_state = checker.listen('/tdc_test/tdc_controller/law_state',
                                          Float64MultiArray)
        launch = launched('tdc_loop.launch.py', 'namespace:=tdc_test', f'mode:={mode}',
                          f'record:={bag}')
        # The plant's first state waits for two joint_states subscribers, meant to be the
        # controller and the recorder: this checker, a third, subscribes only after the
        # recorder did, or it could take the recorder's place and the bag miss the start.
        assert checker.spin_until(
            lambda: 'recording /tdc_test/joint_states ' in launch.log(), UP_S), launch.log()
        states = checker.listen('/tdc_test/joint_states', JointState)
        # (twice what the bag must hold: the recorder may be behind this checker at the stop)
        flowing = checker.spin_until(
            lambda: len(states) >= 400 and len(commands) >= 400 and len(controller_state) > 0,
            UP_S)
        assert flowing, (len(states), len(commands), len(controller_state), launch.log())
        assert {'/tdc_test/tdc_controller', '/tdc_test/tdc_plant_sim'} <= checker.nodes()
        assert '/joint_states' not in checker.topics(), checker.topics()   # all namespaced
        assert all(list(msg.name) == ['joint1'] for msg in commands)
        # the commands answer the states (by stamp): waited for, since this checker takes
        # the two topics in whatever order its executor finds them ready

        def answering() -> bool:
            state_stamps = {stamp_ns(msg) for msg in states}
            return any(stamp_ns(msg) in state_stamps for msg in commands)
        assert checker.spin_until(answering, UP_S), (
            len(states), len(commands), [stamp_ns(m) for m in (states[0], states[-1])],
            [stamp_ns(m) for m in (commands[0], commands[-1])], launch.log())
        assert_clean_stop(launch, processes=3)
    finally:
        checker.close()
    # complete: metadata.yaml written at the stop and every message readable (CRCs, counts)
    counts = BagReader(bag).verify()
    assert counts.get('/tdc_test/joint_states', 0) >= 200, counts
    assert counts.get('/tdc_test/effort_commands', 0) >= 200, counts
    assert counts.get('/tdc_test/tdc_controller/law_state', 0) > 0, counts
    assert counts.get('/tdc_test/tdc_controller/controller_state', 0) > 0, counts


def drive(checker: Checker, states_topic: str, commands: list[JointState], count: int,
          timeout: float) -> list[int]:
    """Publish ``count`` joint states one period apart, each after the command answering
    the one before (or a timeout); the stamps sent."""
    qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE)
    publisher = checker.node.create_publisher(JointState, states_topic, qos)
    assert checker.spin_until(lambda: publisher.get_subscription_count() > 0, timeout)
    sent = []
    for k in range(count):
        stamp = BASE_NS + k * PERIOD_NS
        before = len(commands)
        publisher.publish(joint_state(['joint1'], [0.0], [0.0], [0.0], stamp))
        sent.append(stamp)
        checker.spin_until(lambda: len(commands) > before, 2.0)
    return sent


@pytest.mark.parametrize('autostart', [True, False], ids=['autostart', 'unconfigured'])
def test_controller_launch_remaps_topics_and_manages_the_lifecycle(
        ros_env: dict[str, str], launched: Callable[..., LaunchProcess], autostart: bool
) -> None:
    checker = Checker(ros_env)
    try:
        commands = checker.listen('/hw/effort_commands', JointState)
        launch = launched('tdc_controller.launch.py', 'namespace:=/robot',
                          'joint_states:=/hw/joint_states', 'commands:=/hw/effort_commands',
                          f'autostart:={str(autostart).lower()}')
        lifecycle = Lifecycle(checker, '/robot/tdc_controller')     # type: ignore[arg-type]
        if autostart:
            deadline = time.monotonic() + UP_S
            while lifecycle.state(UP_S) != 'active':
                assert time.monotonic() < deadline, launch.log()
                checker.spin_until(lambda: False, 0.2)
        else:
            assert lifecycle.state(UP_S) == 'unconfigured', launch.log()
            # the launch has done all it does: still unconfigured, nothing commanded
            checker.spin_until(lambda: False, 2.0)
            assert lifecycle.state() == 'unconfigured', launch.log()
            # unconfigured: not reading the drive's states (created at configure), silent
            assert checker.node.count_subscribers('/hw/joint_states') == 0 and not commands
            assert lifecycle.change('configure') and lifecycle.change('activate')
        assert '/robot/tdc_controller' in checker.nodes()
        assert '/robot/tdc_controller/controller_state' in checker.topics()
        sent = drive(checker, '/hw/joint_states', commands, 20, UP_S)
        checker.spin_until(lambda: len(commands) >= 10, 5.0)
        assert len(commands) >= 10, (len(commands), launch.log())
        assert {stamp_ns(msg) for msg in commands} <= set(sent)
        assert all(list(msg.name) == ['joint1'] for msg in commands)
        assert_clean_stop(launch, processes=1)
    finally:
        checker.close()
