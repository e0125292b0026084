"""Discrete stability analysis: paper 001 eq. (14) / Fig. 4 and the paper-000 inertia bound."""

from __future__ import annotations

import math

import numpy as np
import pytest
from support.cli import run_analyze

from tdc_control.analysis.stability import (
    FilteredTdcLoop,
    analyze_filtered_tdc,
    critical_b_hat,
    critical_inertia_ratio,
    filtered_tdc_open_loop,
    inertia_characteristic_polynomial,
    inertia_closed_loop_poles,
    inertia_controller_q,
    nyquist_points,
    paper_open_loop,
)
from tdc_control.laws import FilteredTdc
from tdc_control.laws.filtered_tdc import DEFAULT_K_D, DEFAULT_K_P, NOMINAL_B
from tdc_control.params_files import load_params_file
from tdc_control.reference.generators import Reference
from tdc_control.sim.simulate import run_closed_loop, simulate
from tdc_plant_sim.azimuth_stage import AzimuthStage, AzimuthStageParams

L = 0.001
DEG = math.pi / 180.0
NOMINAL = FilteredTdcLoop(b=NOMINAL_B, omega_n=5.0, zeta_n=0.05, b_hat=NOMINAL_B, omega_r=20.0,
                          zeta_r=1.0, omega_c=500.0, k_p=DEFAULT_K_P, k_d=DEFAULT_K_D,
                          sample_period=L)


def frequency_response(g: object, points: int = 400) -> np.ndarray:
    return nyquist_points(g, points)


# ------------------------------------------------------------------ paper 001
@pytest.mark.parametrize('changes', [
    {}, {'omega_c': math.inf}, {'b_hat': 300 * DEG}, {'omega_c': 100.0, 'zeta_r': 0.7},
    {'b': AzimuthStageParams(added_mass=0.12).b, 'omega_n': AzimuthStageParams(
        added_mass=0.12).omega_n, 'zeta_n': AzimuthStageParams(added_mass=0.12).zeta_n},
    {'k_p': 0.0, 'k_d': 0.0, 'sample_period': 0.002},
])
def test_block_diagram_matches_the_corrected_closed_form(changes: dict) -> None:
    """G(z) from python-control blocks (ZOH plant, estimators, filter, state feedback) equals
    the corrected eqs. (12)–(14): b₁ with sin β, c = b/ω_n², filter factor (z − 1)/a_f1."""
    loop = NOMINAL.with_(**changes)
    blocks, paper = filtered_tdc_open_loop(loop), paper_open_loop(loop)
    # Round-off of the polynomial forms (poles near z = 1): ~1e-6 relative at worst.
    np.testing.assert_allclose(frequency_response(blocks), frequency_response(paper),
                               rtol=1e-5)
    np.testing.assert_allclose(np.sort_complex(blocks.poles()),
                               np.sort_complex(paper.poles()), rtol=1e-6, atol=1e-9)


def test_closed_form_as_printed_is_wrong() -> None:
    """The README's corrections matter: with cos β in b₁ the DC gain of eq. (12) is off."""
    alpha, beta = 0.05 * 5 * L, 5 * L * math.sqrt(1 - 0.05**2)
    e = math.exp(-alpha)
    a0, a1 = e * e, -2 * e * math.cos(beta)
    b2 = e * e + alpha / beta * e * math.sin(beta) - e * math.cos(beta)
    for b1, correct in ((1 - e * math.cos(beta) - alpha / beta * e * math.sin(beta), True),
                        (1 - e * math.cos(beta) - alpha / beta * e * math.cos(beta), False)):
        dc = (b1 + b2) / (1 + a1 + a0)       # G_p(1)·ω_n²/b must be 1
        assert (abs(dc - 1) < 1e-9) is correct


def test_tde_loop_filter_is_b_hat_over_a_f1() -> None:
    a_f1 = NOMINAL.filter_coefficients[1]
    filtered = filtered_tdc_open_loop(NOMINAL)
    plain = filtered_tdc_open_loop(NOMINAL.with_(omega_c=math.inf, b_hat=NOMINAL_B / a_f1))
    np.testing.assert_allclose(frequency_response(filtered), frequency_response(plain),
                               rtol=1e-6)


