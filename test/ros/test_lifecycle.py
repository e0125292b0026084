"""tdc_controller as a managed node, over DDS through the standard lifecycle
services (lifecycle_msgs ChangeState / GetState, as ``ros2 lifecycle set/get``).

- gating: no command while unconfigured or inactive, the first state after activate is
  answered, one last command on deactivate (``on_deactivate``: hold, zero) and none after;
  re-activation resumes bumplessly; cleanup → configure → activate works again; the
  transitions are published on ``~/transition_event``; ``/diagnostics`` says the state;
- a params file with a bad value and ``autostart: false``: the node stays up, configure
  fails naming the value, the node is unconfigured; setting the value cures it;
- lockstep with the plant: a pause in the middle of a run changes nothing at all (the
  plant waits for the answer it is owed), against ``tdc sim`` bit for bit.
"""

from __future__ import annotations

import signal
from pathlib import Path

import numpy as np
import pytest
from lifecycle_msgs.msg import TransitionEvent
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from support.ros import CONFIG, Client, Lifecycle, Processes, joint_state, stamp_ns, values

from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import simulate

pytestmark = pytest.mark.ros

PERIOD_NS = 1_000_000
BASE_NS = 1_000 * 1_000_000_000
SERVICES = ('change_state', 'get_state', 'get_available_states', 'get_available_transitions',
            'get_transition_graph')


class FakePlant:
    """joint_states from this process: a 1 kg·m² pure inertia, one period per state
    (semi-implicit Euler) under the command answering it — or, unanswered, the last one,
    as a drive holds it — reporting that effort as applied (as a drive reports it)."""

    def __init__(self, client: Client) -> None:
        self.client = client
        self.k = 0
        self.effort = self.position = self.velocity = 0.0
        self.publisher = client.publisher('joint_states', JointState)

    def send(self) -> int:
        stamp = BASE_NS + self.k * PERIOD_NS
        self.k += 1
        self.publisher.publish(joint_state(['joint1'], [self.position], [self.velocity],
                                           [self.effort], stamp))
        return stamp

    def step(self) -> None:
        self.velocity += self.effort * PERIOD_NS * 1e-9
        self.position += self.velocity * PERIOD_NS * 1e-9

    def tick(self, timeout: float = 5.0) -> float | None:
        """One state; the effort answering it (applied from now on), None if none came."""
        seen = len(self.client.commands)
        stamp = self.send()
        answers: list[float] = []

        def answered() -> bool:
            answers.extend(c.effort[0] for c in self.client.commands[seen:]
                           if stamp_ns(c) == stamp)
            return bool(answers)

        if not self.client.spin_until(answered, timeout):
            return None
        self.effort = float(answers[0])
        self.step()
        return self.effort

    def silence(self, count: int, gap_s: float = 0.005) -> None:
        """``count`` states that should go unanswered."""
        for _ in range(count):
            self.send()
            self.step()
            self.client.spin_for(gap_s)


def lifecycle_diagnostic(client: Client, state: str, timeout: float = 5.0) -> dict[str, str]:
    """The controller's next /diagnostics values saying ``lifecycle_state`` = ``state``."""
    found: dict[str, str] = {}

    def seen() -> bool:
        status = client.latest_diagnostic('tdc_controller: control loop')
        if status is not None and values(status).get('lifecycle_state') == state:
            found.update(values(status), message=status.message)
        return bool(found)

    assert client.spin_until(seen, timeout), f'no diagnostics with lifecycle_state {state}'
    return found


