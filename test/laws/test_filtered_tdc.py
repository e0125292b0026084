"""Filtered TDC with state feedback, paper 001 eqs. (9)–(11)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdc_control.laws import LAWS, FilteredTdc, Tdc, build_law
from tdc_control.laws.filtered_tdc import (
    DEFAULT_K_D,
    DEFAULT_K_P,
    NOMINAL_B,
    filter_coefficients,
    state_feedback_gains,
)
from tdc_control.metrics.step import step_metrics
from tdc_control.reference.generators import Reference
from tdc_control.sim.simulate import SimResult, run_closed_loop
from tdc_plant_sim.azimuth_stage import AzimuthStage, AzimuthStageParams

L = 0.001
STEP = math.radians(5.0)


def step_reference(amplitude: float = STEP) -> Reference:
    return Reference('step', 1, amplitude=amplitude, start_time=0.05)


def run(law: FilteredTdc, duration: float = 1.0, added_mass: float = 0.0,
        noise_std: float = 0.0, noise_seed: int = 0) -> tuple[SimResult, AzimuthStage]:
    """A 5° step at 0.05 s on the azimuth stage (1-arcmin resolver)."""
    stage = AzimuthStage(AzimuthStageParams(added_mass=added_mass), noise_std=noise_std,
                         noise_seed=noise_seed)
    result = run_closed_loop(law, stage, step_reference(), duration)
    return result, stage


def test_registered_with_the_issue_parameter_names() -> None:
    assert LAWS['filtered_tdc'] is FilteredTdc
    names = {spec.name for spec in FilteredTdc.specs()}
    assert {'b_hat', 'omega_r', 'zeta_r', 'omega_c', 'state_feedback.k_p', 'state_feedback.k_d',
            'filter_placement', 'sample_period', 'effort_limit'} <= names
    law = build_law({'law': 'filtered_tdc', 'state_feedback.k_p': [10.0, 20.0],
                     'state_feedback.k_d': [1.0], 'b_hat': [5.0, 6.0]}, 2)
    assert isinstance(law, FilteredTdc)
    np.testing.assert_array_equal(law.k_p, [10.0, 20.0])
    np.testing.assert_array_equal(law.k_d, [1.0, 1.0])
    np.testing.assert_array_equal(law.b_hat, [5.0, 6.0])


def test_default_state_feedback_places_the_inner_loop_at_30_rad_s_zeta_07() -> None:
    k_p, k_d = state_feedback_gains(NOMINAL_B, 5.0, 0.05, 30.0, 0.7)
    assert (k_p, k_d) == (DEFAULT_K_P, DEFAULT_K_D)
    assert k_p == pytest.approx((900.0 - 25.0) / NOMINAL_B)
    assert k_d == pytest.approx((42.0 - 0.5) / NOMINAL_B)
    # Inner loop θ̈ + (2ζ_nω_n + b K_d) θ̇ + (ω_n² + b K_p) θ = b u_T on the nominal plant.
    a, b = AzimuthStageParams().state_space()
    closed = a - b @ np.array([[k_p, k_d]])
    poles = np.linalg.eigvals(closed)
    assert np.abs(poles) == pytest.approx([30.0, 30.0])
    assert -poles.real / np.abs(poles) == pytest.approx([0.7, 0.7])


def test_filter_coefficients_of_eq_10() -> None:
    a_f0, a_f1 = filter_coefficients(np.array([500.0, math.inf]), L)
    assert a_f0 == pytest.approx([1.0 / 1.5, 0.0])
    assert a_f1 == pytest.approx([0.5 / 1.5, 1.0])


@pytest.mark.parametrize('added_mass', [0.0, 0.12])
def test_tde_loop_equals_unfiltered_law_at_b_hat_over_a_f1(added_mass: float) -> None:
    """Eqs. (9)–(10) with a_f0 + a_f1 = 1 are u_T(k) = u_T(k−1) + a_f1·Δ(k): the filtered
    law is the unfiltered one (ω_c = ∞) at b̂/a_f1, sample for sample, in a closed loop with
    quantisation, noise and saturation."""
    omega_c = 500.0
    _, a_f1 = filter_coefficients(np.array([omega_c]), L)
    filtered = FilteredTdc(1, L, b_hat=NOMINAL_B, omega_c=omega_c, effort_limit=3.0)
    plain = FilteredTdc(1, L, b_hat=NOMINAL_B / a_f1[0], omega_c=math.inf, effort_limit=3.0)
    r1, _ = run(filtered, added_mass=added_mass, noise_std=2e-4, noise_seed=3)
    r2, _ = run(plain, added_mass=added_mass, noise_std=2e-4, noise_seed=3)
    assert np.max(np.abs(r1.effort)) == pytest.approx(3.0)      # the limit was reached
    np.testing.assert_allclose(r1.effort, r2.effort, rtol=0, atol=1e-9)
    np.testing.assert_array_equal(r1.position, r2.position)
    # ... and with the filter anywhere else (command) it is a different law.
    other = FilteredTdc(1, L, b_hat=NOMINAL_B, omega_c=omega_c, filter_placement='command',
                        effort_limit=3.0)
    r3, _ = run(other, added_mass=added_mass, noise_std=2e-4, noise_seed=3)
    assert np.max(np.abs(r3.effort - r1.effort)) > 0.1


def test_unfiltered_law_without_state_feedback_is_tdc_with_the_reference_model() -> None:
    """ω_c = ∞, K_p = K_d = 0: u(k) = u(k−1) + (1/b̂)[−θ̈̂(k−1) − ω_r²θ − 2ζ_rω_rθ̇̂ + ω_r²θ_r],
    i.e. paper 000's TDC with M̄ = 1/b̂, K_D = 2ζ_rω_r, K_P = ω_r² and θ̇_d = θ̈_d = 0."""
    b_hat, omega_r, zeta_r = 20.0, 20.0, 1.0
    law = FilteredTdc(1, L, b_hat=b_hat, omega_r=omega_r, zeta_r=zeta_r, omega_c=math.inf,
                      state_feedback_k_p=0.0, state_feedback_k_d=0.0)
    tdc = Tdc(1, L, m_bar=1.0 / b_hat, k_d=2.0 * zeta_r * omega_r, k_p=omega_r**2)
    rng = np.random.default_rng(0)
    law.reset([0.0], [0.3])
    tdc.reset([0.0], [0.3])
    for _ in range(200):
        ref, pos = rng.normal(size=2) * 0.01
        u1 = law.step([ref], [pos])
        u2 = tdc.step([ref], [pos], velocity_ref=[0.0], acceleration_ref=[0.0])
        assert u1[0] == pytest.approx(u2[0], rel=1e-12, abs=1e-12)


