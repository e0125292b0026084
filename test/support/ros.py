"""Shared pieces of the DDS tests (no tests here): processes, a client node, a domain.

Every process is started with the test's environment (private ROS_DOMAIN_ID, localhost
discovery) and killed in ``finally``; every wait has a timeout.
"""

from __future__ import annotations

import signal
import subprocess
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import rclpy
from diagnostic_msgs.msg import DiagnosticArray
from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import SetParameters
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from support.ros_env import isolated_ros_env
from tdc_control.loop.state_layout import unpack
from tdc_control.ros.input import DedicatedSubscription
from tdc_control.ros.processes import executable, ros_args, spin_until

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / 'config'


@pytest.fixture(scope='module')
def module_ros_env() -> Iterator[dict[str, str]]:
    """Like conftest's ``ros_env`` (same lock files) but shared by a module's tests, so
    they can share process start-ups."""
    with isolated_ros_env() as env:
        yield env


class Processes:
    """Node processes of one test; :meth:`kill_all` in ``finally``."""

    def __init__(self, env: Mapping[str, str], log_dir: Path) -> None:
        self.env = dict(env)
        self.log_dir = log_dir
        self.procs: dict[str, subprocess.Popen[bytes]] = {}

    def start(self, name: str, program: str, files: Sequence[Path | str] = (),
              params: Mapping[str, Any] | None = None,
              command: Sequence[str] | None = None) -> subprocess.Popen[bytes]:
        log = open(self.log_dir / f'{name}.log', 'ab')
        argv = list(command) if command is not None else [executable(program)]
        proc = subprocess.Popen(argv + ros_args(files, params or {}), env=self.env,
                                stdout=log, stderr=subprocess.STDOUT)
        log.close()
        self.procs[name] = proc
        return proc

    def log(self, name: str) -> str:
        return (self.log_dir / f'{name}.log').read_text(errors='replace')

    def kill(self, name: str, sig: int = signal.SIGKILL) -> None:
        proc = self.procs[name]
        if proc.poll() is None:
            proc.send_signal(sig)
            try:
                proc.wait(10.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(5.0)

    def wait(self, name: str, timeout: float) -> int:
        return self.procs[name].wait(timeout)

    def kill_all(self) -> None:
        for name in list(self.procs):
            self.kill(name, signal.SIGINT)


class Client:
    """A node in the test process: fake plant, recorder, parameter client."""

    def __init__(self, env: Mapping[str, str], name: str = 'test_client',
                 controller: str = '/tdc_controller',
                 record: Sequence[str] = ('commands', 'states', 'joint_states')) -> None:
        self.context = Context()
        rclpy.init(context=self.context, domain_id=int(env['ROS_DOMAIN_ID']))
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.controller = controller
        deep = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100_000,
                          reliability=ReliabilityPolicy.RELIABLE)
        self.commands: list[JointState] = []
        self.states: list[dict[str, np.ndarray]] = []
        self.joint_states: list[JointState] = []
        self.diagnostics: list[tuple[float, DiagnosticArray]] = []
        # The 1 kHz topics are taken by threads of their own (as the nodes do): through the
        # executor this process alone would need most of a core and starve the loop.
        topics = {
            'commands': (JointState, 'effort_commands', self.commands.append, deep),
            # the law's state layout (~/controller_state is control_msgs' type where it is here)
            'states': (Float64MultiArray, f'{controller}/law_state', self._on_state, deep),
            'joint_states': (JointState, 'joint_states', self.joint_states.append,
                             QoSProfile(depth=100_000,
                                        reliability=ReliabilityPolicy.BEST_EFFORT))}
        self._inputs = [DedicatedSubscription(self.node, *topics[key]) for key in record]
        subs = dict(zip(record, (i.subscription for i in self._inputs)))
        self.command_sub = subs.get('commands')
        self.state_sub = subs.get('states')
        self.joint_sub = subs.get('joint_states')
        self.node.create_subscription(DiagnosticArray, '/diagnostics',
                                      lambda m: self.diagnostics.append((time.monotonic(), m)),
                                      deep)
        self.publishers: dict[str, Any] = {}
        self._set_client = self.node.create_client(SetParameters,
                                                   f'{controller}/set_parameters')

    def _on_state(self, msg: Float64MultiArray) -> None:
        self.states.append(unpack(msg.layout.dim[0].label, msg.layout.dim[1].label,
                                  msg.data)[1])

    def publisher(self, topic: str, msg_type: Any, reliable: bool = True) -> Any:
        key = f'{topic}:{reliable}'
        if key not in self.publishers:
            qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE if reliable
                             else ReliabilityPolicy.BEST_EFFORT)
            publisher = self.node.create_publisher(msg_type, topic, qos)
            # matched before the first message, or that message is lost
            own = sum(1 for sub in [*self.node.subscriptions,
                                    *(i.subscription for i in self._inputs)]
                      if sub.topic_name == publisher.topic_name)
            self.spin_until(lambda: publisher.get_subscription_count() > own, 30.0)
            self.publishers[key] = publisher
        return self.publishers[key]

    def spin_until(self, done: Callable[[], bool], timeout: float) -> bool:
        return spin_until(self.executor, done, timeout, step_s=0.005)

    def spin_for(self, seconds: float) -> None:
        self.spin_until(lambda: False, seconds)

    def set_parameters(self, values: Mapping[str, Any], timeout: float = 10.0) -> list[Any]:
        """Call ``<controller>/set_parameters``; returns the SetParametersResult list."""
        request = SetParameters.Request()
        for name, value in values.items():
            if isinstance(value, list) and not value:
                parameter = Parameter(name, Parameter.Type.DOUBLE_ARRAY, [])
            else:
                parameter = Parameter(name, value=value)
            msg: ParameterMsg = parameter.to_parameter_msg()
            request.parameters.append(msg)
        response = self.call(self._set_client, request, timeout)
        return list(response.results)

    def call(self, service: Any, request: Any, timeout: float = 10.0) -> Any:
        """:func:`call_service` through this client's executor (the request is re-sent
        when its answer is lost: only for requests that may be repeated)."""
        return call_service(self, service, request, timeout)

    def latest_diagnostic(self, name_contains: str) -> Any:
        for _, array in reversed(self.diagnostics):
            for status in array.status:
                if name_contains in status.name:
                    return status
        return None

    def close(self) -> None:
        for dedicated in self._inputs:
            dedicated.close()
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


