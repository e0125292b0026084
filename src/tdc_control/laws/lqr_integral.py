"""The optimal controller with integral action, paper 001 section 3.1 (the baseline).

Design (continuous, per joint, on the nominal plant model of 001-eq. 2): the augmented state
x = [z, θ, θ̇] with ż = θ − θ_r (the tracking form; eq. (3) prints the regulator form
ż_p = y_p, see the README), eq. (4):

    A = [[0, 1, 0], [0, 0, 1], [0, −ω_n², −2ζ_nω_n]],   B = [0, 0, b]ᵀ,

weights Q = diag(q) ⪰ 0, R = r > 0 of eq. (5), and u = −K_opt·x = −K_I·z − K_p·θ − K_d·θ̇ with
K_opt = R⁻¹BᵀP from the algebraic Riccati equation (eq. 6), solved by ``control.lqr``.

Run at period L with the backward-difference velocity θ̇̂(k) = (θ(k) − θ(k−1))/L and the
integrator z(k) = z(k−1) + L·(θ(k) − θ_r(k)). Anti-windup: the law runs in incremental
(velocity) form,

    u(k) = u(k−1) − K_I·L·(θ(k) − θ_r(k)) − K_p·(θ(k) − θ(k−1)) − K_d·(θ̇̂(k) − θ̇̂(k−1)),

with u(k−1) the effort actually applied. Unsaturated this is exactly eq. (6); saturated it
is the integrator clamped at the value that reproduces the applied effort,
z(k−1) = −(u(k−1) + K_p·θ(k−1) + K_d·θ̇̂(k−1))/K_I, so nothing winds up, and a switch from any
other law is bumpless for the same reason. ``internals`` reports no time-delay estimate.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tdc_control.laws.base import COMMON_SPECS, Array, Law, Values, velocity
from tdc_control.laws.filtered_tdc import NOMINAL_B, NOMINAL_OMEGA_N, NOMINAL_ZETA_N
from tdc_control.params import ConfigError, ParamSpec, spec_array

# Default weights: tuned to the bandwidth of the filtered TDC's reference model on the nominal
# plant. With Q = diag(q_z, 0, 0), R = 1 the integral gain is K_I = √(q_z/R) and the product of
# the three closed-loop pole magnitudes is b·K_I; q_z = (ω_r³/b)² puts their geometric mean at
# ω_r = 20 rad/s (poles −19.6, −9.8 ± 17.7j: a Butterworth-like pattern since ω_n ≪ ω_r).
REFERENCE_OMEGA = 20.0
DEFAULT_Q = ((REFERENCE_OMEGA**3 / NOMINAL_B)**2, 0.0, 0.0)
DEFAULT_R = 1.0

LQR_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('lqr.q', list(DEFAULT_Q), 'double_array',
              'Diagonal of Q for [z, θ, θ̇] (001-eq. 5): 3 values, or 3 per joint (joint-major); '
              'must be ≥ 0 (Q positive semidefinite).', ge=0.0, per_joint=3),
    ParamSpec('lqr.r', [DEFAULT_R], 'double_array',
              'R > 0 per joint (001-eq. 5); at least 1e-9, below which the Riccati solve '
              'finds no stabilising solution in double precision.', ge=1e-9, per_joint=1),
    ParamSpec('lqr.b', [NOMINAL_B], 'double_array',
              'Design model: control input gain b (rad/(V·s²)), per joint; at least 1e-9 '
              '(the Riccati solve, as for lqr.r).', ge=1e-9, per_joint=1),
    ParamSpec('lqr.omega_n', [NOMINAL_OMEGA_N], 'double_array',
              'Design model: natural frequency ω_n (rad/s), per joint.', ge=0.0, per_joint=1),
    ParamSpec('lqr.zeta_n', [NOMINAL_ZETA_N], 'double_array',
              'Design model: damping ratio ζ_n, per joint.', ge=0.0, per_joint=1),
)
_SPEC = {spec.name: spec for spec in LQR_SPECS}


def augmented_model(b: float, omega_n: float, zeta_n: float) -> tuple[Array, Array]:
    """(A, B) of 001-eq. (4) on [z, θ, θ̇] with ż = θ − θ_r (θ_r enters separately)."""
    a = np.array([[0.0, 1.0, 0.0],
                  [0.0, 0.0, 1.0],
                  [0.0, -omega_n**2, -2.0 * zeta_n * omega_n]])
    return a, np.array([[0.0], [0.0], [b]])


def lqr_gains(b: float, omega_n: float, zeta_n: float, q: Any, r: float) -> Array:
    """K_opt = [K_I, K_p, K_d] of 001-eq. (6) from ``control.lqr``; ValueError if no
    stabilising solution exists (e.g. the integrator unweighted, q[0] = 0)."""
    import control  # python-control (and scipy) cost a second to import: only when designing

    a, bb = augmented_model(b, omega_n, zeta_n)
    q_values = [float(v) for v in np.asarray(q, dtype=float).reshape(-1)]
    q_matrix = np.diag(q_values)
    r = float(r)
    try:
        gain, _, poles = control.lqr(a, bb, q_matrix, np.array([[float(r)]]))
    except (ValueError, np.linalg.LinAlgError, ArithmeticError) as exc:
        raise ConfigError(f'lqr.q: {q_values!r} with lqr.r {r!r} has no stabilising LQR '
                         f'solution ({exc})') from None
    if not np.all(np.real(poles) < 0):
        raise ConfigError(f'lqr.q: {q_values!r} with lqr.r {r!r}: the LQR loop has poles '
                         f'{np.round(poles, 6).tolist()} not in the open left half-plane '
                         '(weight the integrator: q[0] > 0)')
    return np.asarray(gain, dtype=float).reshape(3)


def lqr_integral_effort(theta_d: Values, theta: Values, theta1: Values, theta2: Values,
                        effort_prev: Values, k_i_l: Values, k_p: Values, k_d: Values,
                        inv_l: Values) -> tuple[Values]:
    """The incremental form of 001-eq. (6) (module docstring), one joint or all: (u(k),)."""
    return (effort_prev - k_i_l * (theta - theta_d) - k_p * (theta - theta1)
            - k_d * (velocity(theta, theta1, inv_l) - velocity(theta1, theta2, inv_l)),)


class LqrIntegral(Law):
    """LQR with integral action, 001-eqs. (3)–(6); see the module docstring."""

    name = 'lqr_integral'
    SPECS = COMMON_SPECS + LQR_SPECS

    def __init__(self, n_joints: int, sample_period: float, lqr_q: Any = DEFAULT_Q,
                 lqr_r: Any = DEFAULT_R, lqr_b: Any = NOMINAL_B,
                 lqr_omega_n: Any = NOMINAL_OMEGA_N, lqr_zeta_n: Any = NOMINAL_ZETA_N,
                 effort_limit: Any = float('inf')) -> None:
        if isinstance(lqr_q, tuple):
            lqr_q = list(lqr_q)
        q = spec_array(_SPEC['lqr.q'], lqr_q, n_joints)     # 3 values (diagonal of Q) or 3n
        r = spec_array(_SPEC['lqr.r'], lqr_r, n_joints)
        b = spec_array(_SPEC['lqr.b'], lqr_b, n_joints)
        omega_n = spec_array(_SPEC['lqr.omega_n'], lqr_omega_n, n_joints)
        zeta_n = spec_array(_SPEC['lqr.zeta_n'], lqr_zeta_n, n_joints)
        gains = np.array([lqr_gains(b[j], omega_n[j], zeta_n[j], q[3 * j:3 * j + 3], r[j])
                          for j in range(n_joints)])
        self.q = q.reshape(n_joints, 3)
        self.r = r
        self.k_i, self.k_p, self.k_d = gains[:, 0], gains[:, 1], gains[:, 2]
        super().__init__(n_joints, sample_period, effort_limit)

    def _constants(self) -> tuple[Any, ...]:
        return self.k_i * self.sample_period, self.k_p, self.k_d, self._inv_l

    def _equation(self, theta_d: Values, theta: Values, effort_prev: Values,
                  velocity_ref: Any, acceleration_ref: Any, constants: tuple[Values, ...]
                  ) -> tuple[Values, Values, Any]:
        (raw,) = self._run(lqr_integral_effort, theta_d, theta, self._theta1_v,
                           self._theta2_v, effort_prev, *constants)
        return raw, self._nan_v, None

    @property
    def integrator(self) -> Array:
        """z(k) of the last sample, recovered from the applied effort (rad·s)."""
        theta = self._theta1
        velocity = (self._theta1 - self._theta2) * self._inv_l
        with np.errstate(divide='ignore', invalid='ignore'):
            return -(self._effort_prev + self.k_p * theta + self.k_d * velocity) / self.k_i
