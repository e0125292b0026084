"""`tdc sim` runs what the live loop runs, over DDS in lockstep: from a plant
started away from θ_d(0), and with a payload changed by the parameter service during the
run — `tdc sim --event` at the tick the live plant applied it gives the same run, bit for
bit."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.ros import CONFIG, Client, Processes, module_ros_env

from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import Event, SimResult, simulate

__all__ = ['module_ros_env']
pytestmark = pytest.mark.ros


def live_states(client: Client) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(ticks, position, effort) of the controller's states, in stamp order."""
    stamps = np.array([s['stamp'][0] for s in client.states])
    order = np.argsort(stamps)
    ticks = np.rint(stamps[order] / 1e-3).astype(int)
    position = np.array([client.states[i]['position'] for i in order])
    effort = np.array([client.states[i]['effort'] for i in order])
    assert np.all(np.diff(ticks) == 1), 'a tick missing or recorded twice'
    return ticks, position, effort


def assert_same_run(ticks: np.ndarray, position: np.ndarray, effort: np.ndarray,
                    offline: SimResult) -> None:
    assert ticks[0] == 0 and ticks[-1] == len(offline.time_s) - 1
    assert np.array_equal(position, offline.position[ticks]), np.abs(
        position - offline.position[ticks]).max()
    assert np.array_equal(effort, offline.effort[ticks]), np.abs(
        effort - offline.effort[ticks]).max()


def run_lockstep(env: dict[str, str], tmp_path: Path, controller: str, plant: str,
                 plant_params: dict[str, Any], duration: float,
                 change: dict[str, Any] | None = None, at_state: int = 0,
                 gain: dict[str, Any] | None = None, gain_at_state: int = 0
                 ) -> tuple[Client, str, str]:
    """Controller and lockstep plant as processes; ``change`` set on the plant through its
    parameter service once ``at_state`` states have been seen, ``gain`` on the controller
    after ``gain_at_state``. Returns the recording client (closed) and the plant's and the
    controller's logs."""
    procs = Processes(env, tmp_path)
    client = Client(env)
    plant_client = None
    try:
        procs.start('controller', 'tdc_controller', [CONFIG / controller])
        assert client.spin_until(lambda: client.state_sub.get_publisher_count() > 0, 30.0)
        procs.start('plant', 'tdc_plant_sim', [CONFIG / plant],
                    {'mode': 'lockstep', 'duration': duration, 'wait_for_subscribers': 2,
                     **plant_params})
        ticks = int(round(duration / 1e-3))
        if change is not None:
            plant_client = Client(env, name='plant_parameters', controller='/tdc_plant_sim',
                                  record=())
            assert client.spin_until(lambda: len(client.states) >= at_state, 60.0), (
                procs.log('plant'))
            results = plant_client.set_parameters(change)
            assert all(r.successful for r in results), [r.reason for r in results]
        if gain is not None:
            assert client.spin_until(lambda: len(client.states) >= gain_at_state, 60.0)
            results = client.set_parameters(gain)
            assert all(r.successful for r in results), [r.reason for r in results]
        assert client.spin_until(lambda: procs.procs['plant'].poll() is not None, 120.0), (
            procs.log('plant'))
        client.spin_until(lambda: len(client.states) >= ticks, 5.0)
        log, controller_log = procs.log('plant'), procs.log('controller')
    finally:
        if plant_client is not None:
            plant_client.close()
        client.close()
        procs.kill_all()
    return client, log, controller_log


def test_tdc_sim_from_a_non_zero_initial_position_equals_the_live_loop(
        module_ros_env: dict[str, str], tmp_path: Path) -> None:
    start = [0.1, -0.2]                         # θ_d(0) of the config is [0.3, 0.4]
    client, _, _ = run_lockstep(module_ros_env, tmp_path, 'tdcim_arm_2link.yaml',
                                'arm_2link.yaml', {'initial_position': start}, 1.0)
    c, p = load_configs(str(CONFIG / 'tdcim_arm_2link.yaml'), str(CONFIG / 'arm_2link.yaml'))
    offline = simulate(c, {**p, 'initial_position': start}, 1.0)
    assert offline.position[0].tolist() == start
    assert np.abs(offline.error[0]).max() > 0.5           # a real start transient
    assert_same_run(*live_states(client), offline)


def test_events_in_tdc_sim_equal_ros2_param_set_on_the_live_nodes(
        module_ros_env: dict[str, str], tmp_path: Path) -> None:
    """A payload set on the live plant and a gain set on the live controller: `tdc sim`
    with the same events at the ticks the nodes logged gives the same run, bit for bit."""
    duration = 2.0
    client, log, controller_log = run_lockstep(
        module_ros_env, tmp_path, 'tdcim_arm_2link.yaml', 'arm_2link.yaml', {}, duration,
        {'payload': 3.0}, 600, {'k_d': [14.0, 12.0]}, 1200)
    applied = re.findall(r'run-time parameters applied at t = ([0-9.]+) s: payload = 3.0', log)
    assert len(applied) == 1, log
    gained = re.findall(r'configuration applied at stamp ([0-9.]+) s: k_d', controller_log)
    assert len(gained) == 1, controller_log
    at, gain_at = float(applied[0]), float(gained[0])
    assert 0.6 <= at < gain_at < duration
    c, p = load_configs(str(CONFIG / 'tdcim_arm_2link.yaml'), str(CONFIG / 'arm_2link.yaml'))
    events = [Event(at, 'payload', 3.0), Event(gain_at, 'k_d', [14.0, 12.0])]
    offline = simulate(c, p, duration, events)
    ticks, position, effort = live_states(client)
    assert_same_run(ticks, position, effort, offline)
    # each change mattered: without it the run differs after its tick
    k = int(round(at / 1e-3))
    plain = simulate(c, p, duration)
    assert np.array_equal(plain.effort[:k + 1], offline.effort[:k + 1])
    assert np.abs(plain.effort[k + 2:] - offline.effort[k + 2:]).max() > 1.0
    g = int(round(gain_at / 1e-3))
    payload_only = simulate(c, p, duration, events[:1])
    assert np.array_equal(payload_only.effort[:g], offline.effort[:g])
    assert not np.array_equal(payload_only.effort[g:], offline.effort[g:])
