"""A planar 2-link arm in a vertical plane: coupled joints, gravity, exact stick–slip.

Paper 000, eq. (1) for n = 2:  M(θ)·θ̈ + V(θ, θ̇) + G(θ) + F = τ, with F the joint friction.
θ₁ is the shoulder angle from the horizontal (as the 1-DOF arm of section 4, see
shared/seeds/README.md), θ₂ the elbow angle relative to link 1; at θ = 0 both links point
horizontally and positive angles lift them. Link i has mass m_i and length l_i, its mass
either at its tip (``point``: centre r_i = l_i, inertia about the centre I_i = 0) or spread
along it (``uniform``: r_i = l_i/2, I_i = m_i·l_i²/12); a payload point mass m_p sits at the
tip of link 2. With J₁ = I₁ + m₁r₁², J₂ = I₂ + m₂r₂² + m_p·l₂² (link 2 about the elbow),
a = m₂r₂ + m_p·l₂ (its first moment), c₂ = cos θ₂, s₂ = sin θ₂, c₁₂ = cos(θ₁ + θ₂):

    α = J₁ + J₂ + (m₂ + m_p)·l₁²,  β = l₁·a,  δ = J₂
    M(θ)    = [[α + 2β·c₂, δ + β·c₂], [δ + β·c₂, δ]]
    C(θ, θ̇) = β·s₂·[[−θ̇₂, −(θ̇₁ + θ̇₂)], [θ̇₁, 0]],       V = C·θ̇  (Christoffel form)
    G(θ)    = [g₁·cos θ₁ + g₂·c₁₂, g₂·c₁₂],  g₁ = g·(m₁r₁ + (m₂ + m_p)·l₁), g₂ = g·a
    E       = ½·θ̇ᵀM θ̇ + g₁·sin θ₁ + g₂·sin(θ₁ + θ₂)

C is the Christoffel form, so Ṁ − 2C is skew-symmetric. The functions of state and
parameters below are public so tests can check them; the integrator is the semi-implicit
set-valued scheme of :mod:`tdc_plant_sim.joint_friction` (exact stick–slip per joint).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from tdc_control.params import (
    ParamSpec,
    check_choice,
    finite_float,
    joint_array,
    positive_int,
)
from tdc_plant_sim.joint_friction import JointFriction, friction_substeps
from tdc_plant_sim.plant import Array, Measurement, Plant, joint_names_from

GRAVITY_M_S2 = 9.80665
DISTRIBUTIONS = ('point', 'uniform')
DEFAULT_JOINTS = ('joint1', 'joint2')


@dataclass(frozen=True)
class Arm2LinkParams:
    """Immutable physical parameters (SI units); per-joint tuples are (shoulder, elbow)."""

    masses_kg: tuple[float, float] = (2.0, 1.0)
    lengths_m: tuple[float, float] = (0.5, 0.4)
    mass_distribution: str = 'uniform'
    payload_kg: float = 0.0
    gravity_m_s2: float = GRAVITY_M_S2
    viscous_nm_s_rad: tuple[float, float] = (1.0, 0.5)
    coulomb_nm: tuple[float, float] = (1.0, 0.5)
    static_nm: tuple[float, float] | None = None   # None: equal to coulomb_nm
    substeps: int = 10

    def __post_init__(self) -> None:
        joint_array('mass', self.masses_kg, 2, positive=True)
        joint_array('length', self.lengths_m, 2, positive=True)
        check_choice('mass_distribution', self.mass_distribution, DISTRIBUTIONS)
        if finite_float('payload', self.payload_kg) < 0:
            raise ValueError(f'payload: {self.payload_kg!r} must be >= 0')
        finite_float('gravity', self.gravity_m_s2)
        self.friction          # validates the friction levels (static ≥ Coulomb ≥ 0)
        positive_int('substeps', self.substeps)

    @property
    def friction(self) -> JointFriction:
        static = self.coulomb_nm if self.static_nm is None else self.static_nm
        return JointFriction(tuple(map(float, self.viscous_nm_s_rad)),
                             tuple(map(float, self.coulomb_nm)), tuple(map(float, static)))

    def link_inertia(self) -> tuple[float, float, float, float]:
        """(r₁, r₂, I₁, I₂): centre distances (m) and inertias about the centres (kg·m²)."""
        (m1, m2), (l1, l2) = self.masses_kg, self.lengths_m
        if self.mass_distribution == 'point':
            return l1, l2, 0.0, 0.0
        return l1 / 2, l2 / 2, m1 * l1 * l1 / 12, m2 * l2 * l2 / 12

    def coefficients(self) -> tuple[float, float, float, float, float]:
        """(α, β, δ, g₁, g₂) of the module docstring."""
        (m1, m2), (l1, l2) = self.masses_kg, self.lengths_m
        mp = self.payload_kg
        r1, r2, i1, i2 = self.link_inertia()
        j1 = i1 + m1 * r1 * r1
        j2 = i2 + m2 * r2 * r2 + mp * l2 * l2
        a = m2 * r2 + mp * l2
        g = self.gravity_m_s2
        return (j1 + j2 + (m2 + mp) * l1 * l1, l1 * a, j2,
                g * (m1 * r1 + (m2 + mp) * l1), g * a)


# ---------------------------------------------------------------------- closed form
def _mass(theta2: float, k: tuple[float, ...]) -> list[list[float]]:
    alpha, beta, delta = k[0], k[1], k[2]
    bc = beta * math.cos(theta2)
    return [[alpha + 2.0 * bc, delta + bc], [delta + bc, delta]]


def _bias(theta: list[float], omega: list[float], k: tuple[float, ...]) -> list[float]:
    """V(θ, θ̇) + G(θ) as floats."""
    w1, w2 = omega
    bs = k[1] * math.sin(theta[1])
    g12 = k[4] * math.cos(theta[0] + theta[1])
    return [-bs * (2.0 * w1 * w2 + w2 * w2) + k[3] * math.cos(theta[0]) + g12,
            bs * w1 * w1 + g12]


def _pair(name: str, value: Any) -> tuple[float, float]:
    array = joint_array(name, value, 2)
    return float(array[0]), float(array[1])


def mass_matrix(position: Any, params: Arm2LinkParams) -> Array:
    """M(θ) (kg·m²), symmetric positive definite."""
    return np.array(_mass(_pair('position', position)[1], params.coefficients()))


def coriolis_matrix(position: Any, velocity: Any, params: Arm2LinkParams) -> Array:
    """C(θ, θ̇) (N·m·s/rad) in Christoffel form: V = C·θ̇ and Ṁ − 2C is skew-symmetric."""
    theta, (w1, w2) = _pair('position', position), _pair('velocity', velocity)
    bs = params.coefficients()[1] * math.sin(theta[1])
    return np.array([[-bs * w2, -bs * (w1 + w2)], [bs * w1, 0.0]])


def coriolis_vector(position: Any, velocity: Any, params: Arm2LinkParams) -> Array:
    """V(θ, θ̇) = C(θ, θ̇)·θ̇ (N·m)."""
    return coriolis_matrix(position, velocity, params) @ np.array(_pair('velocity', velocity))


def gravity_vector(position: Any, params: Arm2LinkParams) -> Array:
    """G(θ) (N·m): the effort that holds the arm at rest at θ (without friction)."""
    return np.array(_bias(list(_pair('position', position)), [0.0, 0.0],
                          params.coefficients()))


def bias_forces(position: Any, velocity: Any, params: Arm2LinkParams) -> Array:
    """V(θ, θ̇) + G(θ) (N·m), as MuJoCo's ``qfrc_bias``."""
    return np.array(_bias(list(_pair('position', position)), list(_pair('velocity', velocity)),
                          params.coefficients()))


