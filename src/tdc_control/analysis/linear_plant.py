"""The plant linearised at a pose: M(q), joint damping, gravity stiffness, and its exact
zero-order-hold discretisation with a transport latency.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from tdc_control.params import ConfigError, positive_float

Array = np.ndarray


# ------------------------------------------------------------------ the plant
@dataclass(frozen=True)
class LinearPlant:
    """M·δθ̈ + D·δθ̇ + K·δθ = δτ about a pose at rest (SI; n × n matrices)."""

    mass: Array
    damping: Array
    stiffness: Array

    @property
    def n_joints(self) -> int:
        return int(self.mass.shape[0])

    def state_space(self) -> tuple[Array, Array]:
        """(A, B) for x = [δθ, δθ̇]."""
        n = self.n_joints
        inverse = np.linalg.inv(self.mass)
        a = np.block([[np.zeros((n, n)), np.eye(n)],
                      [-inverse @ self.stiffness, -inverse @ self.damping]])
        return a, np.vstack([np.zeros((n, n)), inverse])


# The run-time parameter that is each plant model's payload.
PAYLOAD_PARAMS = {'arm_1dof': 'mass', 'arm_2link': 'payload', 'azimuth_stage': 'added_mass',
                  'mujoco': 'mujoco.payload_mass'}


def set_payload(plant: Any, payload: float) -> None:
    """Set the plant's payload (:data:`PAYLOAD_PARAMS`: kg, or kg·m² inertia for arm_1dof's
    point mass); a plant without one is a ValueError."""
    name = PAYLOAD_PARAMS.get(plant.model)
    if name is None or name not in plant.RUNTIME_PARAMS:
        raise ConfigError(f'--payload: model {plant.model!r} has no payload parameter')
    try:
        plant.set_runtime_params({name: float(payload)})
    except ValueError as exc:
        raise ConfigError(f'--payload {payload:g}: {exc}') from None


def joint_damping(plant: Any) -> Array:
    """Viscous joint damping (N·m·s/rad) per joint of a plant model, as a diagonal matrix."""
    model = plant.model
    if model == 'arm_1dof':
        return np.array([[plant.params.viscous_nm_s_rad]])
    if model == 'arm_2link':
        return np.diag(np.asarray(plant.params.viscous_nm_s_rad, dtype=float))
    if model == 'azimuth_stage':
        return np.array([[plant.params.damping / plant.params.torque_gain]])
    if model == 'mujoco':
        return np.diag(plant.joint_damping())
    raise ConfigError(f'model: {model!r} has no linear model for tdc analyze')


def mass_matrix_of(plant: Any, position: Array) -> Array:
    """M(θ) (kg·m², armature included) of a plant model; azimuth stage: J/(K_cm·K_T)."""
    model = plant.model
    if model == 'arm_1dof':
        return np.array([[plant.params.inertia_kg_m2]])
    if model == 'azimuth_stage':
        return np.array([[1.0 / plant.params.b]])
    mass_matrix = getattr(plant, 'mass_matrix', None)
    if mass_matrix is None:
        raise ConfigError(f'model: {model!r} has no mass matrix M(θ)')
    return np.asarray(mass_matrix(position), dtype=float)


def linearise(plant: Any, position: Any, step_rad: float = 1e-6) -> LinearPlant:
    """The plant at rest at ``position`` (rad): M(θ), the damping, K_g = ∂G/∂θ."""
    theta = np.asarray(position, dtype=float).reshape(-1)
    n = plant.n_joints
    if theta.shape != (n,) or not np.isfinite(theta).all():
        raise ConfigError(f'pose: {theta.tolist()!r} must be {n} finite joint angles (joints '
                          f'{", ".join(plant.joint_names)})')
    mass = mass_matrix_of(plant, theta)
    if plant.model == 'azimuth_stage':
        stiffness = np.array([[plant.params.stiffness / plant.params.torque_gain]])
    else:
        stiffness = np.empty((n, n))
        for j in range(n):
            dq = np.zeros(n)
            dq[j] = step_rad
            stiffness[:, j] = (plant.holding_effort(theta + dq)
                               - plant.holding_effort(theta - dq)) / (2.0 * step_rad)
        stiffness = 0.5 * (stiffness + stiffness.T)
    return LinearPlant(mass, joint_damping(plant), stiffness)


def small_expm(matrix: Array, terms: int = 14) -> Array:
    """e^X by scaling and squaring of a Taylor series (numpy only), for the small matrices
    here (≤ 3n × 3n, ‖X‖ ≲ 1). scipy.linalg.expm gives the same to ~1e-14 (tested) but goes
    through scipy's own BLAS, whose thread start-up costs milliseconds per call on a loaded
    host; the edge searches call this thousands of times."""
    norm = float(np.max(np.sum(np.abs(matrix), axis=1))) if matrix.size else 0.0
    squarings = max(0, int(math.ceil(math.log2(norm / 0.25)))) if norm > 0.25 else 0
    x = matrix / (2.0 ** squarings)
    result = np.eye(matrix.shape[0])
    term = np.eye(matrix.shape[0])
    for k in range(1, terms + 1):
        term = term @ x / k
        result = result + term
    for _ in range(squarings):
        result = result @ result
    return result


def delayed_zoh(a: Array, b: Array, period: float, latency: float
                ) -> tuple[Array, Array, Array, int, float]:
    """(Φ, Γ₀, Γ₁, m, d') of the module docstring: ZOH with the input split at the delay."""
    period = positive_float('sample_period', period)
    if not math.isfinite(latency) or latency < 0:
        raise ConfigError(f'latency: {latency!r} must be finite and >= 0 (s)')
    whole = int(math.floor(latency / period + 1e-12))
    frac = max(latency - whole * period, 0.0)
    if frac < 1e-12 * period:
        frac = 0.0
    ns, ni = a.shape[0], b.shape[1]

    def integral(h: float) -> tuple[Array, Array]:
        """(e^{Ah}, ∫₀ʰ e^{As} ds·B)."""
        block = np.zeros((ns + ni, ns + ni))
        block[:ns, :ns], block[:ns, ns:] = a, b
        e = small_expm(block * h)
        return e[:ns, :ns], e[:ns, ns:]

    phi, _ = integral(period)
    phi_rest, gamma0 = integral(period - frac)
    _, gamma_frac = integral(frac)
    return phi, gamma0, phi_rest @ gamma_frac, whole, frac