def test_fig4_unstable_at_300_without_filter_stable_with_it() -> None:
    results = {}
    for b_hat in (300.0, 1500.0):
        for omega_c in (math.inf, 500.0):
            results[b_hat, omega_c] = analyze_filtered_tdc(
                NOMINAL.with_(b_hat=b_hat * DEG, omega_c=omega_c))
    unstable = results[300.0, math.inf]
    assert not unstable.stable
    assert unstable.gain_margin_db < 0 and unstable.phase_margin_deg < 0
    for key in ((300.0, 500.0), (1500.0, math.inf), (1500.0, 500.0)):
        assert results[key].stable
        assert results[key].gain_margin_db > 0 and results[key].phase_margin_deg > 0
    # the filter (in the TDE loop) raises both margins
    assert results[1500.0, 500.0].gain_margin_db > results[1500.0, math.inf].gain_margin_db + 9
    assert results[1500.0, 500.0].phase_margin_deg > results[1500.0, math.inf].phase_margin_deg
    assert results[300.0, 500.0].gain_margin_db == pytest.approx(1.05, abs=0.05)
    assert results[1500.0, 500.0].gain_margin_db == pytest.approx(15.03, abs=0.05)


@pytest.mark.parametrize('omega_c', [math.inf, 500.0])
def test_margins_grow_with_b_hat(omega_c: float) -> None:
    grid = np.linspace(900.0, 3000.0, 8) * DEG
    gm = [analyze_filtered_tdc(NOMINAL.with_(b_hat=v, omega_c=omega_c)).gain_margin_db
          for v in grid]
    pm = [analyze_filtered_tdc(NOMINAL.with_(b_hat=v, omega_c=omega_c)).phase_margin_deg
          for v in grid]
    assert np.all(np.diff(gm) > 0)
    assert np.all(np.diff(pm) > 0)


def test_command_placement_lowers_the_margins_slightly() -> None:
    in_loop = analyze_filtered_tdc(NOMINAL)
    unfiltered = analyze_filtered_tdc(NOMINAL.with_(omega_c=math.inf))
    command = analyze_filtered_tdc(NOMINAL.with_(filter_placement='command'))
    assert command.stable
    assert unfiltered.gain_margin_db - 1.5 < command.gain_margin_db < unfiltered.gain_margin_db
    assert command.phase_margin_deg < unfiltered.phase_margin_deg
    assert in_loop.gain_margin_db > unfiltered.gain_margin_db


def test_critical_b_hat_is_the_stability_edge() -> None:
    for loop in (NOMINAL, NOMINAL.with_(omega_c=math.inf)):
        crit = critical_b_hat(loop)
        assert analyze_filtered_tdc(loop.with_(b_hat=crit * 1.001)).stable
        assert not analyze_filtered_tdc(loop.with_(b_hat=crit * 0.999)).stable
    # in-loop filter: the critical b̂ scales by a_f1 exactly
    a_f1 = NOMINAL.filter_coefficients[1]
    assert critical_b_hat(NOMINAL) == pytest.approx(
        a_f1 * critical_b_hat(NOMINAL.with_(omega_c=math.inf)), rel=1e-5)
    assert critical_b_hat(NOMINAL.with_(omega_c=math.inf)) / DEG == pytest.approx(797.4,
                                                                                 abs=0.5)


@pytest.mark.parametrize('placement', ['tde_loop', 'command'])
def test_critical_b_hat_agrees_with_a_simulation_of_the_law(placement: str) -> None:
    """The law on the exact plant (no quantisation, no limits): bounded at 1.1·b̂_crit,
    growing at 0.8·b̂_crit (the analysis says max |pole| = 0.98 and 1.03–1.11)."""
    crit = critical_b_hat(NOMINAL.with_(filter_placement=placement))
    peaks = []
    for factor in (1.1, 0.8):
        law = FilteredTdc(1, L, b_hat=crit * factor, filter_placement=placement)
        stage = AzimuthStage(resolver_resolution=0.0, input_limit=1e12)
        result = run_closed_loop(law, stage, Reference('step', 1, amplitude=0.01,
                                                       start_time=0.01), 0.4)
        peaks.append(float(np.max(np.abs(result.effort[-100:]))))
    assert peaks[0] < 1.0
    assert peaks[1] > 1e3


