"""tdc_controller takes joint limits from the robot's URDF as ros2_control nodes do: the
``robot_description`` parameter, or the transient-local ``robot_description`` topic (the last
message before configure). The URDF's <limit effort> is the default effort_limit (one log
line says what was taken); a configured effort_limit above it stops the start naming both."""

from __future__ import annotations

import time
from pathlib import Path

import pytest
import yaml
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String
from support.ros import CONFIG, Client, Lifecycle, Processes

pytestmark = pytest.mark.ros

URDF = """<robot name="one">
  <link name="base"/><link name="arm"/>
  <joint name="joint1" type="revolute"><parent link="base"/><child link="arm"/>
    <limit effort="42.5" velocity="3" lower="-2" upper="2"/></joint>
</robot>"""
TAKEN = ('effort_limit from robot_description: joint1 42.5; trajectory_position_limits '
         'from robot_description: position limits (rad) joint1 [-2, 2]')


def params_file(tmp_path: Path, **values: object) -> Path:
    path = tmp_path / 'robot.yaml'
    path.write_text(yaml.safe_dump({'/**': {'ros__parameters': values}}))
    return path


def wait_for_log(procs: Processes, name: str, text: str, timeout: float) -> str:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        log = procs.log(name)
        if text in log or procs.procs[name].poll() is not None:
            return log
        time.sleep(0.1)
    return procs.log(name)


def test_the_urdf_parameter_gives_the_default_effort_limit(ros_env, tmp_path) -> None:
    procs = Processes(ros_env, tmp_path)
    try:
        procs.start('controller', 'tdc_controller',
                    [CONFIG / 'tdcim.yaml', params_file(tmp_path, robot_description=URDF)],
                    {'effort_limit': [float('inf')]})
        log = wait_for_log(procs, 'controller', 'active: commanding', 60.0)
        assert TAKEN in log, log
    finally:
        procs.kill_all()


def test_a_configured_effort_limit_above_the_urdf_is_refused_with_both_values(
        ros_env, tmp_path) -> None:
    procs = Processes(ros_env, tmp_path)
    try:
        procs.start('controller', 'tdc_controller',
                    [CONFIG / 'tdcim.yaml', params_file(tmp_path, robot_description=URDF)],
                    {'effort_limit': [100.0]})
        assert procs.wait('controller', 60.0) == 2, procs.log('controller')
        assert 'joint1: 100 > 42.5' in procs.log('controller')
    finally:
        procs.kill_all()


def test_the_transient_local_topic_is_taken_at_configure(ros_env, tmp_path) -> None:
    client = Client(ros_env, record=())
    procs = Processes(ros_env, tmp_path)
    try:
        latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
        # published before the controller exists, as robot_state_publisher does at start
        client.node.create_publisher(String, '/robot_description', latched).publish(
            String(data=URDF))
        procs.start('controller', 'tdc_controller', [CONFIG / 'tdcim.yaml'],
                    {'autostart': False, 'effort_limit': [float('inf')]})
        log = wait_for_log(procs, 'controller', 'robot_description received', 60.0)
        assert 'robot_description received' in log, log
        assert Lifecycle(client).change('configure'), procs.log('controller')
        assert TAKEN in procs.log('controller'), procs.log('controller')
    finally:
        procs.kill_all()
        client.close()
