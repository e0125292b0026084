"""The controller on a stock ros2_control chain over DDS: tdc_plant_sim with ``interface:
ros2_control`` publishes /joint_states as joint_state_broadcaster (NaN for the interfaces a
joint lacks) and takes Float64MultiArray on /effort_controller/commands as
JointGroupEffortController (applied at the next update: one period of delay)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray
from support.ros import CONFIG, Client, Processes, module_ros_env, values

from tdc_control.analysis.closed_loop import ClosedLoop, loop_spec_from_params
from tdc_control.analysis.linear_plant import linearise
from tdc_control.commands.live_run import run_live
from tdc_control.latency.model import LatencyModel
from tdc_control.laws import build_law
from tdc_control.metrics.run import CHATTER_LIMIT_SHARE, run_metrics
from tdc_control.ros.input import DedicatedSubscription
from tdc_control.ros.processes import executable
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import simulate
from tdc_plant_sim import build_plant

__all__ = ['module_ros_env']
pytestmark = pytest.mark.ros

# Float64MultiArray commands carry no stamp: in lockstep the plant takes the first command
# after a state as its answer, so a state re-sent while its answer is on the way (a loaded
# host) would pair the re-sent state's answer with the next state. Re-sent only after 2 s.
CHAIN = {'interface': 'ros2_control'}
LOCKSTEP_CHAIN = {**CHAIN, 'lockstep_timeout': 2.0}
REMAP = ['effort_commands:=/effort_controller/commands']
ALIGNED = {'command_type': 'float64_multi_array', 'tde_effort': 'aligned', 'loop_delay': 0.001}
COMMANDED = {'command_type': 'float64_multi_array', 'tde_effort': 'commanded'}


def _configs(overrides):
    c, p = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    c.update(overrides)
    return c, p


def _radius(controller, plant_params, latency_s=0.001) -> float:
    """ρ of the linearised loop on the chain: the configured estimate, the plant's latency
    ``latency_s`` (one period: every answer before the next update)."""
    plant = build_plant(plant_params)
    law = build_law(controller, plant.n_joints)
    spec = loop_spec_from_params(law, controller, latency_s)
    return ClosedLoop(linearise(plant, [0.0]), spec).radius()


def test_lockstep_on_the_chain_equals_tdc_sim_ros2_control_bit_for_bit(module_ros_env):
    live = run_live(CONFIG / 'tdcim.yaml', CONFIG / 'arm_1dof.yaml', 1.0, env=module_ros_env,
                    controller_overrides=ALIGNED, plant_overrides=LOCKSTEP_CHAIN,
                    controller_remaps=REMAP)
    c, p = _configs(ALIGNED)
    reference = simulate(c, p, 1.0, latency=LatencyModel.parse('ros2_control'))
    assert len(live.result.time_s) == len(reference.time_s) == 1000
    assert np.array_equal(live.result.effort, reference.effort)
    assert np.array_equal(live.result.position, reference.position)
    assert np.abs(reference.effort).max() > 5.0            # a real run
    assert 'each command applied at the next update' in live.logs['plant']


def test_lockstep_joint_without_effort_interface_answers_every_state(module_ros_env):
    """The broadcaster sends effort NaN and velocity NaN (no such interfaces): the aligned
    estimate reads neither, so every state is answered."""
    bare = {**LOCKSTEP_CHAIN, 'ros2_control.without_effort': ['joint1'],
            'ros2_control.without_velocity': ['joint1']}
    live = run_live(CONFIG / 'tdcim.yaml', CONFIG / 'arm_1dof.yaml', 1.0, env=module_ros_env,
                    controller_overrides=ALIGNED, plant_overrides=bare,
                    controller_remaps=REMAP)
    assert len(live.result.time_s) == 1000                 # 100 % of the states answered
    assert 'rejected' not in live.logs['controller']
    assert 'effort [False]' in live.logs['plant']
    c, p = _configs(ALIGNED)
    reference = simulate(c, p, 1.0, latency=LatencyModel.parse('ros2_control'))
    # the controller starts from τ(k−1) = 0 (no effort state to read) where the simulation
    # starts from the holding effort: a start transient, then the same tracking
    rms_live = float(np.sqrt(np.mean(live.result.error**2)))
    rms_sim = float(np.sqrt(np.mean(reference.error**2)))
    print(f'chain without effort interface: RMS {rms_live:.4g} rad, sim {rms_sim:.4g} rad')
    assert rms_live <= 2.0 * rms_sim + 1e-3


# ---------------------------------------------------------------- real time
# set up as the real-time test of the plant node does (test/test_ros_realtime.py)
NO_IDLE = {'cpu_dma_latency': 0}
PLANT_RT = {'thread_priority': 50, 'cpu_affinity': [0], **NO_IDLE}
CONTROLLER_RT = {'thread_priority': 50, 'cpu_affinity': [1], **NO_IDLE}
REALTIME = {'mode': 'realtime', 'command_timeout': 0.1, 'wait_for_subscribers': 1}
DURATION_S = 4.0
# Chatter is the loop between the torque limits. With commanded the linear loop is unstable
# at one period and more (ρ > 1 at every M̄): it saturates a large part of the run (31–58 %
# in the emulated chain). With aligned it is stable at exactly one period, but only
# just (critical latency 1.04 ms at M̄ 0.5): a state answered after the next update waits
# two periods. The plant counts those updates; the run's mean delay L·(1 + that fraction)
# is what the analysis is asked about (the mean latency predicts a live loop to first
# order, tdc_control.latency.check_latency), and the run must do what it predicts:
# clean (saturated < 3 %) when stable, chattering when not. Within ±0.03 of ρ = 1 only the
# ordering is asked (aligned saturates less than commanded): the delay is one period or two
# at random, and the mean delay's ρ is a first-order model of that loop; measured on a
# loaded host, 13 % of the updates held (ρ 1.016 at the mean) tracked clean (1.0 %
# saturated).
CHATTER_SATURATED = 0.10
CLEAN_SATURATED = 0.03
EDGE = 0.03


def _realtime_run(env, tmp_path: Path, controller: dict) -> tuple[dict[str, str], np.ndarray]:
    """The controller's diagnostics and the plant's counts of one real-time run on the chain,
    and the commands as sent (best effort, bytes kept as they come: a listener that cannot
    slow the controller's reliable writer down)."""
    procs = Processes(env, tmp_path)
    client = Client(env, record=())
    sent: list[bytes] = []
    listener = DedicatedSubscription(
        client.node, Float64MultiArray, '/effort_controller/commands', sent.append,
        QoSProfile(depth=10_000, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
    try:
        procs.start('controller', 'tdc_controller', [CONFIG / 'tdcim.yaml'],
                    {**controller, **CONTROLLER_RT},
                    command=[executable('tdc_controller'), '--ros-args', '-r', REMAP[0], '--'])
        assert client.spin_until(
            lambda: client.node.count_publishers('/effort_controller/commands') > 0, 30.0), \
            procs.log('controller')
        procs.start('plant', 'tdc_plant_sim', [CONFIG / 'arm_1dof.yaml'],
                    {**REALTIME, **PLANT_RT, **CHAIN, 'duration': DURATION_S})
        assert procs.wait('plant', 60.0) == 0, procs.log('plant')
        client.spin_for(1.2)                       # one more controller diagnostics message
        status = client.latest_diagnostic('tdc_controller')
    finally:
        listener.close()
        client.close()
        procs.kill_all()
    diag = values(status)
    done = re.search(r'answered (\d+)/(\d+)', procs.log('plant'))
    diag['plant_states'] = done.group(2) if done else '0'
    held = re.search(r'held_updates (\d+)', procs.log('plant'))
    diag['held_updates'] = held.group(1) if held else '-1'
    efforts = np.array([deserialize_message(data, Float64MultiArray).data for data in sent])
    return diag, efforts.reshape(len(sent), -1)


def _effort_hf_rms(efforts: np.ndarray) -> float:
    """The chatter figure of tdc_control.metrics.run: the RMS of the commands above 5 Hz after
    the settling window, on the update grid (one command per update, L apart)."""
    time_s = 0.001 * np.arange(len(efforts))
    metrics = run_metrics(time_s, np.zeros_like(efforts), efforts, ['joint1'])
    return metrics.effort_hf_rms[0]


def test_realtime_chain_aligned_tracks_commanded_chatters_as_analysed(module_ros_env,
                                                                       tmp_path: Path):
    c_aligned, p = _configs(ALIGNED)
    c_commanded, _ = _configs(COMMANDED)
    assert _radius(c_aligned, p) < 1.0 < _radius(c_commanded, p)       # one period
    delay_free = simulate(_configs({})[0], p, DURATION_S)
    rms_free = float(np.sqrt(np.mean(delay_free.error**2)))
    figures = {}
    for name, controller in (('aligned', ALIGNED), ('commanded', COMMANDED)):
        (tmp_path / name).mkdir()
        diag, efforts = _realtime_run(module_ros_env, tmp_path / name, controller)
        ticks = int(diag['run_ticks'])
        assert ticks >= 0.5 * DURATION_S / 0.001, diag           # a run, not a few ticks
        assert len(efforts) >= 0.5 * ticks, (len(efforts), diag)  # the listener heard it
        held = int(diag['held_updates']) / int(diag['plant_states'])
        assert 0.0 <= held <= 1.0, diag
        figures[name] = (int(diag['saturated_ticks']) / ticks,
                         float(diag['run_rms_error_rad']), ticks, held,
                         _radius(_configs(controller)[0], p, 0.001 * (1.0 + held)),
                         _effort_hf_rms(efforts))
    limit = float(c_aligned['effort_limit'][0])                        # |τ| limit, N·m
    for name, (saturated, rms, ticks, held, radius, hf_rms) in figures.items():
        print(f'ros2_control chain, real time 1 kHz, TDCIM M̄ 0.5, {name}: {ticks} ticks, '
              f'saturated {100 * saturated:.1f} %, effort above 5 Hz {hf_rms:.3g} N·m RMS '
              f'({100 * hf_rms / limit:.2f} % of the limit), RMS {rms:.4g} rad '
              f'(delay-free sim {rms_free:.4g} rad); updates without a new command '
              f'{100 * held:.2f} %, mean delay {1 + held:.3f} L: analysed ρ {radius:.4f}')
    saturated, _, _, _, radius, hf_rms = figures['commanded']
    assert radius > 1.0 and saturated > CHATTER_SATURATED, figures
    assert hf_rms > CHATTER_LIMIT_SHARE * limit, figures                 # it chatters
    saturated, rms, _, _, radius, hf_rms = figures['aligned']
    assert saturated < figures['commanded'][0], figures
    assert hf_rms < figures['commanded'][5], figures
    if radius < 1.0 - EDGE:
        # no chatter, and the trajectory within 2 mrad RMS of the delay-free run's: both
        # follow the same θ_d, so RMS(θ − θ_free) ≤ RMS(e) + RMS(e_free)
        assert saturated < CLEAN_SATURATED, figures
        assert hf_rms < CHATTER_LIMIT_SHARE * limit, figures
        assert rms + rms_free < 2e-3, figures
    elif radius > 1.0 + EDGE:
        assert saturated > CLEAN_SATURATED, figures
