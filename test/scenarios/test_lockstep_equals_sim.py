"""Lockstep over DDS: plant and controller processes reproduce the in-process simulation,
switch laws and gains at run time bumplessly, and follow topic / trajectory references."""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from builtin_interfaces.msg import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import JointState
from support.ros import CONFIG, Client, Processes, module_ros_env
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

from tdc_control.commands.live_run import compare, run_live
from tdc_control.latency.from_bag import bag_delays
from tdc_control.latency.model import LatencyModel
from tdc_control.reference.generators import Reference
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import SimResult, simulate

__all__ = ['module_ros_env']
pytestmark = pytest.mark.ros


def offline(controller: str, plant: str, duration: float) -> SimResult:
    c, p = load_configs(str(CONFIG / controller), str(CONFIG / plant))
    return simulate(c, p, duration)


def test_tdcim_on_the_arm_reproduces_tdc_sim(module_ros_env: dict[str, str]) -> None:
    live = run_live(CONFIG / 'tdcim.yaml', CONFIG / 'arm_1dof.yaml', 2.0, env=module_ros_env)
    reference = offline('tdcim.yaml', 'arm_1dof.yaml', 2.0)
    assert len(live.result.time_s) == len(reference.time_s) == 2000
    np.testing.assert_allclose(live.result.time_s, reference.time_s, atol=1e-12, rtol=0)
    assert compare(live.result, reference) <= 1e-9
    np.testing.assert_allclose(live.result.position, reference.position, atol=1e-12, rtol=0)
    assert np.abs(reference.effort).max() > 5.0           # a real run, not a trivial one



@pytest.mark.parametrize('latency', ['0.0003', 'uniform:0.0002:0.0013'])
def test_lockstep_with_latency_reproduces_tdc_sim_latency(module_ros_env: dict[str, str],
                                                          latency: str, tmp_path: Path) -> None:
    """The plant's ``latency``: each command applied that long after its state
    (within the period, or over a period later), the previous one held until then, the state
    reporting the period-mean effort — exactly what ``tdc sim --latency`` runs. The plant's
    records of when each took effect (applied_commands, recorded) are the run's."""
    live = run_live(CONFIG / 'tdcim.yaml', CONFIG / 'arm_1dof.yaml', 1.0, env=module_ros_env,
                    plant_overrides={'latency': latency, 'latency_seed': 7},
                    bag=tmp_path / 'bag')
    c, p = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    reference = simulate(c, p, 1.0, latency=LatencyModel.parse(latency, 7))
    assert len(live.result.time_s) == len(reference.time_s) == 1000
    assert np.array_equal(live.result.effort, reference.effort)
    assert np.array_equal(live.result.position, reference.position)
    # the delay is felt: the reported effort is no longer the command of the period before
    plain = simulate(c, p, 1.0)
    assert not np.array_equal(reference.applied_effort, plain.applied_effort)
    assert np.abs(reference.applied_effort[1:] - reference.effort[:-1]).max() > 1e-3
    assert reference.command_applied_s is not None
    expected = {k * 1_000_000: round(at_s * 1e9)
                for k, at_s in enumerate(reference.command_applied_s.tolist())
                if math.isfinite(at_s)}
    stamps, delays, _ = bag_delays(str(tmp_path / 'bag'))
    recorded = {s: s + round(d * 1e9) for s, d in zip(stamps.tolist(), delays.tolist())}
    assert len(recorded) >= len(expected) - 3          # (the last period's: never published)
    assert all(expected[s] == at for s, at in recorded.items())

def test_filtered_tdc_on_the_azimuth_stage_reproduces_tdc_sim(
        module_ros_env: dict[str, str]) -> None:
    live = run_live(CONFIG / 'filtered_tdc.yaml', CONFIG / 'azimuth_stage.yaml', 2.0,
                    env=module_ros_env)
    reference = offline('filtered_tdc.yaml', 'azimuth_stage.yaml', 2.0)
    assert len(live.result.time_s) == 2000
    assert compare(live.result, reference) <= 1e-9
    assert np.abs(reference.effort).max() > 1.0


def spikes(effort: np.ndarray, at: int, window: int = 100) -> tuple[float, float]:
    """(|Δτ| at tick ``at``, largest |Δτ| of the ``window`` ticks before)."""
    steps = np.abs(np.diff(effort, axis=0)).max(axis=1)
    return float(steps[at - 1]), float(steps[at - 1 - window:at - 1].max())


