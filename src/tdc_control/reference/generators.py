"""Reference generators θ_d(t), evaluated at the control tick's time.

All work in radians, per joint (parameters of length 1 broadcast). Where the generator has
closed-form derivatives θ̇_d, θ̈_d it gives them (TDC uses them, 000-eq. 5); a step does not.

- ``eq33``: paper 000 eq. (33), θ_d = A·(1 − e^(−2πf·s))·sin(−2πf·s), s = t − t₀, with
  A = 10° = 0.1745 rad and f = 1/5 Hz in the paper (it writes degrees; we work in radians).
- ``step``: θ_d = offset + A for t ≥ t₀, else offset.
- ``sine``: θ_d = offset + A·sin(2πf·s) for t ≥ t₀, else offset.
- ``hold``: θ_d = offset.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from tdc_control.params import ParamSpec, spec_array

Array = np.ndarray

GENERATORS = ('eq33', 'step', 'sine', 'hold')

REFERENCE_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('reference.generator', 'eq33', 'string',
              'Built-in reference: eq33 (paper 000 eq. 33), step, sine, hold.',
              choices=GENERATORS),
    ParamSpec('reference.amplitude', [math.radians(10.0)], 'double_array',
              'Amplitude A per joint (rad); eq33 in the paper: 10° = 0.1745 rad.', per_joint=1),
    ParamSpec('reference.frequency', [0.2], 'double_array',
              'Frequency f per joint (Hz) for eq33 and sine; eq33 in the paper: 1/5 Hz.',
              ge=0.0, per_joint=1),
    ParamSpec('reference.start_time', 0.0, 'double',
              'Time t₀ (s) at which the motion (or the step) starts.'),
    ParamSpec('reference.offset', [0.0], 'double_array',
              'Offset per joint (rad): the held position before t₀ and for hold.', per_joint=1),
)
_SPEC = {spec.name: spec for spec in REFERENCE_SPECS}


def tick_time_s(delta_ns: int | Any, sample_period: float) -> Any:
    """Generator time (s) of a tick stamped ``delta_ns`` after the first one.

    k·L when the stamp is on the period grid — bit for bit the in-process loop's time
    (Δns·1e-9 differs from k·L in the last bit for about a third of the ticks) — else
    Δns·1e-9. Works on an int or an integer numpy array.
    """
    period_ns = int(round(sample_period * 1e9))
    if isinstance(delta_ns, (int, np.integer)):
        # One tick (the nodes' per-tick path): Python integers, no numpy dispatch. The
        # same IEEE products as the array branch: int → double is exact below 2**53.
        ticks, rest = divmod(int(delta_ns), period_ns)
        return ticks * sample_period if rest == 0 else int(delta_ns) * 1e-9
    ticks, rest = np.divmod(delta_ns, period_ns)
    on_grid = ticks * sample_period
    off_grid = np.asarray(delta_ns) * 1e-9
    return np.where(rest == 0, on_grid, off_grid)


@dataclass(frozen=True)
class ReferenceSample:
    """θ_d, and θ̇_d, θ̈_d where the generator defines them (else None)."""

    position: Array
    velocity: Array | None
    acceleration: Array | None


class Reference:
    """A built-in generator; ``sample(t)`` for one tick, ``sample_many(times)`` for a grid."""

    def __init__(self, generator: str, n_joints: int, amplitude: Any = math.radians(10.0),
                 frequency: Any = 0.2, start_time: float = 0.0, offset: Any = 0.0) -> None:
        self.generator = _SPEC['reference.generator'].check(generator)
        self.n_joints = n_joints
        self.amplitude = spec_array(_SPEC['reference.amplitude'], amplitude, n_joints)
        self.frequency = spec_array(_SPEC['reference.frequency'], frequency, n_joints)
        self.start_time = float(_SPEC['reference.start_time'].check(start_time))
        self.offset = spec_array(_SPEC['reference.offset'], offset, n_joints)
        self._omega = 2.0 * math.pi * self.frequency

    @classmethod
    def from_params(cls, params: Mapping[str, Any], n_joints: int) -> Reference:
        def get(name: str) -> Any:
            spec = next(s for s in REFERENCE_SPECS if s.name == name)
            return params.get(name, spec.default)
        return cls(get('reference.generator'), n_joints, get('reference.amplitude'),
                   get('reference.frequency'), get('reference.start_time'),
                   get('reference.offset'))

    @property
    def has_derivatives(self) -> bool:
        return self.generator != 'step'

    def sample(self, time_s: float) -> ReferenceSample:
        """θ_d, θ̇_d, θ̈_d at one tick: arrays of shape (n_joints,).

        The per-tick path of the nodes; the same element-wise arithmetic as
        :meth:`sample_many`, so a live loop and the in-process loop agree bit for bit.
        """
        s = time_s - self.start_time
        zeros = np.zeros(self.n_joints)
        if self.generator == 'step':
            return ReferenceSample(self.offset + (self.amplitude if s >= 0.0 else 0.0),
                                   None, None)
        if self.generator == 'hold' or s < 0.0:
            return ReferenceSample(self.offset + zeros, zeros, zeros.copy())
        position, velocity, acceleration = self._motion(s)
        return ReferenceSample(self.offset + position, velocity, acceleration)

    def sample_many(self, times_s: Array) -> tuple[Array, Array | None, Array | None]:
        """θ_d, θ̇_d, θ̈_d at each time: arrays of shape (len(times), n_joints)."""
        s = np.asarray(times_s, dtype=float).reshape(-1, 1) - self.start_time
        started = s >= 0.0
        zeros = np.zeros((s.shape[0], self.n_joints))
        if self.generator == 'hold':
            return self.offset + zeros, zeros, zeros.copy()
        if self.generator == 'step':
            return self.offset + np.where(started, self.amplitude, 0.0), None, None
        position, velocity, acceleration = self._motion(np.where(started, s, 0.0))
        return (self.offset + np.where(started, position, 0.0),
                np.where(started, velocity, 0.0), np.where(started, acceleration, 0.0))

    def _motion(self, s: Any) -> tuple[Array, Array, Array]:
        """θ_d − offset, θ̇_d, θ̈_d of sine and eq33 after an elapsed time s ≥ 0."""
        a, w = self.amplitude, self._omega
        ws = w * s
        sin, cos = np.sin(ws), np.cos(ws)
        if self.generator == 'sine':
            return a * sin, a * w * cos, -a * w * w * sin
        # eq. (33): θ = −A(1 − e)sin(ws), e = e^(−ws); derivatives in closed form.
        decay = np.exp(-ws)
        return (-a * (1.0 - decay) * sin,
                -a * w * (decay * sin + (1.0 - decay) * cos),
                -a * w * w * (2.0 * decay * cos - sin))