def test_time_delay_estimate_uses_the_applied_effort() -> None:
    """u_T(k−1) = applied u(k−1) − u_s(k−1): a limited effort enters the estimate as applied."""
    law = FilteredTdc(1, L, omega_c=math.inf)
    law.reset([0.0], [0.0])
    law.step([0.1], [0.0])
    law.step([0.1], [0.001])
    applied = 0.25
    law.step([0.1], [0.003], applied_effort=[applied])
    u_s_prev = -law.k_p[0] * 0.001 - law.k_d[0] * 0.001 / L
    acceleration = (0.003 - 2 * 0.001 + 0.0) / L**2
    assert law.time_delay_estimate[0] == pytest.approx(applied - u_s_prev - acceleration
                                                       / law.b_hat[0], rel=1e-12)


@pytest.mark.parametrize('placement', ['tde_loop', 'command'])
def test_no_windup_under_saturation(placement: str) -> None:
    """A 0.5 rad step with |u| ≤ 1 V (no quantisation): saturated for a long stretch, then no
    overshoot beyond 1 % and exact convergence; an integrator that wound up would overshoot."""
    law = FilteredTdc(1, L, filter_placement=placement, effort_limit=1.0)
    stage = AzimuthStage(resolver_resolution=0.0)
    result = run_closed_loop(law, stage, step_reference(0.5), 2.0)
    saturated = np.abs(result.effort_unsaturated) > 1.0
    assert saturated.sum() > 100
    metrics = step_metrics(result.time_s, result.reference, result.position)
    assert metrics is not None
    assert metrics.overshoot_pct[0] < 1.0
    assert abs(stage.state[0] - 0.5) < 1e-6


