"""Per-joint vectors of a law, checked and in the representation of its path.

A law runs its kernel on Python floats for a few joints and on arrays for more
(:mod:`tdc_control.laws.base`). :class:`PathVectors` turns what a caller passes (a list, an
array, one number for all joints) into a float array of length n, or into the path's
representation (a list of floats, or an array), and refuses anything else with a ValueError
naming the input.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NoReturn

import numpy as np

Array = np.ndarray
# A per-joint vector on the hot path: a list (or tuple) of floats, or an array.
Values = Any


@dataclass(frozen=True, slots=True)
class PathVectors:
    """Conversions to vectors of ``n_joints`` values; ``scalar``: the path on Python floats."""

    n_joints: int
    scalar: bool

    def input(self, name: str, value: Any) -> Values:
        """A per-joint input in the path's representation (a copy), or a ValueError."""
        if self.scalar:
            if (type(value) is np.ndarray and value.dtype == np.float64
                    and value.shape == (self.n_joints,)):
                return value.tolist()
            return self.array(name, value).tolist()
        return self.array(name, value)

    def optional(self, name: str, value: Any) -> Values:
        """An optional per-joint input (θ̇_d, θ̈_d): None per joint when not given."""
        if value is not None:
            return self.input(name, value)
        return [None] * self.n_joints if self.scalar else None

    def constant(self, value: Any) -> Values:
        """A per-joint constant (array, or a number broadcast) in the path's representation."""
        array = np.broadcast_to(np.asarray(value, dtype=float), (self.n_joints,))
        return array.tolist() if self.scalar else np.array(array)

    def finite(self, name: str, value: Any) -> Array:
        """``value`` as a finite float array of length n, or a ValueError naming ``name``."""
        array = self.array(name, value)
        if not math.isfinite(np.add.reduce(array)):
            raise ValueError(f'{name}: {value!r} must be finite')
        return array

    def array(self, name: str, value: Any) -> Array:
        """``value`` as a float array of length n (a copy), or a ValueError naming ``name``."""
        if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (
                self.n_joints,):
            array = value.copy()
        else:
            try:
                array = np.asarray(value, dtype=float).reshape(-1)
            except (TypeError, ValueError):
                raise ValueError(f'{name}: {value!r} is not a list of numbers') from None
            if array.size == 1 and self.n_joints > 1:
                array = np.full(self.n_joints, array[0])
            if array.shape != (self.n_joints,):
                raise ValueError(f'{name}: {value!r} has {array.size} values; expected '
                                 f'{self.n_joints}')
        return array


def reject_non_finite(raw: Values, **inputs: Any) -> NoReturn:
    """Refuse a sample whose τ is not finite: name the first non-finite input, or, when
    every input is finite, the loop that has blown up."""
    for name, value in inputs.items():
        if value is not None and not np.all(np.isfinite(np.asarray(value, dtype=float))):
            raise ValueError(f'{name}: {value!r} must be finite')
    raise ValueError(f'effort: the law computed a non-finite τ {np.asarray(raw)!r} from '
                     'finite inputs (the loop has blown up)')