def mass_matrix_rate(position: Any, velocity: Any, params: Arm2LinkParams) -> Array:
    """Ṁ(θ, θ̇) = ∂M/∂θ₂·θ̇₂ (kg·m²/s)."""
    theta, (_, w2) = _pair('position', position), _pair('velocity', velocity)
    d = -params.coefficients()[1] * math.sin(theta[1]) * w2
    return np.array([[2.0 * d, d], [d, 0.0]])


def energy(position: Any, velocity: Any, params: Arm2LinkParams) -> float:
    """Total mechanical energy ½θ̇ᵀMθ̇ + U(θ) (J), U = 0 with both links horizontal."""
    theta, omega = np.array(_pair('position', position)), np.array(_pair('velocity', velocity))
    k = params.coefficients()
    potential = k[3] * math.sin(theta[0]) + k[4] * math.sin(theta[0] + theta[1])
    return float(0.5 * omega @ mass_matrix(theta, params) @ omega + potential)


def forward_dynamics(position: Any, velocity: Any, effort: Any,
                     params: Arm2LinkParams) -> Array:
    """θ̈ = M⁻¹(τ − V − G) without friction (rad/s²)."""
    return np.linalg.solve(mass_matrix(position, params),
                           np.asarray(effort, dtype=float)
                           - bias_forces(position, velocity, params))


@dataclass(frozen=True)
class Arm2LinkState:
    """θ (rad), θ̇ (rad/s) and the effort applied over the last step (N·m), per joint."""

    position_rad: tuple[float, float]
    velocity_rad_s: tuple[float, float]
    effort_nm: tuple[float, float]


def arm_2link_step(state: Arm2LinkState, effort_nm: Any, params: Arm2LinkParams,
                   duration_s: float) -> Arm2LinkState:
    """Advance the arm by ``duration_s`` under constant ``effort_nm`` (zero-order hold)."""
    k = params.coefficients()
    tau = list(_pair('effort', effort_nm))
    theta, omega = friction_substeps(
        list(state.position_rad), list(state.velocity_rad_s), tau,
        lambda q: _mass(q[1], k), lambda q, w: _bias(q, w, k), params.friction,
        duration_s, params.substeps)
    return Arm2LinkState((theta[0], theta[1]), (omega[0], omega[1]), (tau[0], tau[1]))


