"""The planar 2-link arm: closed-form dynamics against independent checks, exact stick–slip."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import minimize

from tdc_control.params_files import load_params_file
from tdc_plant_sim import build_plant
from tdc_plant_sim.arm_1dof import Arm1DofParams, Arm1DofState, arm_1dof_step
from tdc_plant_sim.arm_2link import (
    Arm2Link,
    Arm2LinkParams,
    Arm2LinkState,
    arm_2link_step,
    bias_forces,
    coriolis_matrix,
    coriolis_vector,
    energy,
    forward_dynamics,
    gravity_vector,
    mass_matrix,
    mass_matrix_rate,
)
from tdc_plant_sim.joint_friction import JointFriction, friction_substeps, solve_friction_step

RNG = np.random.default_rng(20260613)
PARAM_SETS = [
    Arm2LinkParams(),
    Arm2LinkParams(masses_kg=(1.5, 0.7), lengths_m=(0.6, 0.45), mass_distribution='point'),
    Arm2LinkParams(masses_kg=(3.0, 2.0), lengths_m=(0.4, 0.3), payload_kg=1.2),
]


def states(count: int) -> list[tuple[np.ndarray, np.ndarray]]:
    return [(RNG.uniform(-math.pi, math.pi, 2), RNG.uniform(-3.0, 3.0, 2))
            for _ in range(count)]


# ------------------------------------------------------------------ independent Lagrangian
def link_kinematics(q: np.ndarray, qd: np.ndarray, p: Arm2LinkParams
                    ) -> list[tuple[float, np.ndarray, np.ndarray, float, float]]:
    """(mass, centre position, centre velocity, angular velocity, inertia) of each body, from
    planar kinematics alone (no use of M): link 1, link 2 and the payload point."""
    (m1, m2), (l1, l2) = p.masses_kg, p.lengths_m
    r1, r2 = (l1, l2) if p.mass_distribution == 'point' else (l1 / 2, l2 / 2)
    i1, i2 = (0.0, 0.0) if p.mass_distribution == 'point' else (m1 * l1**2 / 12,
                                                                  m2 * l2**2 / 12)
    a1, a12 = q[0], q[0] + q[1]
    w1, w12 = qd[0], qd[0] + qd[1]
    u1, u12 = np.array([math.cos(a1), math.sin(a1)]), np.array([math.cos(a12), math.sin(a12)])
    n1, n12 = np.array([-u1[1], u1[0]]), np.array([-u12[1], u12[0]])
    elbow, elbow_v = l1 * u1, l1 * w1 * n1
    return [(m1, r1 * u1, r1 * w1 * n1, w1, i1),
            (m2, elbow + r2 * u12, elbow_v + r2 * w12 * n12, w12, i2),
            (p.payload_kg, elbow + l2 * u12, elbow_v + l2 * w12 * n12, w12, 0.0)]


def lagrangian(q: np.ndarray, qd: np.ndarray, p: Arm2LinkParams) -> float:
    total = 0.0
    for mass, pos, vel, omega, inertia in link_kinematics(q, qd, p):
        total += 0.5 * mass * vel @ vel + 0.5 * inertia * omega**2
        total -= mass * p.gravity_m_s2 * pos[1]          # y is up
    return total


def numeric_dynamics(q: np.ndarray, qd: np.ndarray, p: Arm2LinkParams
                     ) -> tuple[np.ndarray, np.ndarray]:
    """M = ∂²L/∂q̇², bias = ∂²L/∂q̇∂q·q̇ − ∂L/∂q by central differences of the Lagrangian.

    L is quadratic in q̇, so differences in q̇ are exact for any step (a large one keeps the
    round-off small); differences in q use a small step (truncation O(h²))."""
    hv, h = 0.5, 1e-5
    eye = np.eye(2)

    def dl_dqd(qq: np.ndarray, vv: np.ndarray) -> np.ndarray:
        return np.array([(lagrangian(qq, vv + hv * e, p) - lagrangian(qq, vv - hv * e, p))
                         / (2 * hv) for e in eye])

    m = np.array([(dl_dqd(q, qd + hv * e) - dl_dqd(q, qd - hv * e)) / (2 * hv)
                  for e in eye]).T
    mixed = np.array([(dl_dqd(q + h * e, qd) - dl_dqd(q - h * e, qd)) / (2 * h)
                      for e in eye]).T
    dl_dq = np.array([(lagrangian(q + h * e, qd, p) - lagrangian(q - h * e, qd, p)) / (2 * h)
                      for e in eye])
    return m, mixed @ qd - dl_dq


@pytest.mark.parametrize('params', PARAM_SETS)
def test_closed_form_matches_the_lagrangian(params: Arm2LinkParams) -> None:
    for q, qd in states(8):
        m_num, bias_num = numeric_dynamics(q, qd, params)
        m = mass_matrix(q, params)
        scale = np.abs(m).max()
        assert np.abs(m - m_num).max() < 1e-12 * scale
        bias = bias_forces(q, qd, params)
        assert np.abs(bias - bias_num).max() < 1e-8 * max(1.0, np.abs(bias).max())


@pytest.mark.parametrize('params', PARAM_SETS)
def test_mass_matrix_spd_and_passivity(params: Arm2LinkParams) -> None:
    for q, qd in states(50):
        m = mass_matrix(q, params)
        assert np.array_equal(m, m.T)
        assert np.linalg.eigvalsh(m)[0] > 0
        # Ṁ − 2C is skew-symmetric (Christoffel C), and Ṁ is M's derivative along θ̇.
        n = mass_matrix_rate(q, qd, params) - 2 * coriolis_matrix(q, qd, params)
        assert np.abs(n + n.T).max() < 1e-12 * max(1.0, np.abs(n).max())
        dt = 1e-6
        m_dot = (mass_matrix(q + dt * qd, params) - mass_matrix(q - dt * qd, params)) / (2 * dt)
        assert np.abs(m_dot - mass_matrix_rate(q, qd, params)).max() < 1e-7
        assert np.allclose(coriolis_vector(q, qd, params) + gravity_vector(q, params),
                           bias_forces(q, qd, params), rtol=1e-12, atol=1e-12)


def test_closed_form_matches_mujoco_twin(config_dir) -> None:
    """config/models/arm_2link.xml built as MJCF: M(θ) and qfrc_bias equal to 1e-9 relative."""
    plant_params = load_params_file(config_dir / 'arm_2link.yaml')
    model = mujoco.MjModel.from_xml_path(str(config_dir / 'models' / 'arm_2link.xml'))
    data = mujoco.MjData(model)
    payload = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, 'payload')
    base = Arm2Link.from_params(plant_params).params
    assert base.mass_distribution == 'uniform'
    for payload_kg in (0.0, 1.5):
        model.body_mass[payload] = payload_kg
        params = Arm2LinkParams(**{**base.__dict__, 'payload_kg': payload_kg})
        for q, qd in states(25):
            data.qpos[:], data.qvel[:] = q, qd
            mujoco.mj_forward(model, data)
            full = np.zeros((2, 2))
            mujoco.mj_fullM(model, data, full)
            m = mass_matrix(q, params)
            assert np.abs(full - m).max() <= 1e-9 * np.abs(m).max()
            bias = bias_forces(q, qd, params)
            assert np.abs(data.qfrc_bias - bias).max() <= 1e-9 * np.abs(bias).max()


def test_energy_balance_without_friction() -> None:
    """E(T) − E(0) = ∫ τᵀθ̇ dt along an accurate solution of M θ̈ + V + G = τ(t)."""
    params = PARAM_SETS[2]

    def effort(t: float) -> np.ndarray:
        return np.array([3.0 * math.sin(2.0 * t), -1.5 * math.cos(3.0 * t)])

    def rhs(t: float, x: np.ndarray) -> np.ndarray:
        q, qd = x[:2], x[2:4]
        return np.concatenate([qd, forward_dynamics(q, qd, effort(t), params),
                               [effort(t) @ qd]])

    x0 = np.array([0.3, -0.8, 1.0, -2.0, 0.0])
    sol = solve_ivp(rhs, (0.0, 3.0), x0, rtol=1e-11, atol=1e-12)
    q, qd, work = sol.y[:2, -1], sol.y[2:4, -1], sol.y[4, -1]
    gained = energy(q, qd, params) - energy(x0[:2], x0[2:4], params)
    assert abs(work) > 1.0                                   # the input did real work
    assert abs(gained - work) < 1e-7 * abs(work)


def test_plant_integrator_conserves_energy_without_friction() -> None:
    params = Arm2LinkParams(viscous_nm_s_rad=(0.0, 0.0), coulomb_nm=(0.0, 0.0), substeps=20)
    state = Arm2LinkState((0.5, 0.4), (0.0, 0.0), (0.0, 0.0))
    e0 = energy(state.position_rad, state.velocity_rad_s, params)
    swing = e0 - energy((-math.pi / 2, 0.0), (0.0, 0.0), params)   # energy scale of the swing
    worst = 0.0
    for _ in range(2000):                                    # 2 s of free swinging
        state = arm_2link_step(state, (0.0, 0.0), params, 0.001)
        worst = max(worst, abs(energy(state.position_rad, state.velocity_rad_s, params) - e0))
    assert max(abs(v) for v in state.velocity_rad_s) > 1.0   # it did swing
    assert worst < 2e-3 * swing


# ------------------------------------------------------------------ stick–slip
def test_one_joint_solver_reproduces_the_1dof_arm() -> None:
    """The coupled solver with n = 1 is the 1-DOF arm's scheme, static friction included."""
    one = Arm1DofParams(mass_kg=1.0, length_m=1.0, viscous_nm_s_rad=5.0, coulomb_nm=5.0,
                        static_nm=7.0, substeps=100)
    friction = JointFriction((5.0,), (5.0,), (7.0,))
    mgl = one.gravity_torque_nm
    state = Arm1DofState(0.2, 0.0, 0.0)
    theta, omega = [0.2], [0.0]
    efforts = [mgl * math.cos(0.2) + d for d in (6.0, 6.9, 8.0, 30.0, -20.0, 0.0, 2.0)]
    stuck_ticks = moving_ticks = 0
    for effort in np.repeat(efforts, 60):
        state = arm_1dof_step(state, float(effort), one, 0.001)
        theta, omega = friction_substeps(
            theta, omega, [float(effort)], lambda q: [[1.0]],
            lambda q, w: [mgl * math.cos(q[0])], friction, 0.001, 100)
        assert theta[0] == pytest.approx(state.position_rad, abs=1e-12)
        assert omega[0] == pytest.approx(state.velocity_rad_s, abs=1e-10)
        assert (omega[0] == 0.0) == (state.velocity_rad_s == 0.0)
        stuck_ticks += omega[0] == 0.0
        moving_ticks += omega[0] != 0.0
    assert stuck_ticks > 60 and moving_ticks > 60            # both regimes were exercised


