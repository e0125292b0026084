"""The controller against the plant's test-only fault injection over DDS
(``faults.drop``, ``faults.duplicate``, ``faults.reorder``, ``faults.delay``, seeded).

- lockstep through 5 % lost, 5 % duplicated, 5 % reordered states: every lost state is
  re-sent, every duplicate answered with the same command and not stepped twice, so the run
  is still ``tdc sim`` bit for bit;
- real time through 5 % lost states: skipped samples, no fault, the tracking of a run
  without losses (a ratio within the same test);
- a burst (every state lost for a second, at run time): the controller faults
  (``state_timeout``), and recovers when the states come back; the answers to one stamp are
  never different.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.ros import CONFIG, Client, Processes, module_ros_env, stamp_ns, values

from tdc_control.commands.live_run import compare, run_live
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import simulate

__all__ = ['module_ros_env']
pytestmark = pytest.mark.ros

FAULTS = {'faults.drop': 0.05, 'faults.duplicate': 0.05, 'faults.reorder': 0.05,
          'faults.delay': 0.0002, 'faults.seed': 16, 'lockstep_timeout': 0.005}


def test_lockstep_through_lost_duplicated_reordered_states_is_still_tdc_sim(
        module_ros_env: dict[str, str], tmp_path: Path) -> None:
    live = run_live(CONFIG / 'tdcim.yaml', CONFIG / 'arm_1dof.yaml', 1.5, env=module_ros_env,
                    plant_overrides=FAULTS, log_dir=tmp_path)
    c, p = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    reference = simulate(c, p, 1.5)
    assert len(live.result.time_s) == len(reference.time_s) == 1500
    assert compare(live.result, reference) <= 1e-9
    plant_log = (tmp_path / 'plant.log').read_text()
    assert 'TEST ONLY fault injection' in plant_log
    # the faults happened: at 5 % of ~1500 states, each kind dozens of times
    republished = int(plant_log.split('republished ')[1].split(',')[0])
    assert republished >= 30, plant_log[-500:]                # the lost ones were re-sent


def test_a_burst_of_lost_states_faults_and_recovers(module_ros_env: dict[str, str],
                                                    tmp_path: Path) -> None:
    procs = Processes(module_ros_env, tmp_path)
    client = Client(module_ros_env, controller='/tdc_plant_sim', record=('commands',))
    try:
        procs.start('controller', 'tdc_controller', [CONFIG / 'tdcim.yaml'],
                    {'state_timeout': 0.3})
        assert client.spin_until(lambda: client.command_sub.get_publisher_count() > 0, 30.0)
        procs.start('plant', 'tdc_plant_sim', [CONFIG / 'arm_1dof.yaml'],
                    {'mode': 'lockstep', 'duration': 0.0, 'wait_for_subscribers': 1,
                     **FAULTS, 'faults.drop': 0.05})
        assert client.spin_until(lambda: len(client.commands) > 500, 60.0), procs.log('plant')
        result = client.set_parameters({'faults.drop': 1.0})       # the burst
        assert all(r.successful for r in result), [r.reason for r in result]
        client.spin_for(1.0)
        during = len(client.commands)
        client.spin_for(0.3)
        assert len(client.commands) - during <= 1          # nothing reaches the controller
        status = client.latest_diagnostic('tdc_controller')
        assert values(status)['state'] == 'fault', values(status)
        assert int(values(status)['fault.state_timeout']) >= 1
        result = client.set_parameters({'faults.drop': 0.05})      # back
        assert all(r.successful for r in result)
        after = len(client.commands)
        assert client.spin_until(lambda: len(client.commands) > after + 300, 30.0)
        client.spin_for(1.2)
        status = client.latest_diagnostic('tdc_controller')
        assert values(status)['state'] == 'running', values(status)
        assert 'samples resumed after fault' in procs.log('controller')
        rejected = client.set_parameters({'faults.drop': 2.0})[0]
        assert not rejected.successful and 'faults.drop' in rejected.reason
    finally:
        client.close()
        procs.kill_all()
    efforts = np.array([c.effort for c in client.commands])
    assert np.isfinite(efforts).all()
    # the answers to one stamp (a duplicate, a re-send) are never different
    answers: dict[int, list[float]] = {}
    for command in client.commands:
        first = answers.setdefault(stamp_ns(command), list(command.effort))
        assert first == list(command.effort), stamp_ns(command)
    assert len(answers) < len(client.commands)            # there were duplicates


def realtime_run(env: dict[str, str], log_dir: Path, faults: dict[str, float],
                 controller: dict[str, float] | None = None) -> dict[str, str]:
    """3 s at 1 kHz wall clock (settings of test_ros_realtime, and ``controller``'s); the
    controller's last /diagnostics values."""
    from support.realtime_rig import CONTROLLER_RT, M_BAR, PLANT_RT, REALTIME
    log_dir.mkdir()
    procs = Processes(env, log_dir)
    client = Client(env, record=())
    try:
        procs.start('controller', 'tdc_controller', [CONFIG / 'tdcim.yaml'],
                    {'m_bar': M_BAR, **CONTROLLER_RT, **(controller or {})})
        assert client.spin_until(lambda: client.node.count_publishers('effort_commands') > 0,
                                 30.0)
        procs.start('plant', 'tdc_plant_sim', [CONFIG / 'arm_1dof.yaml'],
                    {**REALTIME, **PLANT_RT, 'duration': 3.0, **faults})
        assert procs.wait('plant', 60.0) == 0, procs.log('plant')
        client.spin_for(1.2)
        status = client.latest_diagnostic('tdc_controller')
    finally:
        client.close()
        procs.kill_all()
    return values(status)


def test_realtime_tracks_through_5_percent_lost_states(module_ros_env: dict[str, str],
                                                       tmp_path: Path) -> None:
    """Real time, 5 % of the states lost: each loss is a skipped sample (history
    re-initialised, counted, no fault) and the tracking stays that of the run without
    losses in the same test (a bounded ratio: this host's load moves both)."""
    # What a loss is, is the question here; not this host's stalls: a controller that loses
    # the CPU for 10 ms (the default max_stamp_gap, 10·L) finds its depth-1 input ten states
    # on, which is a gap (seen once in a fresh-clone CI run). 0.1 s keeps a lost state (a
    # step of 2–3 L) a skipped sample and takes a stall of the host for a gap only beyond it.
    gap = {'max_stamp_gap': 0.1}
    clean = realtime_run(module_ros_env, tmp_path / 'clean', {}, gap)
    lossy = realtime_run(module_ros_env, tmp_path / 'lossy',
                         {'faults.drop': 0.05, 'faults.seed': 16}, gap)
    ticks = int(lossy['run_ticks'])
    assert ticks > 2000, lossy
    assert int(lossy['skipped_samples']) >= 0.02 * ticks, lossy     # the losses were seen
    assert 'fault.stamp_gap' not in lossy, lossy                    # a loss is no gap
    rms_clean, rms_lossy = float(clean['run_rms_error_rad']), float(lossy['run_rms_error_rad'])
    print(f'realtime: RMS {rms_lossy:.3g} rad with 5 % lost states, {rms_clean:.3g} without '
          f'({rms_lossy / rms_clean:.2f}×); skipped {lossy["skipped_samples"]} of {ticks}')
    assert rms_lossy <= 3.0 * rms_clean + 1e-3, (lossy, clean)
