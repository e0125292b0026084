"""The azimuth stage of paper 001 (eqs. 1–2): exact ZOH, inertia variation, resolver."""

from __future__ import annotations

import math

import control
import numpy as np
import pytest

from tdc_plant_sim import PLANTS, build_plant
from tdc_plant_sim.azimuth_stage import (
    ARCMIN_RAD,
    PAPER_B_RAD,
    RDC_16BIT_RAD,
    AzimuthStage,
    AzimuthStageParams,
)

L = 0.001


def test_registered_and_defaults_match_the_issue() -> None:
    assert PLANTS['azimuth_stage'] is AzimuthStage
    p = AzimuthStageParams()
    assert p.total_inertia == pytest.approx(0.01)
    assert p.b == pytest.approx(26.179938779914945)            # 1500 deg/(V·s²)
    assert PAPER_B_RAD == pytest.approx(1500.0 * math.pi / 180.0)
    assert p.omega_n == pytest.approx(5.0)
    assert p.zeta_n == pytest.approx(0.05)
    assert ARCMIN_RAD == pytest.approx(2.908882e-4, rel=1e-6)
    assert RDC_16BIT_RAD == pytest.approx(9.587380e-5, rel=1e-6)


def test_step_response_matches_control_c2d() -> None:
    """Unit-voltage step from rest, no quantisation, 95 g added: the sampled θ(k) equals the
    step response of c2d(G_p(s), L, 'zoh') to round-off, G_p = K_cmK_T/(J s² + C_m s + K_m)."""
    params = AzimuthStageParams(added_mass=0.095)
    plant = AzimuthStage(params, resolver_resolution=0.0)
    j = params.total_inertia
    gz = control.c2d(control.tf([params.torque_gain], [j, params.damping, params.stiffness]),
                     L, method='zoh')
    n = 3000
    _, expected = control.step_response(gz, T=np.arange(n) * L)
    measured = []
    for _ in range(n):
        measured.append(plant.measure().position[0])
        plant.step([1.0], L)
    measured = np.array(measured)
    expected = np.asarray(expected).reshape(-1)
    # Round-off of the transfer-function (polynomial) form with poles near z = 1: ~1e-11.
    assert np.max(np.abs(measured - expected)) < 1e-9 * np.max(np.abs(expected))
    assert np.max(np.abs(measured)) > 0.4
    # and the DC gain is K_cm·K_T/K_m = b/ω_n² (rad/V)
    assert float(control.dcgain(gz)) == pytest.approx(params.torque_gain / params.stiffness)


def test_added_mass_changes_b_omega_n_zeta_n_as_physics_says() -> None:
    nominal = AzimuthStageParams()
    for mass in (0.095, 0.120):
        p = AzimuthStageParams(added_mass=mass)
        j = 0.01 + mass * 0.2**2
        assert p.total_inertia == pytest.approx(j)
        assert p.b == pytest.approx(nominal.b * 0.01 / j)
        assert p.omega_n == pytest.approx(5.0 * math.sqrt(0.01 / j))
        assert p.zeta_n == pytest.approx(0.05 * math.sqrt(0.01 / j))
    assert AzimuthStageParams(added_mass=0.120).b == pytest.approx(17.689, rel=1e-4)


def test_runtime_added_mass_recomputes_the_discretisation_and_keeps_state() -> None:
    plant = build_plant({'model': 'azimuth_stage', 'resolver_resolution': 0.0})
    assert 'added_mass' in AzimuthStage.RUNTIME_PARAMS
    for _ in range(100):
        plant.step([1.0], L)
    assert isinstance(plant, AzimuthStage)
    state = plant.state
    phi0, _ = plant.discretisation(L)
    plant.set_runtime_params({'added_mass': 0.12})
    np.testing.assert_array_equal(plant.state, state)
    phi1, gamma1 = plant.discretisation(L)
    assert not np.allclose(phi0, phi1)
    a, b = AzimuthStageParams(added_mass=0.12).state_space()
    sys_d = control.c2d(control.ss(a, b, np.eye(2), 0), L, method='zoh')
    np.testing.assert_allclose(phi1, sys_d.A, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(gamma1, sys_d.B, rtol=1e-12, atol=1e-18)
    with pytest.raises(ValueError, match='inertia'):
        plant.set_runtime_params({'inertia': 0.02})


def test_resolver_quantises_and_velocity_is_not_measured() -> None:
    for q in (ARCMIN_RAD, RDC_16BIT_RAD):
        plant = AzimuthStage(resolver_resolution=q)
        plant.reset([0.0])
        values = []
        for _ in range(400):
            plant.step([0.5], L)
            m = plant.measure()
            assert m.velocity is None
            values.append(m.position[0])
            assert abs(m.position[0] - plant.state[0]) <= q / 2 + 1e-15
        codes = np.array(values) / q
        np.testing.assert_allclose(codes, np.round(codes), atol=1e-9)
        assert len(set(np.round(codes))) > 5


def test_noise_is_seeded_and_reset_restarts_it() -> None:
    def record(seed: int) -> list[float]:
        plant = AzimuthStage(resolver_resolution=0.0, noise_std=1e-3, noise_seed=seed)
        plant.reset([0.0])
        return [plant.measure().position[0] for _ in range(50)]
    a, b, c = record(1), record(1), record(2)
    assert a == b
    assert a != c
    assert np.std(a) == pytest.approx(1e-3, rel=0.4)


def test_input_is_clamped_and_reported_as_applied() -> None:
    plant = AzimuthStage(input_limit=2.0)
    plant.step([5.0], L)
    assert plant.measure().effort[0] == 2.0
    plant.step([-7.0], L)
    assert plant.measure().effort[0] == -2.0


def test_holding_effort_balances_the_stiffness() -> None:
    plant = AzimuthStage(resolver_resolution=0.0)
    theta = 0.1
    plant.reset([theta])
    u = plant.holding_effort([theta])
    assert u[0] == pytest.approx(0.25 * theta / 0.2617993877991494)
    for _ in range(1000):
        plant.step(u, L)
    assert plant.state[0] == pytest.approx(theta, abs=1e-13)


@pytest.mark.parametrize(('name', 'value'), [
    ('inertia', 0.0), ('inertia', -1.0), ('torque_gain', 0.0), ('damping', -0.1),
    ('stiffness', -1.0), ('added_mass', -0.01), ('arm_radius', -0.2),
    ('input_limit', 0.0), ('resolver_resolution', -1e-4), ('noise_std', -1.0),
    ('noise_seed', 1.5), ('inertia', float('nan')),
])
def test_invalid_parameters_name_field_and_value(name: str, value: float) -> None:
    with pytest.raises(ValueError, match=name) as info:
        build_plant({'model': 'azimuth_stage', name: value})
    assert repr(value) in str(info.value) or str(value) in str(info.value)


def test_one_joint_only() -> None:
    with pytest.raises(ValueError, match='joints'):
        build_plant({'model': 'azimuth_stage', 'joints': ['a', 'b']})