def test_solver_is_the_convex_minimiser() -> None:
    """v⁺ minimises ½vᵀAv − bᵀv + Σ bound_i|v_i| (checked by an independent bounded QP)."""
    for trial in range(40):
        n = 3
        root = RNG.normal(size=(n, n))
        a = root @ root.T + 0.3 * np.eye(n)
        b = RNG.normal(size=n) * 2.0
        bound = RNG.uniform(0.0, 2.0, n)
        bound[trial % n] = 0.0 if trial % 5 == 0 else bound[trial % n]
        v, pattern = solve_friction_step(a.tolist(), b.tolist(), bound.tolist())

        def cost(x: np.ndarray) -> tuple[float, np.ndarray]:
            u = x[:n] - x[n:]
            g = a @ u - b
            return 0.5 * u @ a @ u - b @ u + bound @ x[:n] + bound @ x[n:], np.concatenate(
                [g + bound, -g + bound])

        ref = minimize(cost, np.zeros(2 * n), jac=True, method='L-BFGS-B',
                       bounds=[(0, None)] * (2 * n), options={'ftol': 1e-15, 'gtol': 1e-12})
        expected = ref.x[:n] - ref.x[n:]
        assert np.allclose(v, expected, atol=1e-5)
        for i in range(n):
            if pattern[i] == 0:
                assert v[i] == 0.0                                # exact sticking
                assert abs(b[i] - a[i] @ np.array(v)) <= bound[i] * (1 + 1e-12)