def test_invalid_loop_parameters() -> None:
    for field, value in (('omega_c', 0.0), ('b_hat', 0.0), ('zeta_r', -1.0),
                         ('sample_period', -1e-3), ('filter_placement', 'x'),
                         ('k_p', math.nan)):
        with pytest.raises(ValueError, match=field):
            NOMINAL.with_(**{field: value})


# ------------------------------------------------------------------ paper 000
def test_ipid_controller_is_tdcim_with_table_1() -> None:
    tdcim = inertia_controller_q('tdcim', 0.5, 20.0, 100.0, L)
    ipid = inertia_controller_q('ipid', 0.5, 20.0, 100.0, L)
    for a, b in zip(tdcim, ipid):
        np.testing.assert_allclose(a, b, rtol=1e-12)


def test_critical_ratios_at_the_section_4_gains() -> None:
    tdc = critical_inertia_ratio('tdc', 20.0, 100.0, L)
    tdcim = critical_inertia_ratio('tdcim', 20.0, 100.0, L)
    assert tdc == pytest.approx(1.9603, abs=1e-4)
    assert tdcim == pytest.approx(0.62529, abs=1e-5)
    # iPID's polynomial is TDCIM's to round-off, so brentq finds the same edge to ~1e-15.
    assert critical_inertia_ratio('ipid', 20.0, 100.0, L) == pytest.approx(tdcim, rel=1e-12)
    for law, crit in (('tdc', tdc), ('tdcim', tdcim)):
        inside = inertia_closed_loop_poles(law, crit * 0.999, 1.0, 20.0, 100.0, L)
        outside = inertia_closed_loop_poles(law, crit * 1.001, 1.0, 20.0, 100.0, L)
        assert np.max(np.abs(inside)) < 1.0 < np.max(np.abs(outside))
    # the bound is in M̄/M: the same for M̄ = 2, M = 4 as for M̄ = 0.5, M = 1
    np.testing.assert_allclose(inertia_closed_loop_poles('tdc', 2.0, 4.0, 20.0, 100.0, L),
                               inertia_closed_loop_poles('tdc', 0.5, 1.0, 20.0, 100.0, L))


def test_tdc_bound_tends_to_two_for_small_gains() -> None:
    """(z − 1)²·(2z² + (r − 2)z + r): the product of the quadratic's roots is r/2."""
    assert critical_inertia_ratio('tdc', 1e-3, 1e-6, L) == pytest.approx(2.0, abs=1e-3)
    poly = inertia_characteristic_polynomial('tdc', 1.5, 0.0, 0.0, L)
    expected = np.polymul(np.polymul([1, -1], [1, -1]), [2.0, 1.5 - 2.0, 1.5])
    np.testing.assert_allclose(np.trim_zeros(poly, 'f') / poly[0] * 2.0,
                               np.trim_zeros(expected, 'f'), atol=1e-12)


def pure_inertia_run(law: str, ratio: float) -> float:
    """Peak |τ| over the last second of a nonlinear `tdc sim` run (arm_1dof with g = 0 and
    no friction: a pure inertia M = m·l² = 1) at M̄ = ratio·M."""
    controller = load_params_file('config/tdc.yaml' if law == 'tdc' else 'config/tdcim.yaml')
    controller.update({'law': law, 'm_bar': [ratio]})
    plant = load_params_file('config/arm_1dof.yaml')
    plant.update({'gravity': 0.0, 'viscous_friction': 0.0, 'coulomb_friction': 0.0})
    result = simulate(controller, plant, 3.0)
    return float(np.max(np.abs(result.effort[-1000:])))


