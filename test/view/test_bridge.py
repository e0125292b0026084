"""The live view: ``tdc view`` serves the loop's topics over the Foxglove WebSocket protocol
(a client of the tests' own subscribes and decodes), and the shipped layout reads only
channels the view offers."""

from __future__ import annotations

import json
import math
import re
import subprocess
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tdc_control.laws.base import LawInternals
from tdc_control.loop.state_layout import FIELDS, layout_for, pack
from tdc_control.view.channels import (
    JOINT_FIELDS,
    PASSTHROUGH_TOPICS,
    STATE_TOPIC,
    VIEW_TOPICS,
    named_state,
)
from tdc_control.view.layout import dumps, layout, message_paths, mosaic_panels, topic_of

REPO = Path(__file__).resolve().parents[2]
LAYOUT_FILE = REPO / 'config' / 'foxglove' / 'tdc.json'


def internals(i: int, joints: int) -> LawInternals:
    """Distinct, non-round values per tick and field, so that any mix-up shows."""
    base = np.arange(1, joints + 1) / 7.0 + i * 1e-3
    return LawInternals(reference=base, position=base - 1e-4, error=np.full(joints, 1e-4),
                        error_star=base / 3.0, time_delay_estimate=-base,
                        effort_unsaturated=base * 11.0, effort=np.clip(base * 11.0, -5, 5))


def resolve(message: dict[str, Any], path: str) -> Any:
    """A Foxglove message path (``/topic.a.b``, names only) looked up in a decoded message."""
    value: Any = message
    for name in path.split('.')[1:]:
        value = value[name]
    return value


# ------------------------------------------------------------------ the layout (no ROS)
def test_shipped_layout_is_the_generated_one() -> None:
    text = LAYOUT_FILE.read_text(encoding='utf-8')
    assert text == dumps(layout(['joint1'])), 'regenerate: tdc view --layout ' + str(LAYOUT_FILE)


def test_layout_names_only_channels_the_view_offers_and_paths_resolve() -> None:
    shipped = json.loads(LAYOUT_FILE.read_text(encoding='utf-8'))
    for value, joints in ((shipped, ['joint1']), (layout(['shoulder', 'elbow']),
                                                  ['shoulder', 'elbow'])):
        placed = list(mosaic_panels(value['layout']))
        assert sorted(placed) == sorted(value['configById'])      # every panel, once
        paths = message_paths(value)
        assert {topic_of(path) for path in paths} <= set(VIEW_TOPICS)
        # every plot path reads a number from the view's named controller_state message
        state = layout_for(joints)
        _, message = named_state(state.field_label, state.joint_label,
                                 pack(0.25, internals(3, len(joints))).tolist())
        plotted = [path for path in paths if topic_of(path) == STATE_TOPIC]
        assert {path.split('.')[2] for path in plotted} == set(joints)
        for path in plotted:
            assert isinstance(resolve(message, path), float), path
        kinds = {panel.split('!')[0] for panel in value['configById']}
        assert {'Plot', 'DiagnosticSummary'} <= kinds
        fields = {path.rsplit('.', 1)[1] for path in plotted}
        assert {'reference', 'position', 'error', 'effort'} <= fields


def test_layout_rejects_joint_names_that_collide() -> None:
    with pytest.raises(ValueError, match="'a-1'.*twice"):
        layout(['a_1', 'a-1'])
    with pytest.raises(ValueError, match='no joint names'):
        layout([])


def test_named_state_keeps_every_value_and_nulls_the_non_finite() -> None:
    state = layout_for(['j1', 'j2'])
    data = pack(1.5, internals(7, 2))
    data[FIELDS.index('error_star') * 2 + 1] = math.nan
    joints, message = named_state(state.field_label, state.joint_label, data.tolist())
    assert joints == ('j1', 'j2') and message['stamp_s'] == 1.5
    table = data.reshape(len(FIELDS), 2)
    for j, joint in enumerate(joints):
        for name in JOINT_FIELDS:
            expected = float(table[FIELDS.index(name), j])
            got = message['joints'][joint][name]
            assert got is None if math.isnan(expected) else got == expected, (joint, name)
    json.dumps(message, allow_nan=False)


def test_view_layout_cli_writes_the_layout(tmp_path: Path) -> None:
    from tdc_control.cli import main
    target = tmp_path / 'arm.json'
    assert main(['view', '--layout', str(target), '--joints', 'j1,j2,j3']) == 0
    assert json.loads(target.read_text(encoding='utf-8')) == layout(['j1', 'j2', 'j3'])
    assert main(['view', '--port', '70000']) == 2