def test_2link_holds_exactly_below_static_friction() -> None:
    params = Arm2LinkParams(coulomb_nm=(1.0, 0.5), static_nm=(1.5, 0.8))
    q0 = (0.4, -0.3)
    hold = gravity_vector(q0, params)
    state = Arm2LinkState(q0, (0.0, 0.0), tuple(hold))
    for _ in range(500):
        state = arm_2link_step(state, hold + [1.4, -0.75], params, 0.001)
    assert state.position_rad == q0                          # not a bit of creep
    assert state.velocity_rad_s == (0.0, 0.0)


def test_2link_one_joint_sticks_while_the_other_slides() -> None:
    """Elbow pushed beyond its static level breaks away; the shoulder, loaded within its
    static friction by the elbow's reaction, stays exactly put (coupled complementarity)."""
    params = Arm2LinkParams(coulomb_nm=(8.0, 0.5), static_nm=(8.0, 0.6))
    q0 = (0.2, 0.5)
    hold = gravity_vector(q0, params)
    state = Arm2LinkState(q0, (0.0, 0.0), tuple(hold))
    for _ in range(300):
        state = arm_2link_step(state, hold + [0.0, 1.2], params, 0.001)
    assert state.position_rad[0] == q0[0]
    assert state.velocity_rad_s[0] == 0.0
    assert state.velocity_rad_s[1] > 0.1
    assert state.position_rad[1] > q0[1] + 0.01


