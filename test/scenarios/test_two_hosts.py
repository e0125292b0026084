"""Two hosts: the plant (the robot computer) and the controller (the control PC) in two network
namespaces joined by a veth pair, discovering each other only over that link.

Each namespace has its own loopback and one end of the pair, 10.231.0.1/24 (robot) and
10.231.0.2/24 (control PC); nothing else. The DDS settings are the ones the README gives for
two machines: ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` (no multicast) with
``ROS_STATIC_PEERS`` = the other host's address, and Fast DDS's UDPv4 transport only
(``FASTDDS_BUILTIN_TRANSPORTS=UDPv4``: no shared memory, which would bypass the network
between two namespaces of one kernel). Shown: the lockstep loop across the link equals
``tdc sim`` bit for bit, and the real-time loop's answered fraction and round trips (printed;
bounded assertions only). Skipped, with the reason, only where namespaces cannot be made.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from support.ros import CONFIG, Processes

from tdc_control.bag.reader import BagReader
from tdc_control.bag.series import controller_state_series
from tdc_control.commands.demo_realtime import parse_plant_summary
from tdc_control.ros.processes import executable
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import simulate

pytestmark = [pytest.mark.ros, pytest.mark.slow]
SUBNET = '10.231.0.{}/24'
STATE_TOPIC = '/tdc_controller/controller_state'


@dataclass(frozen=True)
class Host:
    """One end of the link: a namespace, its veth device and address, the peer's address."""

    namespace: str
    device: str
    address: str
    peer: str

    def env(self, base: dict[str, str]) -> dict[str, str]:
        return {**base, 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                'ROS_STATIC_PEERS': self.peer, 'FASTDDS_BUILTIN_TRANSPORTS': 'UDPv4',
                'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp'}

    def command(self, program: str) -> list[str]:
        return ['ip', 'netns', 'exec', self.namespace, executable(program)]

    def tx_bytes(self) -> int:
        return int(ip('netns', 'exec', self.namespace, 'cat',
                      f'/sys/class/net/{self.device}/statistics/tx_bytes'))


def ip(*args: str) -> str:
    done = subprocess.run(['ip', *args], capture_output=True, text=True, timeout=30)
    if done.returncode != 0:
        raise OSError(f'ip {" ".join(args)}: {done.stderr.strip()}')
    return done.stdout


@contextmanager
def two_hosts() -> Iterator[tuple[Host, Host]]:
    """The robot and the control PC; both namespaces (and so the pair) deleted in finally."""
    if shutil.which('ip') is None:
        pytest.skip('two hosts: no `ip` command (iproute2) to make network namespaces')
    tag = f'{os.getpid() % 100000}'
    robot = Host(f'tdc_robot_{tag}', f'tdcr{tag}', '10.231.0.1', '10.231.0.2')
    control = Host(f'tdc_control_{tag}', f'tdcc{tag}', '10.231.0.2', '10.231.0.1')
    made: list[str] = []
    try:
        for host in (robot, control):
            try:
                ip('netns', 'add', host.namespace)
            except OSError as exc:
                pytest.skip(f'two hosts: the kernel (or these privileges) forbid network '
                            f'namespaces: {exc}')
            made.append(host.namespace)
        ip('link', 'add', robot.device, 'type', 'veth', 'peer', 'name', control.device)
        for host in (robot, control):
            ip('link', 'set', host.device, 'netns', host.namespace)
            ip('-n', host.namespace, 'addr', 'add', SUBNET.format(host.address.split('.')[-1]),
               'dev', host.device)
            ip('-n', host.namespace, 'link', 'set', host.device, 'up')
            ip('-n', host.namespace, 'link', 'set', 'lo', 'up')
        yield robot, control
    finally:
        for namespace in made:         # deleting a namespace deletes its end of the pair
            subprocess.run(['ip', 'netns', 'del', namespace], capture_output=True, timeout=30)