# ------------------------------------------------------------------ over DDS and WebSocket
class Publisher:
    """The loop's four topics from this process, numbered samples at ~200 Hz in a thread."""

    JOINTS = ('joint1', 'joint2')

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.context import Context
        from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node('view_test_publisher', context=self.context)
        stream = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                            reliability=ReliabilityPolicy.RELIABLE)
        self.pubs = {'/joint_states': self.node.create_publisher(JointState, '/joint_states',
                                                                 stream),
                     '/effort_commands': self.node.create_publisher(
                         JointState, '/effort_commands', stream),
                     STATE_TOPIC: self.node.create_publisher(Float64MultiArray, STATE_TOPIC,
                                                             stream),
                     '/diagnostics': self.node.create_publisher(DiagnosticArray,
                                                                '/diagnostics', stream)}
        self.sent: dict[str, dict[Any, Any]] = {topic: {} for topic in self.pubs}
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def messages(self, i: int) -> dict[str, Any]:
        from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
        from sensor_msgs.msg import JointState
        from std_msgs.msg import Float64MultiArray, MultiArrayDimension
        n = len(self.JOINTS)
        stamp_ns = 1_000_000 * i + 333
        state = JointState(name=list(self.JOINTS))
        state.header.stamp.sec, state.header.stamp.nanosec = divmod(stamp_ns, 10**9)
        state.position = [math.sin(i / 10.0 + j) for j in range(n)]
        state.velocity = [math.cos(i / 10.0 + j) / 3.0 for j in range(n)]
        state.effort = [i / 7.0 - j for j in range(n)]
        command = JointState(name=list(self.JOINTS), header=state.header,
                             effort=[-e / 3.0 for e in state.effort])
        layout = layout_for(self.JOINTS)
        array = Float64MultiArray(data=pack(stamp_ns * 1e-9, internals(i, n)).tolist())
        array.layout.dim = [MultiArrayDimension(label=layout.field_label, size=layout.n_fields,
                                                stride=layout.n_fields * n),
                            MultiArrayDimension(label=layout.joint_label, size=n, stride=n)]
        diagnostics = DiagnosticArray(header=state.header, status=[DiagnosticStatus(
            level=DiagnosticStatus.OK, name='tdc_controller: control loop',
            message='running', values=[KeyValue(key='tick', value=str(i))])])
        return {'/joint_states': state, '/effort_commands': command, STATE_TOPIC: array,
                '/diagnostics': diagnostics}

    def _run(self) -> None:
        i = 0
        while not self.stop.is_set():
            for topic, msg in self.messages(i).items():
                key = msg.data[0] if topic == STATE_TOPIC else (msg.header.stamp.sec,
                                                                 msg.header.stamp.nanosec)
                self.sent[topic][key] = msg
                self.pubs[topic].publish(msg)
            i += 1
            time.sleep(0.005)

    def close(self) -> None:
        self.stop.set()
        self.thread.join(5.0)
        self.node.destroy_node()
        self.context.try_shutdown()


def listening_addresses(port: int) -> list[str]:
    """The IPv4 addresses a TCP socket listens on at ``port`` (from /proc/net/tcp)."""
    found = []
    for line in Path('/proc/net/tcp').read_text().splitlines()[1:]:
        local, state = line.split()[1], line.split()[3]
        address, port_hex = local.split(':')
        if state == '0A' and int(port_hex, 16) == port:           # 0A: LISTEN
            found.append('.'.join(str(b) for b in reversed(bytes.fromhex(address))))
    return found


def start_view(env: dict[str, str], log: Path) -> tuple[subprocess.Popen[bytes], int]:
    from tdc_control.ros.processes import executable
    handle = open(log, 'wb')
    process = subprocess.Popen([executable('tdc'), 'view', '--port', '0'], env=env,
                               stdout=handle, stderr=subprocess.STDOUT)
    handle.close()
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and process.poll() is None:
        found = re.search(r'server on ws://127\.0\.0\.1:(\d+) ', log.read_text())
        if found:
            return process, int(found.group(1))
        time.sleep(0.05)
    process.kill()
    raise AssertionError('tdc view did not serve:\n' + log.read_text())