def test_runtime_law_and_gain_switching_is_bumpless(module_ros_env: dict[str, str],
                                                   tmp_path: Path) -> None:
    procs = Processes(module_ros_env, tmp_path)
    client = Client(module_ros_env)
    try:
        procs.start('controller', 'tdc_controller', [CONFIG / 'tdcim.yaml'])
        assert client.spin_until(lambda: client.state_sub.get_publisher_count() > 0, 30.0)
        procs.start('plant', 'tdc_plant_sim', [CONFIG / 'arm_1dof.yaml'],
                    {'mode': 'lockstep', 'duration': 0.0, 'wait_for_subscribers': 2})
        assert client.spin_until(lambda: len(client.states) > 300, 30.0), procs.log('plant')
        changes: list[dict[str, Any]] = [
            {'law': 'ipid'},
            {'k_p': [150.0], 'k_d': [25.0]},
            # filtered TDC on the arm: b̂ = 1/M̄ (effective, see config/filtered_tdc.yaml:
            # the tde_loop placement triples it), ω_r, ζ_r as K_P = 100, K_D = 20
            {'law': 'filtered_tdc', 'b_hat': [2.0 / 3.0], 'omega_r': [10.0],
             'zeta_r': [1.0], 'state_feedback.k_p': [0.0], 'state_feedback.k_d': [0.0]},
            {'law': 'tdcim', 'k_p': [100.0], 'k_d': [20.0]},
        ]
        for change in changes:
            start = len(client.states)
            results = client.set_parameters(change)
            assert all(r.successful for r in results), [r.reason for r in results]
            assert client.spin_until(lambda: len(client.states) > start + 250, 20.0)
        rejected = client.set_parameters({'k_d': [-5.0]})[0]
        assert not rejected.successful and 'k_d' in rejected.reason and '-5.0' in rejected.reason
        count = len(client.states)
        assert client.spin_until(lambda: len(client.states) > count + 100, 10.0)  # goes on
        log = procs.log('controller')
    finally:
        client.close()
        procs.kill_all()
    applied = [float(s) for s in re.findall(r'configuration applied at stamp ([0-9.]+) s', log)]
    assert len(applied) == len(changes), log
    stamps = np.array([s['stamp'][0] for s in client.states])
    effort = np.array([s['effort'] for s in client.states])
    order = np.argsort(stamps)
    stamps, effort = stamps[order], effort[order]
    assert np.all(np.diff(stamps) > 0), 'a tick recorded twice or out of order'
    # Lockstep is deterministic: the live run equals an in-process run that applies the same
    # changes at the same ticks, restoring each new law from the old law's history().
    c, p = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    ticks = [int(round(stamp / 1e-3)) for stamp in applied]
    replay = replay_with_switches(c, p, dict(zip(ticks, changes)), len(stamps))
    assert np.abs(replay - effort).max() <= 1e-9
    reference = Reference.from_params(c, 1)
    law = 'tdcim'
    for at, change in zip(ticks, changes):
        step, before = spikes(effort, at)
        new_law = change.get('law', law)
        if new_law == 'filtered_tdc':
            # Filtered TDC (001-eq. 9) has no reference feed-forward: its target
            # acceleration lacks θ̈_d + 2ζ_r·ω_r·θ̇_d, which TDCIM's has. That difference
            # (times M̄ = 0.5) is a change of law, not a bump of lost state.
            r = reference.sample(at * 1e-3)
            allowance = float(np.abs(0.5 * (r.acceleration + 20.0 * r.velocity)).max())
            assert step <= 3.0 * before + allowance, (at, change, step, before, allowance)
        elif law == 'filtered_tdc':
            # Back to TDCIM: its θ̇_δ = e/L (000-eq. 18) meets the larger tracking error the
            # filtered TDC left (no feed-forward), M̄·K_D·e/L; no history can hide that. The
            # replay above shows it is the law's answer to the state, not lost state.
            pass
        else:
            assert step <= 3.0 * before, (at, change, step, before)
        law = new_law


