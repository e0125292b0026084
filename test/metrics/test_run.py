"""Metrics that catch a bad run (tdc_control.metrics.run) and `tdc sim`'s events and start."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from tdc_control import cli
from tdc_control.metrics.run import CHATTER_LIMIT_SHARE, run_metrics
from tdc_control.params import ConfigError
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import Event, SimResult, simulate
from tdc_plant_sim import build_plant

CONFIG = Path(__file__).resolve().parents[2] / 'config'
# TDCIM on the 2-link arm with M̄ far above its stable edge (tdc tune: ~[0.06, 0.005]):
# the effort chatters between the torque limits.
CHATTERING = ['m_bar=[0.15, 0.012]']


def run(controller: str, plant: str, overrides: list[str], duration: float,
        events: list[Event] | None = None) -> SimResult:
    c, p = load_configs(str(CONFIG / controller), str(CONFIG / plant), overrides)
    return simulate(c, p, duration, events or [])


def fft_peak_hz(effort: np.ndarray, period: float, above_hz: float) -> float:
    """The largest bin of a plain FFT of the mean-removed trace above ``above_hz``."""
    spectrum = np.abs(np.fft.rfft(effort - effort.mean()))
    freqs = np.fft.rfftfreq(len(effort), period)
    band = freqs > above_hz
    return float(freqs[band][np.argmax(spectrum[band])])


def test_a_chattering_run_is_flagged_at_its_fft_frequency() -> None:
    result = run('tdcim_arm_2link.yaml', 'arm_2link.yaml', CHATTERING, 2.0)
    assert not result.diverged
    metrics = result.metrics()
    settled = result.time_s >= 0.2
    for j in range(2):
        assert metrics.chatter[j]
        independent = fft_peak_hz(result.effort[settled, j], result.sample_period, 5.0)
        assert abs(metrics.oscillation_hz[j] - independent) <= 0.1 * independent, (
            metrics.oscillation_hz[j], independent)
        assert metrics.effort_hf_rms[j] > CHATTER_LIMIT_SHARE * [100.0, 50.0][j]
    # the RMS error alone hides it: a few mrad
    assert max(result.summary()['rms_error_rad']) < 0.01
    assert any('CHATTER' in line for line in metrics.warnings())


def test_the_paper_runs_are_clean() -> None:
    for controller, plant in (('tdcim.yaml', 'arm_1dof.yaml'),
                              ('tdcim_arm_2link.yaml', 'arm_2link.yaml'),
                              ('tdcim_arm6.yaml', 'arm6.yaml')):
        metrics = run(controller, plant, [], 3.0).metrics()
        assert not any(metrics.chatter), (controller, metrics)
        assert metrics.saturated_fraction == [0.0] * len(metrics.joints)
        assert metrics.warnings() == []


def test_a_run_held_at_the_limit_is_saturated() -> None:
    result = run('tdcim.yaml', 'arm_1dof.yaml', ['effort_limit=[12.0]'], 3.0)
    metrics = result.metrics()
    assert metrics.saturated_fraction[0] > 0.2
    assert not metrics.chatter[0]                       # held, not oscillating
    assert metrics.warnings() == [
        f'joint1: SATURATED {100 * metrics.saturated_fraction[0]:.0f} % of the time']
    # without the law's flags the limit tells: the same fraction
    again = run_metrics(result.time_s, result.error, result.effort, ['joint1'], 12.0)
    assert again.saturated_fraction == metrics.saturated_fraction


def test_the_settling_window_separates_the_start_transient() -> None:
    # The plant starts 0.2 rad away from θ_d(0): the error maximum of the whole run is the
    # start, the one after settling is the tracking.
    result = run('tdcim.yaml', 'arm_1dof.yaml', ['initial_position=0.2'], 3.0)
    metrics = result.metrics(settle_s=1.0)
    assert metrics.max_error_rad[0] == pytest.approx(0.2, rel=1e-12)
    assert metrics.max_error_after_settle_rad[0] < 0.01
    assert metrics.max_abs_effort[0] > metrics.max_abs_effort_after_settle[0]


def test_synthetic_signals() -> None:
    period = 1e-3
    t = np.arange(3000) * period
    slow = 10.0 * np.sin(2 * np.pi * 0.3 * t)
    fast = 2.0 * np.sin(2 * np.pi * 37.3 * t)
    effort = np.column_stack([slow, slow + fast])
    # 1.41 RMS above 5 Hz: over 5 % of a 20 N·m limit, under 25 % of the ~7.6 RMS below
    metrics = run_metrics(t, np.zeros_like(effort), effort, ['a', 'b'], [20.0, 20.0])
    assert metrics.chatter == [False, True]
    assert metrics.oscillation_hz[1] == pytest.approx(37.3, rel=0.01)
    assert metrics.effort_hf_rms[1] == pytest.approx(2.0 / math.sqrt(2.0), rel=0.02)
    assert metrics.effort_lf_rms[1] == pytest.approx(np.sqrt(np.mean(slow[t >= 0.2]**2)),
                                                     rel=0.02)
    assert metrics.effort_hf_rms[0] < 1e-3
    # no limit: saturation unknown (NaN); chatter from the low-frequency share alone
    unknown = run_metrics(t, np.zeros_like(effort), effort, ['a', 'b'])
    assert all(math.isnan(v) for v in unknown.saturated_fraction)
    assert unknown.chatter == [False, False]
    louder = np.column_stack([slow, slow + 1.5 * fast])      # 30 % of the low part
    assert run_metrics(t, np.zeros_like(effort), louder, ['a', 'b']).chatter == [False, True]
    # too short for the filter: no verdict
    short = run_metrics(t[:20], np.zeros((20, 2)), effort[:20], ['a', 'b'], 1.0)
    assert short.chatter == [False, False] and math.isnan(short.effort_hf_rms[0])
    with pytest.raises(ValueError, match='settle'):
        run_metrics(t, effort, effort, ['a', 'b'], settle_s=-1.0)


def test_tdc_sim_prints_the_metrics(capsys) -> None:
    args = ['sim', '--controller', str(CONFIG / 'tdcim_arm_2link.yaml'), '--plant',
            str(CONFIG / 'arm_2link.yaml'), '--duration', '1', '--set', CHATTERING[0]]
    assert cli.main([*args, '--json', '--settle', '0.3', '--hf-cutoff', '8']) == 0
    summary = json.loads(capsys.readouterr().out)
    metrics = summary['metrics']
    assert metrics['settle_s'] == 0.3 and metrics['cutoff_hz'] == 8.0
    assert metrics['chatter'] == [True, True] and metrics['saturated_fraction'][0] > 0.05
    assert summary['warnings'][0].startswith('joint1: CHATTER at ')
    assert cli.main(args) == 0
    text = capsys.readouterr().out
    assert 'joint1: CHATTER at' in text and 'SATURATED' in text
    assert cli.main(args[:-2]) == 0                     # the configured M̄: clean
    assert 'CHATTER' not in capsys.readouterr().out


# ------------------------------------------------------------------ start and events
def test_tdc_sim_starts_from_the_plants_initial_position() -> None:
    result = run('tdcim.yaml', 'arm_1dof.yaml', ['initial_position=0.1'], 0.5)
    assert result.position[0, 0] == 0.1 and result.reference[0, 0] == 0.0
    arm = build_plant({'model': 'arm_1dof', 'initial_position': 0.1})
    assert result.applied_effort is not None
    assert result.applied_effort[0, 0] == arm.measure().effort[0]    # held there
    assert abs(result.error[-1, 0]) < 0.02                            # and it converges


def test_events_change_the_plant_and_the_controller_at_their_tick() -> None:
    base = run('tdcim_arm_2link.yaml', 'arm_2link.yaml', [], 2.0)
    changed = run('tdcim_arm_2link.yaml', 'arm_2link.yaml', [], 2.0,
                  [Event.parse('1.5:payload=3.0')])
    # identical up to tick 1500; the payload acts on the step from 1500 to 1501
    assert np.array_equal(base.position[:1501], changed.position[:1501])
    assert not np.array_equal(base.position[1502], changed.position[1502])
    assert changed.meta['events'] == [{'time_s': 1.5, 'name': 'payload', 'value': 3.0}]
    gain = run('tdcim_arm_2link.yaml', 'arm_2link.yaml', [], 2.0,
               [Event.parse('1.0005:k_d=[15.0, 15.0]')])      # the next tick: 1001
    assert np.array_equal(base.effort[:1001], gain.effort[:1001])
    assert not np.array_equal(base.effort[1001], gain.effort[1001])


def test_bad_events_are_refused_naming_the_event() -> None:
    with pytest.raises(ConfigError, match=r"--event 'payload=3': expected T:NAME=VALUE"):
        Event.parse('payload=3')
    with pytest.raises(ConfigError, match='T >= 0'):
        Event.parse('-1:payload=3')
    cases = [('0.5:mass=3', r'--event 0\.5:mass.*run-time: payload'),
             ('0.5:payload=-1', r'--event 0\.5:payload.*payload'),
             ('0.5:k_d=[-5.0]', r'--event 0\.5:k_d.*k_d'),
             ('0.5:sample_period=0.002', r'--event 0\.5:sample_period: not a controller'),
             ('5:payload=1', r'after the run')]
    for text, message in cases:
        with pytest.raises(ValueError, match=message):
            run('tdcim_arm_2link.yaml', 'arm_2link.yaml', [], 1.0, [Event.parse(text)])