@pytest.mark.ros
def test_view_serves_what_the_nodes_publish(ros_env: dict[str, str], tmp_path: Path) -> None:
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    from support.foxglove_client import FoxgloveClient

    from tdc_control.bag.schema import message_definition

    publisher = Publisher(int(ros_env['ROS_DOMAIN_ID']))
    process, port = start_view(ros_env, tmp_path / 'view.log')
    wanted = 30
    try:
        publisher.thread.start()
        with FoxgloveClient(f'ws://127.0.0.1:{port}') as client:
            assert client.server_info['name'] == 'tdc_control'
            assert listening_addresses(port) == ['127.0.0.1'], 'bound to this machine only'
            done = client.run_until(
                lambda: all(len(client.messages.get(t, ())) >= wanted for t in VIEW_TOPICS),
                60.0, VIEW_TOPICS)
            assert done, ({t: len(m) for t, m in client.messages.items()},
                          (tmp_path / 'view.log').read_text())
    finally:
        publisher.close()
        process.send_signal(2)
        try:
            process.wait(10.0)
        except subprocess.TimeoutExpired:
            process.kill()
    log = (tmp_path / 'view.log').read_text()
    assert 'tdc view: stopped' in log, log
    # the channels as advertised: ROS types with their definitions, the state as JSON
    for topic, type_name in (('/joint_states', 'sensor_msgs/msg/JointState'),
                             ('/effort_commands', 'sensor_msgs/msg/JointState'),
                             ('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')):
        channel = client.topic_channel(topic)
        assert channel is not None
        assert (channel['encoding'], channel['schemaEncoding'], channel['schemaName']) == (
            'cdr', 'ros2msg', type_name)
        assert channel['schema'] == message_definition(type_name)   # as rosbag2 writes it
    state_channel = client.topic_channel(STATE_TOPIC)
    assert state_channel is not None and state_channel['encoding'] == 'json'
    joint_schema = json.loads(state_channel['schema'])['properties']['joints']
    assert set(joint_schema['additionalProperties']['properties']) == set(JOINT_FIELDS)
    # every message decodes to one that was published, field for field, bit for bit
    classes = {'/joint_states': JointState, '/effort_commands': JointState,
               '/diagnostics': DiagnosticArray}
    for topic in PASSTHROUGH_TOPICS:
        for received in client.messages[topic]:
            msg = deserialize_message(received.payload, classes[topic])
            sent = publisher.sent[topic][(msg.header.stamp.sec, msg.header.stamp.nanosec)]
            assert msg == sent, topic
            assert received.log_time_ns > 1e18       # wall-clock reception time, ns
    table_fields = len(FIELDS)
    for received in client.messages[STATE_TOPIC]:
        message = json.loads(received.payload)
        sent = publisher.sent[STATE_TOPIC][message['stamp_s']]
        table = np.array(sent.data).reshape(table_fields, len(Publisher.JOINTS))
        for j, joint in enumerate(Publisher.JOINTS):
            for name in JOINT_FIELDS:
                assert message['joints'][joint][name] == table[FIELDS.index(name), j]
    assert len(client.messages[STATE_TOPIC]) >= wanted


@pytest.mark.ros
def test_view_of_a_live_lockstep_run_shows_the_controller_values(
        ros_env: dict[str, str], tmp_path: Path) -> None:
    """Plant and controller processes in lockstep: what the view serves equals what this
    process collected from the controller directly, tick by tick."""
    from support.foxglove_client import FoxgloveClient

    from tdc_control.commands.live_run import LiveRun, run_live

    process, port = start_view(ros_env, tmp_path / 'view.log')
    runs: list[LiveRun | BaseException] = []
    watching = threading.Event()

    def before_plant(collector: Any) -> None:
        # a viewer that is watching when the run starts sees it from its first tick (and
        # the view's subscription has had half a second to match the controller's topic)
        assert watching.wait(60.0), 'the client never subscribed to the state channel'
        time.sleep(0.5)

    def run() -> None:
        try:
            # the view is a third joint_states subscriber: the plant waits for it too
            runs.append(run_live(REPO / 'config' / 'tdcim.yaml', REPO / 'config' /
                                 'arm_1dof.yaml', 0.5, env=ros_env,
                                 plant_overrides={'wait_for_subscribers': 3},
                                 prepare=before_plant))
        except BaseException as exc:    # reported below, in the test's thread
            runs.append(exc)

    thread = threading.Thread(target=run)
    try:
        with FoxgloveClient(f'ws://127.0.0.1:{port}') as client:
            thread.start()

            def run_over() -> bool:
                if STATE_TOPIC in client.subscribed_topics():
                    watching.set()
                return not thread.is_alive()
            client.run_until(run_over, 180.0, VIEW_TOPICS)
            client.run_until(lambda: False, 0.5, VIEW_TOPICS)     # the last frames
    finally:
        thread.join(60.0)
        process.send_signal(2)
        try:
            process.wait(10.0)
        except subprocess.TimeoutExpired:
            process.kill()
    live = runs[0]
    if isinstance(live, BaseException):
        raise live
    tick_of = {round(float(t) * 1e9): k for k, t in enumerate(live.result.time_s)}
    shown = [json.loads(m.payload) for m in client.messages.get(STATE_TOPIC, [])]
    # best effort, but on one machine none lost from the first tick on, as a rule
    assert len(shown) >= 0.9 * len(live.result.time_s), (len(shown), len(live.result.time_s))
    for message in shown:
        k = tick_of[round(message['stamp_s'] * 1e9)]
        values = message['joints']['joint1']
        assert values['reference'] == live.result.reference[k, 0]
        assert values['position'] == live.result.position[k, 0]
        assert values['effort'] == live.result.effort[k, 0]
    # /joint_states passes through as it came: states of the run (the channel is advertised
    # once the plant's publisher is seen, so the client may subscribe a few states late)
    from rclpy.serialization import deserialize_message
    from sensor_msgs.msg import JointState
    passed = [deserialize_message(m.payload, JointState)
              for m in client.messages.get('/joint_states', [])]
    ticks = [tick_of.get(s.header.stamp.sec * 1_000_000_000 + s.header.stamp.nanosec)
             for s in passed]
    assert any(k is not None for k in ticks), (len(passed), sorted(client.messages))
    for state, k in zip(passed, ticks):
        if k is not None:            # (the plant's last state, after the run, has no tick)
            assert state.position[0] == live.result.position[k, 0]