def test_transitions_gate_the_commands(ros_env: dict[str, str], tmp_path: Path) -> None:
    procs = Processes(ros_env, tmp_path)
    client = Client(ros_env)
    events: list[TransitionEvent] = []
    client.node.create_subscription(
        TransitionEvent, '/tdc_controller/transition_event', events.append,
        QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
    try:
        procs.start('controller', 'tdc_controller', [CONFIG / 'tdcim.yaml'],
                    {'autostart': False, 'state_timeout': 2.0})
        lifecycle = Lifecycle(client)
        assert lifecycle.state() == 'unconfigured'
        names = {name for name, _ in client.node.get_service_names_and_types()}
        assert {f'/tdc_controller/{s}' for s in SERVICES} <= names, sorted(names)
        own = 1                                   # the client's own joint_states reader
        assert client.node.count_subscribers('joint_states') == own   # nothing built yet

        assert lifecycle.change('configure') and lifecycle.state() == 'inactive'
        plant = FakePlant(client)                 # matched with the controller's reader
        plant.silence(20)
        client.spin_for(0.3)
        assert not client.commands, 'a command while inactive'
        inactive = lifecycle_diagnostic(client, 'inactive')
        assert inactive['message'] == 'inactive: no commands'

        assert lifecycle.change('activate') and lifecycle.state() == 'active'
        efforts = [plant.tick() for _ in range(60)]
        assert None not in efforts, 'the first states after activate were not all answered'
        assert lifecycle_diagnostic(client, 'active')['state'] == 'running'

        # deactivate (hold): one command, the last effort again, stamped as its state
        answered = len(client.commands)
        last = client.commands[-1]
        assert lifecycle.change('deactivate') and lifecycle.state() == 'inactive'
        assert client.spin_until(lambda: len(client.commands) > answered, 5.0)
        plant.silence(20)
        client.spin_for(0.5)
        assert len(client.commands) == answered + 1, 'commands after deactivate'
        hold = client.commands[-1]
        assert list(hold.effort) == list(last.effort) and stamp_ns(hold) == stamp_ns(last)

        # re-activate: the stamps went on (20 unanswered) → resumed from the applied effort,
        # the first step no larger than the last tick-to-tick step before the pause
        result = client.set_parameters({'on_deactivate': 'zero'})[0]
        assert result.successful, result.reason
        before = np.array(efforts, dtype=float)
        assert lifecycle.change('activate')
        resumed = [plant.tick() for _ in range(20)]
        assert None not in resumed
        last_step = abs(before[-1] - before[-2])
        assert last_step > 0.0 and np.abs(before).max() < 100.0   # moving, not saturated
        assert abs(resumed[0] - before[-1]) <= last_step * (1 + 1e-9) + 1e-6, (
            resumed[0], before[-1], last_step)

        # deactivate (zero): one zero command, then nothing
        answered = len(client.commands)
        assert lifecycle.change('deactivate')
        assert client.spin_until(lambda: len(client.commands) > answered, 5.0)
        plant.silence(10)
        client.spin_for(0.5)
        assert len(client.commands) == answered + 1
        assert list(client.commands[-1].effort) == [0.0]

        # cleanup releases the input (its reader goes), configure → activate works again
        assert lifecycle.change('cleanup') and lifecycle.state() == 'unconfigured'
        assert client.spin_until(
            lambda: client.node.count_subscribers('joint_states') == own, 10.0)
        assert not lifecycle.change('activate'), 'activate from unconfigured'
        assert lifecycle.change('configure') and lifecycle.change('activate')
        plant.k = 10_000                           # a later run of the same joint
        assert client.spin_until(lambda: plant.publisher.get_subscription_count() > own, 10.0)
        assert plant.tick() is not None, 're-configured node does not answer'

        assert lifecycle.change('shutdown') and lifecycle.state() == 'finalized'
        assert client.spin_until(lambda: 'finalized' in {e.goal_state.label for e in events},
                                 5.0)
        goals = [e.goal_state.label for e in events]
        assert {'inactive', 'active', 'unconfigured', 'finalized'} <= set(goals), goals
        # every thread stops: SIGINT ends the process cleanly
        procs.kill('controller', signal.SIGINT)
        assert procs.wait('controller', 10.0) == 0, procs.log('controller')
    finally:
        client.close()
        procs.kill_all()


def test_bad_params_file_fails_configure_with_the_reason(ros_env: dict[str, str],
                                                        tmp_path: Path) -> None:
    params = tmp_path / 'bad.yaml'
    params.write_text((CONFIG / 'tdcim.yaml').read_text().replace(
        'm_bar: [0.5]', 'm_bar: [-0.5]').replace('law: tdcim', 'law: tdcim\n    autostart: false'))
    procs = Processes(ros_env, tmp_path)
    client = Client(ros_env, record=())
    try:
        procs.start('controller', 'tdc_controller', [params])
        lifecycle = Lifecycle(client)
        assert lifecycle.state() == 'unconfigured'
        assert not lifecycle.change('configure')
        assert lifecycle.state() == 'unconfigured'
        assert procs.procs['controller'].poll() is None       # still up
        log = procs.log('controller')
        assert 'configure failed: m_bar: [-0.5] must be > 0' in log, log
        # the cure: set the value, configure again
        result = client.set_parameters({'m_bar': [0.4]})[0]
        assert result.successful, result.reason
        assert lifecycle.change('configure') and lifecycle.state() == 'inactive'
    finally:
        client.close()
        procs.kill_all()


def test_lockstep_pause_changes_nothing(ros_env: dict[str, str], tmp_path: Path) -> None:
    """autostart (default): active at once. Deactivated mid-run the lockstep plant waits
    (the one hold command answers a state it has passed); re-activated, the run goes on:
    the whole run equals ``tdc sim`` bit for bit, so the effort step at re-activation is an
    ordinary tick-to-tick step."""
    duration = 2.0
    procs = Processes(ros_env, tmp_path)
    client = Client(ros_env)
    try:
        procs.start('controller', 'tdc_controller', [CONFIG / 'tdcim.yaml'])
        assert client.spin_until(lambda: client.state_sub.get_publisher_count() > 0, 30.0)
        lifecycle = Lifecycle(client)
        assert lifecycle.state() == 'active'
        assert not lifecycle.change('configure')          # refused from active; warms up
        procs.start('plant', 'tdc_plant_sim', [CONFIG / 'arm_1dof.yaml'],
                    {'mode': 'lockstep', 'duration': duration, 'wait_for_subscribers': 2})
        assert client.spin_until(lambda: len(client.states) >= 300, 30.0), procs.log('plant')
        assert lifecycle.change('deactivate')
        client.spin_for(0.3)                      # what was answered before it, arrived
        paused = len(client.states)
        assert paused < 1900, 'the run ended before the pause'
        client.spin_for(0.5)
        assert len(client.states) == paused, 'ticks while inactive'
        assert lifecycle.change('activate')
        plant = procs.procs['plant']
        assert client.spin_until(lambda: plant.poll() is not None, 60.0), procs.log('plant')
        client.spin_for(0.2)
    finally:
        client.close()
        procs.kill_all()
    stamps = np.array([s['stamp'][0] for s in client.states])
    effort = np.array([s['effort'][0] for s in client.states])
    order = np.argsort(stamps)
    stamps, effort = stamps[order], effort[order]
    c, p = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    offline = simulate(c, p, duration)
    assert len(effort) == len(offline.time_s) == 2000
    # bit for bit the uninterrupted run: the step at re-activation is the run's own step
    assert np.array_equal(effort, offline.effort[:, 0])
    # the hold command answers the last state again, with the same effort (as a re-sent
    # state's answer would be)
    answers: dict[int, set[float]] = {}
    for command in client.commands:
        answers.setdefault(stamp_ns(command), set()).add(command.effort[0])
    assert len(client.commands) > len(answers), 'no hold command'
    assert all(len(efforts) == 1 for efforts in answers.values())
