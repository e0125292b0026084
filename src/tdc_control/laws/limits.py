"""The limits on a law's effort: saturation |τ| ≤ limit, and the slew limit after a switch.

The slew limit, |τ(k) − τ(k−1)| ≤ limit on the first ticks after a law of another family
took over, starts at the step the loop was making and doubles each tick, for a given number
of ticks or until it exceeds the effort range (see ``Law.SLEW_TICKS``): the first commands
start from the applied effort and move no faster than the loop was moving.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tdc_control.laws.vectors import Array, PathVectors, Values


class Saturation:
    """|τ| ≤ ``effort_limit`` per joint, clamped in the path's representation."""

    def __init__(self, effort_limit: Array, vectors: PathVectors) -> None:
        self.effort_limit = effort_limit
        self.limited = bool(np.isfinite(effort_limit).any())
        self.scalar = vectors.scalar
        self._floor_v = vectors.constant(-effort_limit)
        self._limit_v = vectors.constant(effort_limit)
        self._limit_min = float(np.min(effort_limit))
        self._floor_min = -self._limit_min

    def clamp(self, raw: Values) -> Values:
        """τ(k) clamped to ±``effort_limit`` (on floats, ``raw`` itself when every joint is
        within the smallest limit)."""
        if not self.limited:
            return raw
        if self.scalar:
            # Within the smallest limit no joint saturates: two comparisons, no clamping.
            if self._floor_min <= min(raw) and max(raw) <= self._limit_min:
                return raw
            return tuple(map(min, map(max, raw, self._floor_v), self._limit_v))
        return np.minimum(np.maximum(raw, -self.effort_limit), self.effort_limit)


@dataclass(frozen=True)
class SlewLimit:
    """The limit on |τ(k) − τ(k−1)| per joint for the next tick, and the ticks it has left."""

    limit: Array
    ticks_left: int

    @classmethod
    def start(cls, effort_step: Array, effort_prev: Array, ticks: int) -> SlewLimit:
        """Start from the step ``effort_step`` per joint, for at most ``ticks`` ticks."""
        # never a zero limit: a loop at rest still gets moving (doubling from a floor)
        floor = 1e-6 * np.maximum(1.0, np.abs(effort_prev))
        return cls(np.maximum(effort_step, floor), ticks)

    def apply(self, effort: Values, effort_prev: Array, effort_limit: Array, scalar: bool
              ) -> tuple[Values, SlewLimit | None]:
        """(τ(k) moved from τ(k−1) = ``effort_prev`` by at most the limit, the limit of the
        next tick or None when it is over). On arrays on both paths (a few ticks per switch),
        so float and array paths give the same bits; a tuple of floats when ``scalar``."""
        limit = self.limit
        limited = np.minimum(np.maximum(np.asarray(effort, dtype=float), effort_prev - limit),
                             effort_prev + limit)
        ticks_left = self.ticks_left - 1
        wider = 2.0 * limit
        done = ticks_left <= 0 or bool(np.all(wider > 2.0 * effort_limit))
        return (tuple(limited.tolist()) if scalar else limited,
                None if done else SlewLimit(wider, ticks_left))
