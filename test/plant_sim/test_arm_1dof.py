"""The section-4 arm: gravity, viscous + Coulomb friction, exact stick–slip."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from tdc_plant_sim import build_plant
from tdc_plant_sim.arm_1dof import (
    COMPILE_FROM_STEPS,
    Arm1Dof,
    Arm1DofParams,
    Arm1DofState,
    arm_1dof_step,
    compiled_substeps,
    substep_constants,
    substeps,
)

G = 9.80665
PERIOD = 0.001


def _arm(**changes) -> Arm1Dof:
    return Arm1Dof(Arm1DofParams(**changes))


def test_free_fall_matches_the_pendulum_ode():
    arm = _arm(viscous_nm_s_rad=0.0, coulomb_nm=0.0)
    arm.reset([0.3])
    for _ in range(500):
        arm.step([0.0], PERIOD)
    exact = solve_ivp(lambda t, x: [x[1], -G * math.cos(x[0])], (0.0, 0.5), [0.3, 0.0],
                      rtol=1e-11, atol=1e-12).y[:, -1]
    m = arm.measure()
    # First-order scheme with h = 10 µs: the error after 0.5 s is ~2e-5 rad.
    assert m.position[0] == pytest.approx(exact[0], abs=1e-4)
    assert m.velocity[0] == pytest.approx(exact[1], abs=5e-4)
    assert m.position[0] < 0.3 - 0.5                      # it really fell


def test_sticks_exactly_inside_the_static_band():
    arm = _arm()
    arm.reset([0.2])
    hold = arm.holding_effort([0.2])[0]
    assert hold == pytest.approx(G * math.cos(0.2))
    for offset in (4.99, -4.99, 0.0):
        for _ in range(200):
            arm.step([hold + offset], PERIOD)
            m = arm.measure()
            assert m.velocity[0] == 0.0 and m.position[0] == 0.2
    assert arm.measure().effort[0] == hold


def test_breaks_away_just_above_the_static_level():
    for static, push in ((5.0, 5.01), (8.0, 8.01)):
        arm = _arm(static_nm=static)
        arm.reset([0.0])
        arm.step([G + push], PERIOD)
        assert arm.measure().velocity[0] > 0.0
        stuck = _arm(static_nm=static)
        stuck.reset([0.0])
        stuck.step([G + static - 0.01], PERIOD)
        assert stuck.measure().velocity[0] == 0.0


def test_stiction_above_coulomb_holds_what_coulomb_would_not():
    arm = _arm(static_nm=7.0)
    arm.reset([0.0])
    for _ in range(100):
        arm.step([G + 6.0], PERIOD)
    assert arm.measure().velocity[0] == 0.0


def test_a_sliding_arm_comes_to_rest_and_stays_there():
    """Released with a push under a holding torque, friction stops it: exactly zero
    velocity afterwards, no chattering around zero."""
    params = Arm1DofParams()
    state = Arm1DofState(0.0, 2.0, 0.0)
    velocities = []
    for _ in range(2000):
        state = arm_1dof_step(state, G * math.cos(state.position_rad), params, PERIOD)
        velocities.append(state.velocity_rad_s)
    velocities = np.array(velocities)
    stop = int(np.argmax(velocities == 0.0))
    assert stop > 0 and np.all(velocities[stop:] == 0.0)
    assert np.all(velocities[:stop] > 0.0)


def test_energy_balance_and_dissipation_sign():
    """Unforced, the mechanical energy drops by exactly what friction dissipates."""
    params = Arm1DofParams(static_nm=None)
    state = Arm1DofState(0.5, 3.0, 0.0)
    j, mgl = params.inertia_kg_m2, params.gravity_torque_nm

    def energy(s: Arm1DofState) -> float:
        return 0.5 * j * s.velocity_rad_s**2 + mgl * math.sin(s.position_rad)

    fine = Arm1DofParams(substeps=1)
    h = PERIOD / 100
    start = energy(state)
    dissipated = 0.0
    for _ in range(100 * 300):
        state = arm_1dof_step(state, 0.0, fine, h)
        v = state.velocity_rad_s
        dissipated += h * (params.viscous_nm_s_rad * v * v + params.coulomb_nm * abs(v))
    assert dissipated > 1.0
    assert start - energy(state) == pytest.approx(dissipated, rel=0.01)
    assert energy(state) < start


def test_substep_convergence_is_first_order():
    def final(substeps: int) -> float:
        arm = _arm(substeps=substeps, coulomb_nm=0.0)
        arm.reset([0.0])
        for k in range(300):
            arm.step([5.0 * math.sin(0.02 * k)], PERIOD)
        return arm.measure().position[0]

    exact = final(6400)
    errors = [abs(final(n) - exact) for n in (25, 50, 100)]
    assert errors[0] > errors[1] > errors[2] > 0.0
    assert errors[0] / errors[1] == pytest.approx(2.0, rel=0.2)
    assert errors[1] / errors[2] == pytest.approx(2.0, rel=0.2)


def test_params_validation_names_the_field():
    with pytest.raises(ValueError, match='mass: -1.0 must be > 0'):
        build_plant({'model': 'arm_1dof', 'mass': -1.0})
    with pytest.raises(ValueError, match='static_friction: 2.0 must be >= coulomb_friction'):
        build_plant({'model': 'arm_1dof', 'static_friction': 2.0})
    with pytest.raises(ValueError, match='substeps: 0 must be >= 1'):
        build_plant({'model': 'arm_1dof', 'substeps': 0})
    with pytest.raises(ValueError, match="model: 'arm_9dof' is not one of"):
        build_plant({'model': 'arm_9dof'})
    arm = build_plant({'model': 'arm_1dof'})
    with pytest.raises(ValueError, match='effort: nan must be finite'):
        arm.step([float('nan')], PERIOD)


def test_runtime_payload_change_keeps_the_state():
    arm = build_plant({'model': 'arm_1dof', 'initial_position': 0.1})
    arm.set_runtime_params({'mass': 2.0})
    assert arm.holding_effort([0.1])[0] == pytest.approx(2 * G * math.cos(0.1))
    assert arm.measure().position[0] == 0.1
    with pytest.raises(ValueError, match='length: not changeable at run time'):
        arm.set_runtime_params({'length': 2.0})


def test_the_compiled_substeps_give_the_python_function_s_bits() -> None:
    """numba compiles ``substeps`` as written (no fast-math, libm's cos): on stuck, breaking
    away, moving, reversing and stopping arms, any sub-step count, the compiled loop and
    the Python function (``py_func``) return the same floats, bit for bit; the plant steps
    through the compiled one, but for a short run (``expect_steps``) through the Python one."""
    compiled = compiled_substeps()
    arm = Arm1Dof()
    arm.step([1.0], 0.001)
    assert compiled.py_func is substeps and arm._substeps is compiled
    for count, kernel in ((COMPILE_FROM_STEPS - 1, substeps), (COMPILE_FROM_STEPS, compiled),
                          (None, compiled)):
        arm = Arm1Dof()
        arm.expect_steps(count)
        assert arm._substeps is kernel, count
    rng = np.random.default_rng(11)
    regimes = {'stuck': 0, 'moving': 0}
    for trial in range(4000):
        params = Arm1DofParams(
            mass_kg=rng.uniform(0.2, 3.0), length_m=rng.uniform(0.2, 2.0),
            viscous_nm_s_rad=float(rng.choice([0.0, rng.uniform(0.0, 10.0)])),
            coulomb_nm=float(rng.choice([0.0, rng.uniform(0.0, 10.0)])),
            substeps=int(rng.choice([1, 3, 100])))
        omega = float(rng.choice([0.0, rng.uniform(-5.0, 5.0), 1e-12]))
        args = (float(rng.uniform(-3.0, 3.0)), omega, float(rng.uniform(-40.0, 40.0)),
                *substep_constants(params, 0.001))
        expected = substeps(*args)
        assert compiled(*args) == expected, args
        regimes['stuck' if expected[1] == 0.0 else 'moving'] += 1
    assert min(regimes.values()) > 100, regimes                 # both were exercised


def test_the_kernel_compiles_without_a_writable_cache(monkeypatch: pytest.MonkeyPatch) -> None:
    """A read-only install with no writable home: numba finds no cache location (a
    RuntimeError at decoration); the kernel is then compiled in the process, same bits."""
    import numba
    real = numba.njit

    def no_cache(*args: object, **kwargs: object) -> object:
        if kwargs.get('cache'):
            raise RuntimeError("cannot cache function 'substeps': no locator available")
        return real(*args, **kwargs)
    monkeypatch.setattr(numba, 'njit', no_cache)
    compiled_substeps.cache_clear()
    try:
        kernel = compiled_substeps()
        args = (0.1, 0.5, 3.0, *substep_constants(Arm1DofParams(), 0.001))
        assert kernel.py_func is substeps and kernel(*args) == substeps(*args)
    finally:
        compiled_substeps.cache_clear()              # the cached kernel for the other tests