@pytest.mark.parametrize('placement', ['tde_loop', 'command'])
def test_history_restore_continues_exactly(placement: str) -> None:
    law = FilteredTdc(1, L, filter_placement=placement)
    stage = AzimuthStage(resolver_resolution=0.0)
    ref = step_reference()
    law.reset([0.0], [0.0])
    outputs_a, outputs_b = [], []
    twin = None
    for k in range(400):
        m = stage.measure()
        if k == 150:
            twin = FilteredTdc(1, L, filter_placement=placement)
            twin.restore(law.history())
        u = law.step(ref.sample(k * L).position, m.position, applied_effort=m.effort)
        if twin is not None:
            outputs_b.append(twin.step(ref.sample(k * L).position, m.position,
                                       applied_effort=m.effort)[0])
            outputs_a.append(u[0])
        stage.step(u, L)
    np.testing.assert_allclose(outputs_a, outputs_b, rtol=0, atol=1e-12)


def test_bumpless_start_from_another_laws_history() -> None:
    """Start from TDC's history at rest on the reference: the first effort is the applied one
    (u_T(k−1) = u(k−1) − u_s(k−1), nothing jumps)."""
    tdc = Tdc(1, L)
    theta = 0.05
    held = 0.25 * theta / 0.2617993877991494
    tdc.reset([theta], [held])
    for placement in ('tde_loop', 'command'):
        law = FilteredTdc(1, L, filter_placement=placement)
        law.restore(tdc.history())
        u = law.step([theta], [theta])
        assert u[0] == pytest.approx(held, abs=1e-12)


def test_command_placement_low_passes_the_quantisation_noise() -> None:
    """With the 1-arcmin resolver the TDC command jumps on every code change. The filter on
    the command attenuates these jumps against the unfiltered law at the same b̂ (and against
    tde_loop, which only scales the gain like b̂/a_f1)."""
    roughness = {}
    for placement, omega_c in (('none', math.inf), ('tde_loop', 500.0), ('command', 500.0)):
        law = FilteredTdc(1, L, omega_c=omega_c, effort_limit=10.0,
                          filter_placement='tde_loop' if placement == 'none' else placement)
        result, _ = run(law, duration=1.5)
        du = np.diff(result.effort[:, 0])
        roughness[placement] = float(np.sqrt(np.mean(du[500:]**2)))   # RMS of Δu (V)
    assert roughness['command'] < 0.2 * roughness['none']
    assert roughness['command'] < 0.7 * roughness['tde_loop']


@pytest.mark.parametrize(('name', 'value'), [
    ('omega_c', 0.0), ('omega_c', -500.0), ('b_hat', 0.0), ('b_hat', -26.0),
    ('zeta_r', -0.1), ('omega_r', 0.0), ('omega_r', float('nan')),
    ('state_feedback.k_p', float('inf')), ('state_feedback.k_d', float('nan')),
    ('filter_placement', 'outside'), ('sample_period', 0.0), ('effort_limit', -1.0),
])
def test_invalid_parameters_name_field_and_value(name: str, value: object) -> None:
    params: dict[str, object] = {'law': 'filtered_tdc', name: value}
    with pytest.raises(ValueError) as info:
        build_law(params, 1)
    message = str(info.value)
    assert name in message
    assert repr(value) in message or str(value) in message