def wait_for(procs: Processes, name: str, text: str, timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if text in procs.log(name):
            return
        if procs.procs[name].poll() is not None:
            break
        time.sleep(0.1)
    raise AssertionError(f'{name}: no {text!r} within {timeout_s:g} s:\n{procs.log(name)}')


def test_plant_and_controller_on_two_hosts(ros_env: dict[str, str], tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    duration = 2.0
    with two_hosts() as (robot, control):
        on_robot = Processes(robot.env(ros_env), tmp_path)
        on_control = Processes(control.env(ros_env), tmp_path)
        bag = tmp_path / 'lockstep'
        try:
            # lockstep: the controller and a recorder on the control PC, the plant on the robot
            on_control.start('controller', 'tdc_controller', [CONFIG / 'tdcim.yaml'],
                             command=control.command('tdc_controller'))
            recorder = control.command('tdc') + ['bag', 'record', '-o', str(bag), STATE_TOPIC]
            on_control.procs['recorder'] = subprocess.Popen(
                recorder, env=on_control.env, stdout=open(tmp_path / 'recorder.log', 'wb'),
                stderr=subprocess.STDOUT)
            wait_for(on_control, 'recorder', f'recording {STATE_TOPIC} ', 60.0)
            sent_before = robot.tx_bytes()
            on_robot.start('plant', 'tdc_plant_sim', [CONFIG / 'arm_1dof.yaml'],
                           {'mode': 'lockstep', 'duration': duration,
                            'wait_for_subscribers': 1},
                           command=robot.command('tdc_plant_sim'))
            assert on_robot.wait('plant', 300.0) == 0, on_robot.log('plant')
            sent = robot.tx_bytes() - sent_before
            time.sleep(1.0)                                  # the last states to the bag
            on_control.kill('recorder', 2)
            on_control.kill('controller', 2)
            lockstep_log = on_robot.log('plant')
            # real time: a fresh controller, the plant on its wall-clock timer
            on_control.start('controller_rt', 'tdc_controller', [CONFIG / 'tdcim.yaml'],
                             {'k_d': [20.0]}, command=control.command('tdc_controller'))
            time.sleep(3.0)                                  # discovery across the link
            on_robot.start('plant_rt', 'tdc_plant_sim', [CONFIG / 'arm_1dof.yaml'],
                           {'mode': 'realtime', 'duration': duration,
                            'wait_for_subscribers': 1},
                           command=robot.command('tdc_plant_sim'))
            assert on_robot.wait('plant_rt', 120.0) == 0, on_robot.log('plant_rt')
            realtime_log = on_robot.log('plant_rt')
        finally:
            on_robot.kill_all()
            on_control.kill_all()
    # lockstep across the link equals the in-process run, bit for bit
    joints, fields = controller_state_series(BagReader(str(bag)))
    c, p = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    offline = simulate(c, p, duration)
    ticks = len(offline.time_s)
    assert joints == offline.joint_names and len(fields['effort']) == ticks, lockstep_log
    # stamps travel as integer ns: equal to k·L up to the float rounding of k·L itself
    np.testing.assert_allclose(fields['stamp'][:, 0], offline.time_s, atol=1e-12, rtol=0)
    assert np.array_equal(fields['effort'], offline.effort)
    assert np.array_equal(fields['position'], offline.position)
    # ... and went over the veth: at least the joint_states, ~100 bytes each, left the robot
    assert sent >= 100 * ticks, sent
    # real time: the plant's own count of states answered before the next tick, round trips
    figures = parse_plant_summary(realtime_log)
    with capsys.disabled():
        print(f'\ntwo hosts (veth {robot.address} ↔ {control.address}): lockstep {ticks} '
              f'ticks bit-identical to tdc sim, {sent} bytes robot → control PC; real time '
              f'1 kHz: answered {figures.answered}/{figures.states} '
              f'({100.0 * figures.answered_fraction:.1f} %), state → command p50 '
              f'{figures.answer_p50_us:g} µs, p99 {figures.answer_p99_us:g} µs, max '
              f'{figures.answer_max_us:g} µs')
    assert figures.periods == ticks and 0.9 * ticks <= figures.states <= ticks
    assert 0 < figures.answered <= figures.states
    assert 0.0 < figures.answer_p50_us <= figures.answer_p99_us <= figures.answer_max_us
    assert figures.answer_p50_us < 50_000.0       # answered within 50 ms, median