@pytest.mark.ros
def test_demo_view_serves_the_demo_run(ros_env: dict[str, str], tmp_path: Path) -> None:
    """``tdc demo --view``: a client of the demo's view sees the values the bag recorded."""
    from support.foxglove_client import FoxgloveClient

    from tdc_control.bag.reader import BagReader
    from tdc_control.bag.series import controller_state_series
    from tdc_control.ros.processes import executable

    bag = tmp_path / 'run'
    process = subprocess.Popen(
        [executable('tdc'), 'demo', '--duration', '0.5', '--view', '--view-port', '0',
         '--bag', str(bag), '--plot', str(tmp_path / 'p.png')],
        env={k: v for k, v in ros_env.items() if k != 'ROS_DOMAIN_ID'}, cwd=REPO,
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    try:
        assert process.stdout is not None
        for line in process.stdout:
            lines.append(line)
            found = re.search(r'server on ws://127\.0\.0\.1:(\d+) ', line)
            if found:
                break
        assert found, ''.join(lines)
        drain = threading.Thread(target=lambda: lines.extend(process.stdout or ()),
                                 daemon=True)
        drain.start()
        with FoxgloveClient(f'ws://127.0.0.1:{found.group(1)}') as client:
            client.run_until(lambda: process.poll() is not None, 300.0, VIEW_TOPICS)
        assert process.wait(60.0) == 0, ''.join(lines)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait(10.0)
    drain.join(10.0)
    assert 'max |Δτ| live − in-process: 0\n' in ''.join(lines), ''.join(lines)
    _, fields = controller_state_series(BagReader(str(bag)))
    tick_of = {round(float(s) * 1e9): k for k, s in enumerate(fields['stamp'][:, 0])}
    shown = [json.loads(m.payload) for m in client.messages.get(STATE_TOPIC, [])]
    assert len(shown) >= 0.5 * len(tick_of), (len(shown), len(tick_of))
    for message in shown:
        k = tick_of[round(message['stamp_s'] * 1e9)]
        for name in ('reference', 'position', 'error', 'effort'):
            assert message['joints']['joint1'][name] == fields[name][k, 0], name


@pytest.mark.ros
def test_view_binds_where_host_says(ros_env: dict[str, str], tmp_path: Path) -> None:
    from tdc_control.ros.processes import executable
    log = tmp_path / 'view.log'
    with open(log, 'wb') as handle:
        process = subprocess.Popen([executable('tdc'), 'view', '--port', '0', '--host',
                                    '0.0.0.0'], env=ros_env, stdout=handle,
                                   stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 30.0
        while time.monotonic() < deadline and not (
                found := re.search(r'server on ws://0\.0\.0\.0:(\d+) ', log.read_text())):
            assert process.poll() is None, log.read_text()
            time.sleep(0.05)
        assert found, log.read_text()
        assert listening_addresses(int(found.group(1))) == ['0.0.0.0']
    finally:
        process.send_signal(2)
        process.wait(10.0)