# ---------------------------------------------------------------------- the plant
class Arm2Link(Plant):
    """The 2-link arm as a :class:`Plant` (joints: shoulder, elbow)."""

    model = 'arm_2link'
    SPECS = (
        ParamSpec('joints', list(DEFAULT_JOINTS), 'string_array',
                  'Joint names (shoulder, elbow).', read_only=True),
        ParamSpec('mass', [2.0, 1.0], 'double_array', 'Link masses m₁, m₂ (kg).',
                  gt=0.0, per_joint=1),
        ParamSpec('length', [0.5, 0.4], 'double_array', 'Link lengths l₁, l₂ (m).',
                  gt=0.0, per_joint=1),
        ParamSpec('mass_distribution', 'uniform', 'string',
                  "point: each link's mass at its tip; uniform: spread along the link.",
                  choices=DISTRIBUTIONS),
        ParamSpec('payload', 0.0, 'double', 'Point mass at the tip of link 2 (kg).',
                  min_value=0.0),
        ParamSpec('gravity', GRAVITY_M_S2, 'double', 'Gravity g (m/s²).'),
        ParamSpec('viscous_friction', [1.0, 0.5], 'double_array',
                  'Viscous friction c per joint (N·m·s/rad).', ge=0.0, per_joint=1),
        ParamSpec('coulomb_friction', [1.0, 0.5], 'double_array',
                  'Coulomb friction F_c per joint (N·m).', ge=0.0, per_joint=1),
        ParamSpec('static_friction', [-1.0], 'double_array',
                  'Static (breakaway) friction F_s ≥ F_c per joint (N·m); negative: equal '
                  'to F_c.', per_joint=1),
        ParamSpec('substeps', 10, 'integer', 'Integrator sub-steps per control period.',
                  min_value=1, read_only=True),
        ParamSpec('initial_position', [0.0, 0.0], 'double_array',
                  'θ(0): shoulder from the horizontal, elbow relative to link 1 (rad).',
                  per_joint=1),
    )
    RUNTIME_PARAMS = ('payload', 'viscous_friction', 'coulomb_friction', 'static_friction')

    def __init__(self, params: Arm2LinkParams = Arm2LinkParams(),
                 joint_names: tuple[str, ...] = DEFAULT_JOINTS,
                 initial_position: Any = (0.0, 0.0)) -> None:
        if len(joint_names) != 2:
            raise ValueError(f'joints: {list(joint_names)!r} must name exactly two joints '
                             'for model arm_2link')
        self.params = params
        self.joint_names = tuple(joint_names)
        self.reset(initial_position)

    @staticmethod
    def _physical(params: Mapping[str, Any], base: Arm2LinkParams) -> Arm2LinkParams:
        changes: dict[str, Any] = {}
        pairs = {'mass': 'masses_kg', 'length': 'lengths_m',
                 'viscous_friction': 'viscous_nm_s_rad', 'coulomb_friction': 'coulomb_nm'}
        for name, field in pairs.items():
            if name in params:
                changes[field] = _pair(name, params[name])
        if 'static_friction' in params:
            static = _pair('static_friction', params['static_friction'])
            # Negative (the default): equal to the Coulomb level, per joint.
            coulomb = changes.get('coulomb_nm', base.coulomb_nm)
            changes['static_nm'] = (static[0] if static[0] >= 0 else coulomb[0],
                                    static[1] if static[1] >= 0 else coulomb[1])
        if 'mass_distribution' in params:
            changes['mass_distribution'] = check_choice(
                'mass_distribution', params['mass_distribution'], DISTRIBUTIONS)
        for name, field in (('payload', 'payload_kg'), ('gravity', 'gravity_m_s2')):
            if name in params:
                changes[field] = finite_float(name, params[name])
        if 'substeps' in params:
            changes['substeps'] = positive_int('substeps', params['substeps'])
        return replace(base, **changes)

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> Arm2Link:
        return cls(cls._physical(params, Arm2LinkParams()),
                   joint_names_from(params, DEFAULT_JOINTS),
                   _pair('initial_position', params.get('initial_position', [0.0, 0.0])))

    def set_runtime_params(self, params: Mapping[str, Any]) -> None:
        super().set_runtime_params(params)
        self.params = self._physical(params, self.params)

    def reset(self, position: Any) -> None:
        theta = _pair('position', position)
        hold = self.holding_effort(theta)
        self.state = Arm2LinkState(theta, (0.0, 0.0), (float(hold[0]), float(hold[1])))

    def holding_effort(self, position: Any) -> Array:
        return gravity_vector(position, self.params)

    def mass_matrix(self, position: Any) -> Array:
        """M(θ) (kg·m²) at ``position``, for ``tdc tune``."""
        return mass_matrix(position, self.params)

    def joint_limits(self) -> tuple[Array, Array]:
        """Configuration range sampled by ``tdc tune``: the arm has no stops, ±π (rad)."""
        return np.full(2, -math.pi), np.full(2, math.pi)

    def step(self, effort: Any, duration: float) -> None:
        self.state = arm_2link_step(self.state, effort, self.params, duration)

    def measure(self) -> Measurement:
        s = self.state
        return Measurement(np.array(s.position_rad), np.array(s.velocity_rad_s),
                           np.array(s.effort_nm))