def replay_with_switches(controller: dict[str, Any], plant_params: dict[str, Any],
                         changes: dict[int, dict[str, Any]], ticks: int) -> np.ndarray:
    """The in-process loop (as tdc_control.sim) with configuration changes at given ticks."""
    from tdc_control.laws import build_law
    from tdc_plant_sim import build_plant
    config = dict(controller)
    plant, law = build_plant(plant_params), build_law(config, 1)
    reference = Reference.from_params(config, 1)
    times = np.arange(ticks) * 1e-3
    ref_pos, ref_vel, ref_acc = reference.sample_many(times)
    plant.reset(ref_pos[0])
    law.reset(plant.measure().position, plant.holding_effort(ref_pos[0]))
    effort = np.empty((ticks, 1))
    for k in range(ticks):
        if k in changes:
            config.update(changes[k])
            new = build_law(config, 1)
            new.restore(law.history())
            law = new
        m = plant.measure()
        effort[k] = law.step(ref_pos[k], m.position, ref_vel[k], ref_acc[k], m.effort)
        plant.step(effort[k], 1e-3)
    return effort


def smoothness(result: SimResult) -> float:
    return float(np.abs(np.diff(result.effort, axis=0)).max())


def check_like_generator(live: SimResult, generator: SimResult) -> None:
    """Tracks like the built-in generator and no torque spike (tick-to-tick)."""
    assert len(live.time_s) == len(generator.time_s)
    scale = np.abs(generator.effort).max()
    assert np.abs(live.effort - generator.effort).max() <= 0.05 * scale
    assert smoothness(live) <= 1.5 * smoothness(generator)
    rms = np.sqrt(np.mean(live.error**2))
    assert rms <= 1.5 * np.sqrt(np.mean(generator.error**2))


def publish_when_matched(topic: str, msg_type: Any, messages: list[Any]
                         ) -> Callable[[Any], None]:
    def prepare(collector: Any) -> None:
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
        publisher = collector.node.create_publisher(msg_type, topic, qos)
        assert collector.spin_until(lambda: publisher.get_subscription_count() > 0, 20.0)
        collector.spin_until(lambda: False, 0.3)
        for msg in messages:
            publisher.publish(msg)
        collector.spin_until(lambda: False, 0.5)
    return prepare


def set_stamp(msg: Any, seconds: float) -> None:
    ns = int(round(seconds * 1e9))
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)


def test_topic_reference_stream_out_of_step_tracks_without_spikes(
        module_ros_env: dict[str, str]) -> None:
    c, _ = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    reference = Reference.from_params(c, 1)
    messages = []
    for i in range(-1, 215):                  # 100 Hz, 3.7 ms out of step with the ticks
        t = 0.0037 + 0.01 * i
        sample = reference.sample(t)
        msg = JointState(name=['joint1'], position=sample.position.tolist(),
                         velocity=sample.velocity.tolist())
        set_stamp(msg, t)
        messages.append(msg)
    live = run_live(CONFIG / 'tdcim.yaml', CONFIG / 'arm_1dof.yaml', 2.0, env=module_ros_env,
                    controller_overrides={'reference.mode': 'topic'},
                    prepare=publish_when_matched('/tdc_controller/reference', JointState,
                                                 messages))
    check_like_generator(live.result, offline('tdcim.yaml', 'arm_1dof.yaml', 2.0))


def test_joint_trajectory_reference_tracks_without_spikes(
        module_ros_env: dict[str, str]) -> None:
    c, _ = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    reference = Reference.from_params(c, 1)
    trajectory = JointTrajectory(joint_names=['joint1'])   # zero stamp: start "now"
    for i in range(22):                       # a point every 0.1 s: quintic segments
        t = 0.1 * i
        sample = reference.sample(t)
        sec, nanosec = divmod(int(round(t * 1e9)), 1_000_000_000)
        trajectory.points.append(JointTrajectoryPoint(
            positions=sample.position.tolist(), velocities=sample.velocity.tolist(),
            accelerations=sample.acceleration.tolist(),
            time_from_start=Duration(sec=sec, nanosec=nanosec)))
    live = run_live(CONFIG / 'tdcim.yaml', CONFIG / 'arm_1dof.yaml', 2.0, env=module_ros_env,
                    # the last point (2.1 s, after the run) is still moving: refused by
                    # joint_trajectory_controller's default, as by the node's
                    controller_overrides={'reference.mode': 'trajectory',
                                          'allow_nonzero_velocity_at_trajectory_end': True},
                    prepare=publish_when_matched('/tdc_controller/joint_trajectory',
                                                 JointTrajectory, [trajectory]))
    check_like_generator(live.result, offline('tdcim.yaml', 'arm_1dof.yaml', 2.0))
