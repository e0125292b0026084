"""Paper 001, Fig. 6: 5° step responses with added mass 0, 95 g, 120 g (1-arcmin resolver).

The filtered TDC's overshoot, 2 % settling time and steady-state error stay within tight
bounds across the three inertias; the LQR with integral action, tuned to the same bandwidth
as the reference model on the nominal plant, degrades visibly as the inertia grows.
"""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest

from tdc_control.commands import sim as sim_command
from tdc_control.laws import build_law
from tdc_control.metrics.step import step_metrics
from tdc_control.params_files import load_params_file
from tdc_control.reference.generators import Reference
from tdc_control.sim.simulate import run_closed_loop
from tdc_plant_sim import build_plant
from tdc_plant_sim.azimuth_stage import ARCMIN_RAD, AzimuthStage

MASSES = (0.0, 0.095, 0.120)
STEP = math.radians(5.0)


def step_table(config: str, **overrides: object) -> dict[float, tuple[float, float, float, float]]:
    """{added mass: (overshoot %, settling s, sse of the measured angle, |final error| of the
    true angle)} for config/<config>.yaml on config/azimuth_stage.yaml, 2 s."""
    controller = {**load_params_file(f'config/{config}.yaml'), **overrides}
    plant_params = load_params_file('config/azimuth_stage.yaml')
    table = {}
    for mass in MASSES:
        plant = build_plant({**plant_params, 'added_mass': mass})
        assert isinstance(plant, AzimuthStage)
        law = build_law(controller, 1)
        result = run_closed_loop(law, plant, Reference.from_params(controller, 1), 2.0)
        metrics = step_metrics(result.time_s, result.reference, result.position)
        assert metrics is not None
        assert metrics.step_size_rad[0] == pytest.approx(STEP)
        table[mass] = (metrics.overshoot_pct[0], metrics.settling_time_s[0],
                       metrics.steady_state_error_rad[0], abs(plant.state[0] - STEP))
    return table


@pytest.fixture(scope='module')
def filtered_tdc() -> dict[float, tuple[float, float, float, float]]:
    return step_table('filtered_tdc')


@pytest.fixture(scope='module')
def lqr() -> dict[float, tuple[float, float, float, float]]:
    return step_table('lqr_integral')


def test_filtered_tdc_is_robust_to_the_added_inertia(filtered_tdc: dict) -> None:
    overshoot = [filtered_tdc[m][0] for m in MASSES]
    settling = [filtered_tdc[m][1] for m in MASSES]
    # The reference model (ω_r = 20, ζ_r = 1) settles to 2 % in 5.83/ω_r = 0.29 s and does
    # not overshoot; the loop follows it within one resolver count at every inertia.
    assert max(overshoot) <= 100.0 * ARCMIN_RAD / STEP + 1e-9      # ≤ one count (0.33 %)
    assert max(settling) - min(settling) < 0.01                     # spread < 10 ms
    assert all(0.28 < t < 0.36 for t in settling)


def test_lqr_tuned_to_the_same_bandwidth_degrades_with_inertia(lqr: dict,
                                                               filtered_tdc: dict) -> None:
    overshoot = [lqr[m][0] for m in MASSES]
    settling = [lqr[m][1] for m in MASSES]
    # nominal: comparable to the filtered TDC (same bandwidth) ...
    assert settling[0] == pytest.approx(filtered_tdc[0.0][1], abs=0.03)
    # ... then more oscillatory and slower with every added gram (Fig. 6(a))
    assert overshoot[0] < overshoot[1] < overshoot[2]
    assert overshoot[2] > overshoot[0] + 6.0
    assert settling[2] > 1.6 * settling[0]
    spread_lqr = max(settling) - min(settling)
    spread_tdc = max(filtered_tdc[m][1] for m in MASSES) - min(filtered_tdc[m][1] for m in MASSES)
    assert spread_lqr > 20 * spread_tdc