def test_2link_breakaway_needs_static_level_then_slides_on_coulomb() -> None:
    params = Arm2LinkParams(viscous_nm_s_rad=(0.0, 0.0), coulomb_nm=(1.0, 1.0),
                            static_nm=(2.0, 2.0))
    q0 = (0.0, 0.0)
    hold = gravity_vector(q0, params)
    state = Arm2LinkState(q0, (0.0, 0.0), tuple(hold))
    state = arm_2link_step(state, hold + [0.0, 1.9], params, 0.01)
    assert state.velocity_rad_s == (0.0, 0.0)                # between F_c and F_s: held
    state = arm_2link_step(state, hold + [0.0, 2.5], params, 0.001)
    assert state.velocity_rad_s[1] != 0.0                    # beyond F_s: breaks away


# ------------------------------------------------------------------ the plant
def test_plant_from_params_and_runtime_payload(config_dir) -> None:
    plant = build_plant(load_params_file(config_dir / 'arm_2link.yaml'))
    assert isinstance(plant, Arm2Link)
    assert plant.joint_names == ('joint1', 'joint2')
    q = [0.3, 0.2]
    before = plant.holding_effort(q)
    plant.reset(q)
    plant.step(before, 0.001)
    assert plant.measure().position.tolist() == q             # held by its effort
    plant.set_runtime_params({'payload': 2.0})
    after = plant.holding_effort(q)
    expected = gravity_vector(q, Arm2LinkParams(payload_kg=2.0))
    assert np.allclose(after, expected, rtol=1e-14)
    assert after[1] > before[1] + 1.0
    with pytest.raises(ValueError, match='mass'):
        plant.set_runtime_params({'mass': [1.0, 1.0]})


@pytest.mark.parametrize('params, match', [
    ({'mass': [1.0, -1.0]}, 'mass'),
    ({'length': [1.0, 2.0, 3.0]}, 'length'),
    ({'mass_distribution': 'lumpy'}, 'mass_distribution'),
    ({'joints': ['a']}, 'joints'),
    ({'static_friction': [0.1, 0.1]}, 'static_friction'),
    ({'substeps': 0}, 'substeps'),
])
def test_plant_rejects_bad_params(params: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        Arm2Link.from_params(params)


def test_plant_rejects_non_finite_effort() -> None:
    plant = Arm2Link()
    with pytest.raises(ValueError, match='effort'):
        plant.step([math.nan, 0.0], 0.001)