@pytest.mark.parametrize('law', ['tdc', 'tdcim', 'ipid'])
def test_critical_ratio_against_nonlinear_sim(law: str) -> None:
    crit = critical_inertia_ratio(law, 20.0, 100.0, L)
    inside, outside = pure_inertia_run(law, 0.97 * crit), pure_inertia_run(law, 1.03 * crit)
    assert inside < 2.0
    assert outside > 20.0 * inside


def test_critical_ratio_on_the_arm_itself() -> None:
    """TDC on the section-4 arm (gravity, viscous and Coulomb friction, |τ| ≤ 100 N·m,
    M = 1): just inside the bound the effort stays near the gravity torque, just outside it
    chatters between the limits (friction keeps the angle error small). (TDCIM's mode at the
    bound grows so slowly that the arm's viscous friction moves its edge up by ~4 %: stable
    at 1.03·bound, chattering from 1.04·bound after 10 s; the pure-inertia test above.)"""
    law = 'tdc'
    crit = critical_inertia_ratio(law, 20.0, 100.0, L)
    controller = load_params_file(f'config/{law}.yaml')
    plant = load_params_file('config/arm_1dof.yaml')
    peaks = []
    for factor in (0.97, 1.03):
        controller['m_bar'] = [factor * crit]
        peaks.append(float(np.max(np.abs(simulate(controller, plant, 5.0).effort))))
    assert peaks[0] < 25.0
    assert peaks[1] == pytest.approx(100.0)


def test_invalid_inertia_analysis_inputs() -> None:
    with pytest.raises(ValueError, match='law'):
        critical_inertia_ratio('pid', 20.0, 100.0, L)
    with pytest.raises(ValueError, match='sample_period'):
        critical_inertia_ratio('tdc', 20.0, 100.0, 0.0)
    with pytest.raises(ValueError, match='k_d'):
        critical_inertia_ratio('tdc', -1.0, 100.0, L)


# ------------------------------------------------------------------ tdc analyze
def test_analyze_cli_filtered_tdc(tmp_path, capsys: pytest.CaptureFixture[str]) -> None:
    plot = tmp_path / 'fig4.png'
    out = run_analyze(['--controller', 'config/filtered_tdc.yaml', '--plant',
                       'config/azimuth_stage.yaml', '--deg', '--sweep', 'b_hat=300:1500:3',
                       '--plot', str(plot)], capsys)
    assert out['stable'] is True
    assert out['gain_margin_db'] == pytest.approx(15.03, abs=0.05)
    assert out['phase_margin_deg'] == pytest.approx(70.0, abs=0.5)
    assert out['critical_b_hat'] == pytest.approx(265.8, abs=0.5)
    assert out['critical_b_hat_unfiltered'] == pytest.approx(797.4, abs=0.5)
    assert len(out['poles']) >= 4
    assert [e['b_hat'] for e in out['sweep']] == [300.0, 900.0, 1500.0]
    assert [e['unfiltered']['stable'] for e in out['sweep']] == [False, True, True]
    assert all(e['stable'] for e in out['sweep'])
    assert plot.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def test_analyze_cli_inertia_laws(capsys: pytest.CaptureFixture[str]) -> None:
    out = run_analyze(['--controller', 'config/tdcim.yaml', '--plant', 'config/arm_1dof.yaml',
                       '--law', 'tdcim', '--sweep', 'm_bar=0.5:0.7:3'], capsys)
    assert out['critical_inertia_ratio'] == pytest.approx(0.62529, abs=1e-5)
    assert out['stable'] is True
    assert [e['stable'] for e in out['sweep']] == [True, True, False]
    out = run_analyze(['--controller', 'config/tdc.yaml', '--plant', 'config/arm_1dof.yaml',
                       '--set', 'mass=2.0'], capsys)
    assert out['inertia'] == pytest.approx(2.0)
    assert out['critical_m_bar'] == pytest.approx(2.0 * 1.9603, abs=1e-3)
