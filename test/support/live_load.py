"""Load for the bag recorder: a publisher process of the live run's three 1 kHz topics, and
``tdc bag record`` as a process. The bag tests (test/support/bags.py) and
bench/bench_bag.py share them.
"""

from __future__ import annotations

import signal
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from tdc_control import interface
from tdc_control.ros.processes import wait_for_line

VENV_BIN = Path(sys.executable).parent
TDC = str(VENV_BIN / 'tdc')

# A publisher of the live run's three 1 kHz topics, in its own process. Waits (bounded) until
# every topic has a subscriber, publishes COUNT ticks at RATE Hz (joint_states,
# effort_commands, controller_state per tick; header stamps = wall time of publication), then
# prints "published N" and lingers so that reliable delivery can finish.
PUBLISHER = r"""
import sys, time
import rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
rate, count, wait_subs = float(sys.argv[1]), int(sys.argv[2]), int(sys.argv[3])
rclpy.init()
node = rclpy.create_node('bag_test_publisher')
pubs = [node.create_publisher(JointState, '/joint_states', 1000),
        node.create_publisher(JointState, '/effort_commands', 1000),
        node.create_publisher(Float64MultiArray, '/tdc_controller/controller_state', 1000)]
deadline = time.monotonic() + 60.0
while wait_subs and time.monotonic() < deadline and min(
        p.get_subscription_count() for p in pubs) < 1:
    time.sleep(0.02)
print('matched', flush=True)
state, command, array = JointState(), JointState(), Float64MultiArray()
state.name = command.name = ['joint1']
array.layout.dim = [MultiArrayDimension(label='fields:stamp,position', size=2, stride=2),
                    MultiArrayDimension(label='joints:joint1', size=1, stride=1)]
start = time.monotonic()
for k in range(count):
    due = start + k / rate
    now = time.monotonic()
    if due > now:
        time.sleep(due - now)
    stamp = time.time_ns()
    for msg in (state, command):
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
    state.position = [k * 1e-3]
    state.velocity = [1.0]
    state.effort = [0.5 * k]
    command.effort = [-0.5 * k]
    array.data = [stamp * 1e-9, k * 1e-3]
    pubs[0].publish(state)
    pubs[1].publish(command)
    pubs[2].publish(array)
print(f'published {count}', flush=True)
time.sleep(1.5)
"""
TOPICS = (interface.JOINT_STATES_TOPIC, interface.EFFORT_COMMANDS_TOPIC,
          interface.CONTROLLER_STATE_TOPIC)


def start(args: Sequence[str], env: dict[str, str], stdout: Any = subprocess.PIPE
          ) -> subprocess.Popen[str]:
    """A process with text pipes for stdout (unless given) and stderr."""
    return subprocess.Popen(list(args), env=env, stdout=stdout, stderr=subprocess.PIPE,
                            text=True)


def start_publisher(env: dict[str, str], rate: float, count: int, wait_subs: bool = True
                    ) -> subprocess.Popen[str]:
    """:data:`PUBLISHER` in a process: ``count`` ticks at ``rate`` Hz."""
    return start([sys.executable, '-c', PUBLISHER, str(rate), str(count),
                  str(int(wait_subs))], env)


def start_recorder(env: dict[str, str], output: Path, *args: str) -> subprocess.Popen[str]:
    """``tdc bag record -o output …`` in a process."""
    return start([TDC, 'bag', 'record', '-o', str(output), *args], env)




def wait_recording(recorder: subprocess.Popen[str], topics: Sequence[str],
                   timeout: float = 60.0) -> list[str]:
    """Wait until the recorder has subscribed to every one of ``topics``."""
    if recorder.stdout is None:
        raise ValueError('recorder: started without stdout=PIPE')
    seen: list[str] = []
    pending = set(topics)
    while pending:
        line = wait_for_line(recorder.stdout, lambda text: text.startswith('recording /'),
                             timeout, seen)
        pending.discard(line.split()[1])
    return seen


def stop(process: subprocess.Popen[str], sig: int = signal.SIGINT, timeout: float = 20.0
         ) -> tuple[str, str]:
    """Signal ``process`` and collect its (stdout, stderr)."""
    process.send_signal(sig)
    out, err = process.communicate(timeout=timeout)
    return out, err


def kill(*processes: subprocess.Popen[str]) -> None:
    """For ``finally``: end whatever is still running (by its own handle)."""
    for process in processes:
        if process.poll() is None:
            process.kill()
            try:
                process.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                pass
