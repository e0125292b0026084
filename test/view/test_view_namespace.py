"""``tdc view`` of a loop in a namespace, or with remapped topics: ``--namespace`` and
``--ros-args`` (as the nodes take them) move the view's topics with the loop's."""

from __future__ import annotations

import re
import subprocess
import threading
import time
from pathlib import Path
from typing import Any

import pytest

from tdc_control.loop.state_layout import layout_for, pack
from tdc_control.ros.processes import executable

pytestmark = pytest.mark.ros

JOINTS = ('joint1',)


class NamespacedLoop:
    """What the loop's nodes publish under ``-r __ns:=NS``: NS/joint_states,
    NS/effort_commands, NS/tdc_controller/controller_state (numbered samples, ~100 Hz)."""

    def __init__(self, domain_id: int, topics: dict[str, str]) -> None:
        import rclpy
        from rclpy.context import Context
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('namespaced_loop', context=self.context)
        self.topics = topics
        self.pubs = {role: self.node.create_publisher(
            Float64MultiArray if role == 'state' else JointState, name, 100)
            for role, name in topics.items()}
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        import numpy as np
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray, MultiArrayDimension

        from tdc_control.laws.base import LawInternals
        layout = layout_for(JOINTS)
        i = 0
        while not self.stop.is_set():
            value = np.array([i * 1e-3])
            internals = LawInternals(value, value, value, value, value, value, value)
            state = Float64MultiArray(data=pack(i * 1e-3, internals).tolist())
            state.layout.dim = [MultiArrayDimension(label=layout.field_label,
                                                    size=layout.n_fields,
                                                    stride=layout.n_fields),
                                MultiArrayDimension(label=layout.joint_label, size=1,
                                                    stride=1)]
            for role, pub in self.pubs.items():
                pub.publish(state if role == 'state' else JointState(
                    name=list(JOINTS), position=[float(i)], effort=[0.5]))
            i += 1
            time.sleep(0.01)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(5.0)
        self.node.destroy_node()
        self.context.try_shutdown()


def start_view(env: dict[str, str], log: Path, *args: str) -> tuple[subprocess.Popen[bytes],
                                                                    int]:
    with open(log, 'wb') as handle:
        process = subprocess.Popen([executable('tdc'), 'view', '--port', '0', *args], env=env,
                                   stdout=handle, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 60.0
    while time.monotonic() < deadline and process.poll() is None:
        found = re.search(r'server on ws://127\.0\.0\.1:(\d+) ', log.read_text())
        if found:
            return process, int(found.group(1))
        time.sleep(0.05)
    process.kill()
    raise AssertionError('tdc view did not serve:\n' + log.read_text())


@pytest.mark.parametrize(('args', 'topics'), [
    (['--namespace', '/robot'], {'states': '/robot/joint_states',
                                 'commands': '/robot/effort_commands',
                                 'state': '/robot/tdc_controller/law_state'}),
    (['--ros-args', '-r', '__ns:=/robot', '-r', 'joint_states:=/arm/joint_states'],
     {'states': '/arm/joint_states', 'commands': '/robot/effort_commands',
      'state': '/robot/tdc_controller/law_state'}),
], ids=['namespace', 'ros-args'])
def test_the_view_shows_a_namespaced_loop(ros_env: dict[str, str], tmp_path: Path,
                                          args: list[str], topics: dict[str, str]) -> None:
    import json

    from support.foxglove_client import FoxgloveClient
    loop = NamespacedLoop(int(ros_env['ROS_DOMAIN_ID']), topics)
    process, port = start_view(ros_env, tmp_path / 'view.log', *args)
    wanted = 20
    names = tuple(topics.values())
    client: Any = None
    try:
        loop.thread.start()
        with FoxgloveClient(f'ws://127.0.0.1:{port}') as client:
            done = client.run_until(
                lambda: all(len(client.messages.get(t, ())) >= wanted for t in names),
                60.0, names)
            assert done, ({t: len(m) for t, m in client.messages.items()},
                          (tmp_path / 'view.log').read_text())
    finally:
        loop.close()
        process.send_signal(2)
        try:
            process.wait(10.0)
        except subprocess.TimeoutExpired:
            process.kill()
    # the controller state still arrives named (JSON), under its namespaced topic
    state_channel = client.topic_channel(topics['state'])
    assert state_channel is not None and state_channel['encoding'] == 'json'
    message = json.loads(client.messages[topics['state']][-1].payload)
    assert set(message['joints']) == set(JOINTS)
    # and nothing of the root namespace's names was offered
    assert '/joint_states' not in client.channels_by_topic()
