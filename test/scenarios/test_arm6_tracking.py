"""The 6-DOF arm (MuJoCo): TDCIM, iPID and TDC track six joint trajectories in `tdc sim`."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from tdc_control import cli
from tdc_control.analysis.tune import workspace_samples
from tdc_control.laws import build_law
from tdc_control.params_files import load_params_file
from tdc_control.reference.generators import Reference
from tdc_control.sim.simulate import SimResult, run_closed_loop, simulate
from tdc_plant_sim import build_plant
from tdc_plant_sim.mujoco_plant import MujocoPlant
from tdc_plant_sim.plant import Measurement, Plant

CONFIG = Path(__file__).resolve().parents[2] / 'config'
DURATION = 6.0


@pytest.fixture(scope='module')
def configs() -> tuple[dict, dict]:
    return (load_params_file(CONFIG / 'tdcim_arm6.yaml'),
            load_params_file(CONFIG / 'arm6.yaml'))


@pytest.fixture(scope='module')
def runs(configs) -> dict[str, SimResult]:
    controller, plant = configs
    return {law: simulate({**controller, 'law': law}, plant, DURATION)
            for law in ('tdcim', 'ipid', 'tdc')}


def test_config_has_six_joints_and_eighteen_gains(configs) -> None:
    controller, plant = configs
    assert controller['joints'] == plant['joints'] and len(plant['joints']) == 6
    assert sum(len(controller[name]) for name in ('m_bar', 'k_d', 'k_p')) == 18
    # each joint its own trajectory
    assert len(set(zip(controller['reference.amplitude'],
                       controller['reference.frequency']))) == 6
    assert len(set(controller['reference.frequency'])) == 6


@pytest.mark.parametrize('law, bound', [('tdcim', 0.004), ('ipid', 0.004), ('tdc', 0.005)])
def test_laws_track_six_joints(runs, law: str, bound: float) -> None:
    result = runs[law]
    assert not result.diverged and result.position.shape == (int(DURATION * 1000), 6)
    travel = result.reference.max(axis=0) - result.reference.min(axis=0)
    assert (travel > 0.5).all()                              # every joint really moves
    max_error = np.abs(result.error).max(axis=0)
    assert (max_error < bound).all(), max_error
    assert (max_error < 0.01 * travel).all()                 # under 1 % of each joint's travel
    assert (np.abs(result.effort).max(axis=0) < 0.9 * np.array(
        [150.0, 150.0, 80.0, 30.0, 30.0, 15.0])).all()       # never saturated


def test_tdcim_equals_ipid_to_round_off(runs) -> None:
    tdcim, ipid = runs['tdcim'], runs['ipid']
    scale = np.abs(tdcim.effort).max()
    assert np.abs(tdcim.effort - ipid.effort).max() < 1e-9 * scale
    assert np.abs(tdcim.position - ipid.position).max() < 1e-9
    assert not np.array_equal(tdcim.effort, runs['tdc'].effort)  # a different law differs


class PayloadAt(Plant):
    """Wraps a plant and changes its run-time params at a given tick (a mid-run payload)."""

    def __init__(self, plant: Plant, tick: int, change: Mapping[str, Any]) -> None:
        self.inner, self.tick, self.change = plant, tick, dict(change)
        self.model, self.SPECS = plant.model, plant.SPECS
        self.joint_names = plant.joint_names
        self.count = 0

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> Plant:
        raise NotImplementedError

    def reset(self, position: Any) -> None:
        self.count = 0
        self.inner.reset(position)

    def holding_effort(self, position: Any) -> np.ndarray:
        return self.inner.holding_effort(position)

    def step(self, effort: Any, duration: float) -> None:
        if self.count == self.tick:
            self.inner.set_runtime_params(self.change)
        self.count += 1
        self.inner.step(effort, duration)

    def measure(self) -> Measurement:
        return self.inner.measure()


@pytest.mark.parametrize('law', ['tdcim', 'tdc'])
def test_errors_stay_bounded_through_a_payload_change(configs, law: str) -> None:
    """The 1 kg tool becomes 5 kg at t = 2 s: the time-delay estimate absorbs it."""
    controller, plant_params = configs
    controller = {**controller, 'law': law}
    inner = build_plant(plant_params)
    assert isinstance(inner, MujocoPlant) and inner.payload_mass == 1.0
    plant = PayloadAt(inner, 2000, {'mujoco.payload_mass': 5.0})
    reference = Reference.from_params(controller, 6)
    result = run_closed_loop(build_law(controller, 6), plant, reference, 4.0)
    assert inner.payload_mass == 5.0
    before, after = np.abs(result.error[:2000]).max(), np.abs(result.error[2000:]).max()
    assert after < 0.01                                       # bounded through the change
    # The load really changed: the shoulder and elbow now carry about 4 kg more.
    effort_change = np.abs(result.effort[2100:2200].mean(axis=0)
                           - result.effort[1900:2000].mean(axis=0))
    assert effort_change[1] > 5.0
    assert before < 0.005


def test_tuned_gains_are_stable_over_the_workspace(configs) -> None:
    """The M̄ of config/tdcim_arm6.yaml (from `tdc tune`) tracks a small motion about
    configurations sampled over the joint ranges, the 5 kg payload included."""
    controller, plant_params = configs
    plant = build_plant({**plant_params, 'mujoco.payload_mass': 5.0})
    lower, upper = plant.joint_limits()
    # Keep clear of the stops so that the small motion stays inside the range.
    samples = workspace_samples(lower + 0.1, upper - 0.1, 8)
    for q in samples:
        probe = {**controller, 'reference.generator': 'sine', 'reference.amplitude': [0.05],
                 'reference.frequency': [0.5], 'reference.offset': list(q)}
        result = run_closed_loop(build_law(probe, 6), plant, Reference.from_params(probe, 6),
                                 1.0)
        assert np.abs(result.error).max() < 0.005, q


def test_tdc_sim_cli_runs_arm6(capsys) -> None:
    assert cli.main(['sim', '--controller', str(CONFIG / 'tdcim_arm6.yaml'), '--plant',
                     str(CONFIG / 'arm6.yaml'), '--duration', '1', '--json']) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary['joints'] == [f'joint{j}' for j in range(1, 7)]
    assert max(summary['max_error_rad']) < 0.004


# ------------------------------------------------------------------ live lockstep over DDS
def ros_value(value: Any) -> str:
    """A ROS ``-p name:=value`` literal that round-trips the float exactly."""
    if isinstance(value, (list, tuple, np.ndarray)):
        return '[' + ', '.join(repr(float(v)) for v in value) + ']'
    return repr(value)


def run_lockstep(controller: dict, overrides: dict[str, Any], ros_env: dict[str, str],
                 duration: float) -> dict[int, Any]:
    """Run tdc_plant_sim (arm6, lockstep) and tdc_controller as processes; return the
    joint_states messages by stamp (ns), recorded by a subscriber in this process."""
    import subprocess
    import sys
    import time

    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
    from sensor_msgs.msg import JointState

    ticks = int(round(duration * 1000))
    start = Reference.from_params(controller, 6).sample(0.0).position
    plant_cmd = [sys.executable, '-m', 'tdc_plant_sim.plant_node', '--ros-args',
                 '--params-file', str(CONFIG / 'arm6.yaml'), '-p', f'duration:={duration}',
                 '-p', f'initial_position:={ros_value(start)}',
                 '-p', 'wait_for_subscribers:=2']
    controller_cmd = [sys.executable, '-m', 'tdc_control.ros.controller_node', '--ros-args',
                      '--params-file', str(CONFIG / 'tdcim_arm6.yaml')]
    for name, value in overrides.items():
        controller_cmd += ['-p', f'{name}:={ros_value(value)}']
    received: dict[int, Any] = {}
    context = rclpy.Context()
    rclpy.init(context=context)
    processes: list[subprocess.Popen] = []
    try:
        node = rclpy.create_node('arm6_lockstep_recorder', context=context)
        qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=2000,
                         reliability=ReliabilityPolicy.RELIABLE)
        node.create_subscription(
            JointState, 'joint_states',
            lambda msg: received.setdefault(msg.header.stamp.sec * 10**9
                                            + msg.header.stamp.nanosec, msg), qos)
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)
        for cmd in (controller_cmd, plant_cmd):
            processes.append(subprocess.Popen(cmd, env=ros_env, stdout=subprocess.DEVNULL,
                                              stderr=subprocess.DEVNULL))
        deadline = time.monotonic() + 90.0
        while len(received) < ticks and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
            if processes[1].poll() is not None:
                for _ in range(10):                       # drain what is in flight
                    executor.spin_once(timeout_sec=0.05)
                break
    finally:
        for process in processes:
            process.kill()
        for process in processes:
            try:
                process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                pass
        rclpy.shutdown(context=context)
    # The recorder may miss the first states: the plant starts once *its* writer has matched
    # two readers, and ours may match the writer a little later (volatile QoS: those are not
    # re-sent). The loop itself is unaffected (a lost state would stall the lockstep); the
    # comparison uses the states recorded (on a busy host as few as a fifth of them), which
    # must include the end of the run.
    assert len(received) >= ticks // 10 and (ticks - 1) * 10**6 in received, (
        f'{len(received)} of {ticks} joint_states received')
    return received


def lockstep_against_sim(configs, overrides: dict[str, Any], ros_env: dict[str, str],
                         duration: float = 1.0) -> tuple[np.ndarray, ...]:
    """(live − in-process) differences of position, velocity and applied effort."""
    controller, plant_params = configs
    controller = {**controller, **overrides}
    expected = simulate(controller, plant_params, duration)
    received = run_lockstep(controller, overrides, ros_env, duration)
    ticks = len(expected.time_s)
    stamps = sorted(received)
    assert set(stamps) <= {k * 10**6 for k in range(ticks)}         # on the period grid
    index = np.array([s // 10**6 for s in stamps if s > 0])
    assert list(received[stamps[-1]].name) == list(expected.joint_names)
    position = np.array([received[k * 10**6].position for k in index])
    velocity = np.array([received[k * 10**6].velocity for k in index])
    effort = np.array([received[k * 10**6].effort for k in index])
    assert np.abs(position[-1] - expected.position[0]).max() > 1e-3  # the arm moved
    # joint_states at k report the effort applied over period k−1: τ(k−1) of the run.
    return (position - expected.position[index], velocity - expected.velocity[index],
            effort - expected.effort[index - 1])


@pytest.mark.ros
@pytest.mark.parametrize('law', ['tdcim', 'ipid', 'tdc'])
def test_lockstep_loop_over_dds_reproduces_tdc_sim_exactly(configs, ros_env, law) -> None:
    """tdc_plant_sim (MuJoCo arm6, lockstep) + tdc_controller over DDS: bit for bit the
    in-process run, on a reference that does not depend on how t is computed (a step at
    t₀ = 100.5 ms, between two ticks)."""
    step = {'law': law, 'reference.generator': 'step',
            'reference.amplitude': [0.002, -0.002, 0.003, 0.004, -0.003, 0.005],
            'reference.start_time': 0.1005}
    for diff in lockstep_against_sim(configs, step, ros_env):
        assert not diff.any(), np.abs(diff).max()


@pytest.mark.ros
def test_lockstep_loop_over_dds_tracks_like_tdc_sim(configs, ros_env) -> None:
    """The configured eq. (33) trajectories: the live loop equals the in-process run to
    round-off. (Not bit for bit: the controller node evaluates θ_d at (stamp − origin)·1e-9
    s and tdc sim at k·L; the two times differ by an ulp at some ticks, e.g. k = 11.)"""
    position, velocity, effort = lockstep_against_sim(configs, {}, ros_env)
    assert np.abs(position).max() < 1e-12
    assert np.abs(velocity).max() < 1e-9
    assert np.abs(effort).max() < 1e-9