@pytest.mark.parametrize('config', ['filtered_tdc', 'lqr_integral'])
def test_steady_state_error_within_one_quantisation_step(config: str) -> None:
    table = step_table(config)
    for mass in MASSES:
        _, _, measured, true = table[mass]
        assert measured <= ARCMIN_RAD
        assert true <= ARCMIN_RAD


# ------------------------------------------------------------------ the metrics themselves
def second_order_step(zeta: float, omega: float, t: np.ndarray) -> np.ndarray:
    wd = omega * math.sqrt(1 - zeta**2)
    phi = math.acos(zeta)
    return 1 - np.exp(-zeta * omega * t) * np.sin(wd * t + phi) / math.sqrt(1 - zeta**2)


def test_metrics_of_an_analytic_second_order_response() -> None:
    zeta, omega, period = 0.5, 10.0, 1e-4
    t = np.arange(0.0, 3.0, period)
    t0 = 0.1
    reference = np.where(t >= t0, 2.0, 0.0)
    position = np.where(t >= t0, 2.0 * second_order_step(zeta, omega, t - t0), 0.0)
    m = step_metrics(t, reference[:, None], position[:, None])
    assert m is not None
    assert m.step_time_s == pytest.approx(t0, abs=period)
    assert m.overshoot_pct[0] == pytest.approx(
        100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=1e-4)
    # exact 2 % settling time: last time |e^{-ζωt} sin(...)|/√(1−ζ²) crosses 0.02
    envelope = np.abs(position / 2.0 - 1.0)[t >= t0]
    last = np.flatnonzero(envelope > 0.02)[-1]
    assert m.settling_time_s[0] == pytest.approx(t[t >= t0][last + 1] - t0, abs=1e-12)
    assert 0.75 < m.settling_time_s[0] < 0.85          # ≈ 4/(ζω) = 0.8 s
    assert m.steady_state_error_rad[0] < 1e-5            # e^{-ζω·2.6 s}·2 = 4.5e-6


def test_metrics_edge_cases() -> None:
    t = np.arange(100) * 0.01
    assert step_metrics(t, np.zeros((100, 1)), np.zeros((100, 1))) is None          # no step
    ramp = np.linspace(0, 1, 100)[:, None]
    assert step_metrics(t, ramp, ramp) is None                                     # no step
    reference = np.where(t >= 0.2, -1.0, 0.0)[:, None]
    never = np.zeros((100, 1))
    m = step_metrics(t, reference, never)
    assert m is not None
    assert math.isnan(m.settling_time_s[0])
    assert m.overshoot_pct[0] == 0.0
    assert m.steady_state_error_rad[0] == pytest.approx(1.0)
    undershoot = np.where(t >= 0.2, -1.1, 0.0)[:, None]                 # negative step, 10 %
    m = step_metrics(t, reference, np.where(t[:, None] >= 0.5, -1.0, undershoot))
    assert m is not None
    assert m.overshoot_pct[0] == pytest.approx(10.0)
    assert m.settling_time_s[0] == pytest.approx(0.3)


def test_tdc_sim_reports_step_metrics(capsys: pytest.CaptureFixture[str]) -> None:
    parser = argparse.ArgumentParser()
    sim_command.register(parser.add_subparsers())
    args = parser.parse_args(['sim', '--controller', 'config/lqr_integral.yaml', '--plant',
                              'config/azimuth_stage.yaml', '--duration', '2', '--set',
                              'added_mass=0.12', '--json'])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['overshoot_pct'][0] == pytest.approx(15.67, abs=0.1)
    assert out['settling_time_s'][0] == pytest.approx(0.613, abs=0.005)
    assert out['steady_state_error_rad'][0] <= ARCMIN_RAD
    args = parser.parse_args(['sim', '--controller', 'config/filtered_tdc.yaml', '--plant',
                              'config/azimuth_stage.yaml', '--duration', '1'])
    assert args.func(args) == 0
    text = capsys.readouterr().out
    assert 'overshoot' in text and 'settling' in text and 'steady-state error' in text