def joint_state(names: Sequence[str], position: Sequence[float],
                velocity: Sequence[float] = (), effort: Sequence[float] = (),
                stamp_ns: int = 0) -> JointState:
    msg = JointState(name=list(names), position=[float(v) for v in position],
                     velocity=[float(v) for v in velocity], effort=[float(v) for v in effort])
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    return msg


def stamp_ns(msg: JointState) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def values(status: Any) -> dict[str, str]:
    return {kv.key: kv.value for kv in status.values}


# ---------------------------------------------------------------------- service calls
def call_service(rig: Client, client: Any, request: Any, timeout: float = 20.0,
                 resend_s: float = 2.0, settled: Callable[[], Any] | None = None) -> Any:
    """Call a service through ``client`` (an rclpy client of ``rig.node``), spinning
    ``rig``; the response.

    Fast DDS may drop a response when the client's response reader is not matched yet when
    the server answers (rmw_fastrtps waits only ~100 ms for the match), which a loaded host
    makes likely on a client's first call: with no answer within ``resend_s`` the request
    is sent again. That is safe for an idempotent request; for another one ``settled``
    (called before each re-send) says whether the first request already took effect: it
    returns the response to stand for the lost one, or None to re-send.
    """
    assert client.wait_for_service(timeout_sec=timeout), f'no service {client.srv_name}'
    deadline = time.monotonic() + timeout
    futures = [client.call_async(request)]
    while True:
        left = deadline - time.monotonic()
        assert left > 0, f'{client.srv_name}: no answer within {timeout:g} s'
        if rig.spin_until(lambda: any(f.done() for f in futures), min(resend_s, left)):
            return next(f for f in futures if f.done()).result()
        if settled is not None:
            response = settled()
            if response is not None:
                return response
        futures.append(client.call_async(request))


class Lifecycle:
    """The standard lifecycle services of a managed node (``ros2 lifecycle get/set``), with
    :func:`call_service`'s re-sends: get_state always; change_state only after get_state
    says the transition did not happen."""

    # transition label → the primary state it ends in when it succeeds
    GOALS = {'configure': 'inactive', 'activate': 'active', 'deactivate': 'inactive',
             'cleanup': 'unconfigured', 'shutdown': 'finalized'}

    def __init__(self, rig: Client, node: str = '/tdc_controller') -> None:
        self.rig = rig
        self._change = rig.node.create_client(ChangeState, f'{node}/change_state')
        self._get = rig.node.create_client(GetState, f'{node}/get_state')

    def state(self, timeout: float = 20.0) -> str:
        return str(call_service(self.rig, self._get, GetState.Request(),
                                timeout).current_state.label)

    def change(self, transition: str, timeout: float = 30.0) -> bool:
        """Trigger ``transition`` by label; whether it succeeded (ChangeState's answer)."""
        before = self.state(timeout)
        request = ChangeState.Request(transition=Transition(label=transition))

        def settled() -> Any:
            now = self.state(timeout)
            if now == before:
                return None                  # not done (or failed and undone): re-send
            return ChangeState.Response(success=now == self.GOALS[transition])

        return bool(call_service(self.rig, self._change, request, timeout,
                                 settled=settled).success)
