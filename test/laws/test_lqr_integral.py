"""LQR with integral action, paper 001 eqs. (3)–(6)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import scipy.linalg

from tdc_control.laws import LAWS, LqrIntegral, Tdc, build_law
from tdc_control.laws.filtered_tdc import NOMINAL_B
from tdc_control.laws.lqr_integral import DEFAULT_Q, augmented_model, lqr_gains
from tdc_control.metrics.step import step_metrics
from tdc_control.reference.generators import Reference
from tdc_control.sim.simulate import run_closed_loop
from tdc_plant_sim.azimuth_stage import AzimuthStage, AzimuthStageParams

L = 0.001


def test_registered_with_its_parameters() -> None:
    assert LAWS['lqr_integral'] is LqrIntegral
    names = {spec.name for spec in LqrIntegral.specs()}
    assert {'lqr.q', 'lqr.r', 'lqr.b', 'lqr.omega_n', 'lqr.zeta_n', 'sample_period',
            'effort_limit'} <= names


def test_gains_solve_the_riccati_equation() -> None:
    """K_opt = R⁻¹BᵀP with P from scipy's CARE, independently of control.lqr."""
    q, r = (1.0e5, 50.0, 0.2), 2.0
    a, b = augmented_model(20.0, 4.0, 0.1)
    p = scipy.linalg.solve_continuous_are(a, b, np.diag(q), np.array([[r]]))
    expected = (b.T @ p / r).reshape(3)
    np.testing.assert_allclose(lqr_gains(20.0, 4.0, 0.1, q, r), expected, rtol=1e-8)
    # LQR of the integrator: K_I = √(q_z/R)
    assert lqr_gains(20.0, 4.0, 0.1, q, r)[0] == pytest.approx(math.sqrt(q[0] / r))


def test_default_weights_put_the_poles_at_the_reference_model_bandwidth() -> None:
    """Q = diag((ω_r³/b)², 0, 0), R = 1: geometric mean of |poles| = ω_r = 20 rad/s."""
    law = LqrIntegral(1, L)
    a, b = augmented_model(NOMINAL_B, 5.0, 0.05)
    gain = np.array([[law.k_i[0], law.k_p[0], law.k_d[0]]])
    poles = np.linalg.eigvals(a - b @ gain)
    assert np.all(poles.real < 0)
    assert np.prod(np.abs(poles)) ** (1 / 3) == pytest.approx(20.0, rel=1e-9)
    assert DEFAULT_Q[0] == pytest.approx((8000.0 / NOMINAL_B) ** 2)


def test_incremental_form_equals_eq_6_with_an_explicit_integrator() -> None:
    """Unsaturated, u(k) = −K_I z(k) − K_p θ(k) − K_d θ̇̂(k), z(k) = z(k−1) + L(θ(k) − θ_r(k))."""
    law = LqrIntegral(2, L, lqr_q=[1e5, 10.0, 0.0, 4e4, 0.0, 0.1], lqr_r=[1.0, 0.5])
    rng = np.random.default_rng(1)
    theta_prev = np.array([0.01, -0.02])
    z = np.array([0.003, -0.001])
    u0 = -law.k_i * z - law.k_p * theta_prev          # at rest: θ̇̂ = 0
    law.reset(theta_prev, u0)
    for _ in range(300):
        ref = rng.normal(size=2) * 0.01
        theta = theta_prev + rng.normal(size=2) * 1e-4
        z = z + L * (theta - ref)
        expected = -law.k_i * z - law.k_p * theta - law.k_d * (theta - theta_prev) / L
        np.testing.assert_allclose(law.step(ref, theta), expected, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(law.integrator, z, rtol=1e-9, atol=1e-12)
        theta_prev = theta


def test_anti_windup_under_saturation() -> None:
    """0.5 rad step with |u| ≤ 0.6 V (the hold needs 0.48 V): long saturation, then at most
    the design overshoot (8 %, unsaturated) and convergence; a wound-up integrator overshoots
    far more."""
    law = LqrIntegral(1, L, effort_limit=0.6)
    stage = AzimuthStage(resolver_resolution=0.0)
    result = run_closed_loop(law, stage, Reference('step', 1, amplitude=0.5, start_time=0.05),
                             4.0)
    assert (np.abs(result.effort_unsaturated) > 0.6).sum() > 100
    metrics = step_metrics(result.time_s, result.reference, result.position)
    assert metrics is not None
    assert metrics.overshoot_pct[0] < 8.5
    assert abs(stage.state[0] - 0.5) < 1e-4


def test_bumpless_start_from_another_law() -> None:
    tdc = Tdc(1, L)
    tdc.reset([0.05], [0.0477])
    law = LqrIntegral(1, L)
    law.restore(tdc.history())
    assert law.step([0.05], [0.05])[0] == pytest.approx(0.0477, abs=1e-12)


def test_robustness_is_poorer_than_filtered_tdc_on_added_inertia() -> None:
    """On the exact plant with 120 g the LQR loop's damping drops (continuous analysis)."""
    law = LqrIntegral(1, L)
    gain = np.array([[law.k_i[0], law.k_p[0], law.k_d[0]]])
    damping = []
    for mass in (0.0, 0.12):
        ap, bp = AzimuthStageParams(added_mass=mass).state_space()
        a = np.zeros((3, 3))
        a[0, 1] = 1.0
        a[1:, 1:] = ap
        b = np.zeros((3, 1))
        b[1:] = bp
        poles = np.linalg.eigvals(a - b @ gain)
        complex_pole = poles[np.argmax(np.abs(poles.imag))]
        damping.append(-complex_pole.real / abs(complex_pole))
    assert damping[0] == pytest.approx(0.48, abs=0.02)
    assert damping[1] < 0.75 * damping[0]


@pytest.mark.parametrize(('name', 'value'), [
    ('lqr.q', [1.0, -1.0, 0.0]), ('lqr.q', [1.0, 2.0]), ('lqr.q', [0.0, 0.0, 0.0]),
    ('lqr.q', [1.0, float('nan'), 0.0]), ('lqr.r', [0.0]), ('lqr.r', [-1.0]),
    ('lqr.b', [0.0]), ('lqr.omega_n', [-5.0]), ('lqr.zeta_n', [-0.05]),
])
def test_invalid_parameters_name_field_and_value(name: str, value: list[float]) -> None:
    with pytest.raises(ValueError) as info:
        build_law({'law': 'lqr_integral', name: value}, 1)
    message = str(info.value)
    assert name in message
    assert repr(value) in message
