"""The azimuth axis of paper 001's frictionless positioning device (eqs. 1–2).

    J·θ̈ + C_m·θ̇ + K_m·θ = K_cm·K_T·u,   J = J_m + m·r²,

i.e. θ̈ = −ω_n²·θ − 2ζ_n·ω_n·θ̇ + b·u with ω_n = √(K_m/J), ζ_n = C_m/(2·J·ω_n),
b = K_cm·K_T/J (001-eq. 2). The input u is the control voltage (V), held by a zero-order hold;
θ is in radians (the paper's K_θ = 180/π converts to degrees; this package works in radians,
so b = 1500 deg/(V·s²) of the paper is 26.18 rad/(V·s²) here).

The paper gives no physical values. The defaults (stated in the issue that specifies this
stage) are J_m = 0.01 kg·m², ω_n = 5 rad/s, ζ_n = 0.05 and b = 26.18 rad/(V·s²) at the
nominal inertia, hence C_m = 2ζ_nω_nJ_m = 0.005 N·m·s/rad, K_m = ω_n²J_m = 0.25 N·m/rad and
K_cm·K_T = b·J_m = 0.2618 N·m/V. A working piece of mass m at the arm radius r (default
0.2 m) adds m·r² to J, so b, ω_n and ζ_n change as physics says (the paper's cases: 0, 95 g,
120 g).

Discretisation is exact: for every step duration h the pair (Φ, Γ) = ZOH of (A, B) comes
from ``scipy.linalg.expm`` of the block matrix [[A, B], [0, 0]]·h, computed once and cached
until the inertia changes.

Measurement: the resolver angle, optionally with white Gaussian noise (seeded), quantised to
the resolver resolution (default 1 arcmin = π/10800 rad; a 16-bit resolver-to-digital
converter gives 2π/2¹⁶ rad; 0 turns quantisation off). The velocity is not measured
(``Measurement.velocity`` is None): the laws estimate it by backward differences.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from tdc_control.laws.azimuth_nominal import DEG, NOMINAL_B_RAD, NOMINAL_OMEGA_N, NOMINAL_ZETA_N
from tdc_control.params import ParamSpec, finite_float, positive_float
from tdc_plant_sim.plant import Array, Measurement, Plant, joint_names_from

ARCMIN_RAD = DEG / 60.0
RDC_16BIT_RAD = 2.0 * math.pi / 2**16
PAPER_B_RAD = NOMINAL_B_RAD

NOMINAL_INERTIA = 0.01          # J_m (kg·m²)


@dataclass(frozen=True)
class AzimuthStageParams:
    """Physical parameters (SI units; torque gain in N·m/V)."""

    inertia: float = NOMINAL_INERTIA                                          # J_m
    damping: float = 2.0 * NOMINAL_ZETA_N * NOMINAL_OMEGA_N * NOMINAL_INERTIA  # C_m
    stiffness: float = NOMINAL_OMEGA_N**2 * NOMINAL_INERTIA                   # K_m
    torque_gain: float = PAPER_B_RAD * NOMINAL_INERTIA                        # K_cm·K_T
    added_mass: float = 0.0                                                   # m (kg)
    arm_radius: float = 0.2                                                   # r (m)

    def __post_init__(self) -> None:
        positive_float('inertia', self.inertia)
        positive_float('torque_gain', self.torque_gain)
        for name in ('damping', 'stiffness', 'added_mass', 'arm_radius'):
            value = getattr(self, name)
            if finite_float(name, value) < 0:
                raise ValueError(f'{name}: {value!r} must be >= 0')

    @property
    def total_inertia(self) -> float:
        """J = J_m + m·r² (kg·m²)."""
        return self.inertia + self.added_mass * self.arm_radius**2

    @property
    def b(self) -> float:
        """Control input gain b = K_cm·K_T/J (rad/(V·s²))."""
        return self.torque_gain / self.total_inertia

    @property
    def omega_n(self) -> float:
        """ω_n = √(K_m/J) (rad/s)."""
        return math.sqrt(self.stiffness / self.total_inertia)

    @property
    def zeta_n(self) -> float:
        """ζ_n = C_m/(2·J·ω_n) (C_m/(2·√(K_m·J)); 0 when K_m = 0 and C_m = 0)."""
        root = math.sqrt(self.stiffness * self.total_inertia)
        return self.damping / (2.0 * root) if root > 0 else math.inf if self.damping else 0.0

    def state_space(self) -> tuple[Array, Array]:
        """(A, B) of 001-eq. (2) for x = [θ, θ̇], u in volts."""
        j = self.total_inertia
        a = np.array([[0.0, 1.0], [-self.stiffness / j, -self.damping / j]])
        b = np.array([[0.0], [self.torque_gain / j]])
        return a, b


def zoh_discretise(a: Array, b: Array, period: float) -> tuple[Array, Array]:
    """Exact ZOH: Φ = e^{A·h}, Γ = ∫₀ʰ e^{A·s} ds·B, from one matrix exponential."""
    n, m = b.shape
    block = np.zeros((n + m, n + m))
    block[:n, :n] = a
    block[:n, n:] = b
    import scipy.linalg  # a second of import for the one model that needs it
    expm = scipy.linalg.expm(block * period)
    return expm[:n, :n], expm[:n, n:]


class AzimuthStage(Plant):
    """001's azimuth axis as a :class:`Plant` (one joint, input in volts)."""

    model = 'azimuth_stage'
    SPECS = (
        ParamSpec('joints', ['azimuth'], 'string_array', 'Joint name (one joint).',
                  read_only=True),
        ParamSpec('inertia', NOMINAL_INERTIA, 'double',
                  'Polar moment of inertia J_m without added mass (kg·m²).', gt=0.0),
        ParamSpec('damping', AzimuthStageParams.damping, 'double',
                  'Torsional damping C_m (N·m·s/rad); default 2·ζ_n·ω_n·J_m.', min_value=0.0),
        ParamSpec('stiffness', AzimuthStageParams.stiffness, 'double',
                  'Torsional stiffness K_m (N·m/rad); default ω_n²·J_m.', min_value=0.0),
        ParamSpec('torque_gain', AzimuthStageParams.torque_gain, 'double',
                  'Torque path K_cm·K_T (N·m/V); default b·J_m with b = 26.18 rad/(V·s²) '
                  '(1500 deg/(V·s²)).', gt=0.0),
        ParamSpec('added_mass', 0.0, 'double',
                  'Working piece at the arm end m (kg); adds m·r² to the inertia '
                  '(paper cases: 0, 0.095, 0.120). Changeable at run time.', min_value=0.0),
        ParamSpec('arm_radius', 0.2, 'double', 'Radius r of the added mass (m).',
                  min_value=0.0),
        ParamSpec('input_limit', 10.0, 'double',
                  'Amplifier input range |u| ≤ limit (V); the applied (clamped) voltage is '
                  'what the plant reports.', gt=0.0),
        ParamSpec('resolver_resolution', ARCMIN_RAD, 'double',
                  'Resolver quantisation step (rad): 1 arcmin = 2.909e-4 (default); a 16-bit '
                  'RDC gives 2π/2¹⁶ = 9.587e-5; 0 disables quantisation.', min_value=0.0),
        ParamSpec('noise_std', 0.0, 'double',
                  'White measurement noise standard deviation before quantisation (rad).',
                  min_value=0.0),
        ParamSpec('noise_seed', 0, 'integer', 'Seed of the measurement noise generator.'),
        ParamSpec('initial_position', 0.0, 'double', 'θ(0) (rad).'),
    )
    RUNTIME_PARAMS = ('added_mass', 'arm_radius', 'noise_std')

    _PHYSICAL = ('inertia', 'damping', 'stiffness', 'torque_gain', 'added_mass', 'arm_radius')

    def __init__(self, params: AzimuthStageParams = AzimuthStageParams(),
                 joint_names: tuple[str, ...] = ('azimuth',), input_limit: float = 10.0,
                 resolver_resolution: float = ARCMIN_RAD, noise_std: float = 0.0,
                 noise_seed: int = 0, initial_position: float = 0.0) -> None:
        if len(joint_names) != 1:
            raise ValueError(f'joints: {list(joint_names)!r} must name exactly one joint '
                             'for model azimuth_stage')
        self.joint_names = tuple(joint_names)
        self.input_limit = positive_float('input_limit', input_limit)
        self.resolver_resolution = _non_negative('resolver_resolution', resolver_resolution)
        self.noise_std = _non_negative('noise_std', noise_std)
        if isinstance(noise_seed, bool) or not isinstance(noise_seed, (int, np.integer)):
            raise ValueError(f'noise_seed: {noise_seed!r} must be an integer')
        self._seed = int(noise_seed)
        self._set_physical(params)
        self.reset([initial_position])

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> AzimuthStage:
        physical = cls._physical(params, AzimuthStageParams())
        return cls(physical, joint_names_from(params, ('azimuth',)),
                   params.get('input_limit', 10.0),
                   params.get('resolver_resolution', ARCMIN_RAD),
                   params.get('noise_std', 0.0), params.get('noise_seed', 0),
                   finite_float('initial_position', params.get('initial_position', 0.0)))

    @classmethod
    def _physical(cls, params: Mapping[str, Any], base: AzimuthStageParams
                  ) -> AzimuthStageParams:
        changes = {name: finite_float(name, params[name]) for name in cls._PHYSICAL
                   if name in params}
        return replace(base, **changes)

    def _set_physical(self, params: AzimuthStageParams) -> None:
        self.params = params
        self._a, self._b = params.state_space()
        self._zoh: dict[float, tuple[Array, Array]] = {}   # step duration → (Φ, Γ)

    def set_runtime_params(self, params: Mapping[str, Any]) -> None:
        """Change the added mass / arm radius (recomputes the ZOH) or the noise level."""
        super().set_runtime_params(params)
        if 'noise_std' in params:
            self.noise_std = _non_negative('noise_std', params['noise_std'])
        physical = self._physical(params, self.params)
        if physical != self.params:
            self._set_physical(physical)

    def discretisation(self, period: float) -> tuple[Array, Array]:
        """(Φ, Γ): the exact ZOH of (A, B) for a step of ``period`` seconds (cached)."""
        pair = self._zoh.get(period)
        if pair is None:
            pair = zoh_discretise(self._a, self._b, positive_float('duration', period))
            self._zoh[period] = pair
        return pair

    def reset(self, position: Any) -> None:
        theta = finite_float('position', np.asarray(position, dtype=float).reshape(-1)[0])
        self._x = np.array([theta, 0.0])
        self._u = float(self.holding_effort([theta])[0])
        self._rng = np.random.default_rng(self._seed)

    def holding_effort(self, position: Any) -> Array:
        """u = K_m·θ/(K_cm·K_T): the voltage that balances the torsional stiffness."""
        theta = float(np.asarray(position, dtype=float).reshape(-1)[0])
        return np.array([self.params.stiffness * theta / self.params.torque_gain])

    def step(self, effort: Any, duration: float) -> None:
        value = float(np.asarray(effort, dtype=float).reshape(-1)[0])
        if not math.isfinite(value):
            raise ValueError(f'effort: {value!r} must be finite')
        self._u = min(max(value, -self.input_limit), self.input_limit)
        phi, gamma = self.discretisation(duration)
        self._x = phi @ self._x + gamma[:, 0] * self._u

    @property
    def state(self) -> Array:
        """True [θ (rad), θ̇ (rad/s)] (not what the sensors see)."""
        return self._x.copy()

    def measure(self) -> Measurement:
        theta = float(self._x[0])
        if self.noise_std > 0:
            theta += self.noise_std * float(self._rng.standard_normal())
        q = self.resolver_resolution
        if q > 0:
            theta = q * math.floor(theta / q + 0.5)
        return Measurement(np.array([theta]), None, np.array([self._u]))


def _non_negative(name: str, value: Any) -> float:
    number = finite_float(name, value)
    if number < 0:
        raise ValueError(f'{name}: {value!r} must be >= 0')
    return number
