"""Step-response metrics (pure numpy): overshoot, 2 % settling time, steady-state error.

For a step of size A = θ_final − θ_initial applied at t₀ (per joint):

- overshoot (%) = 100·max(0, max over t ≥ t₀ of (θ − θ_final)·sgn A)/|A|;
- settling time (s) = the time after t₀ from which |θ − θ_final| stays ≤ band·|A|
  (band = 2 %), measured to the first sample of that final stretch; NaN if the response
  never settles inside the record (it is outside the band at the last sample);
- steady-state error (rad) = |θ_final − mean θ over the last ``tail`` fraction of the record|
  (a mean, so a resolver toggling between two codes gives the mean offset, not one count).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

Array = np.ndarray


@dataclass(frozen=True)
class StepMetrics:
    """Per-joint metrics of one step response (lists of length n)."""

    step_time_s: float
    step_size_rad: list[float]
    overshoot_pct: list[float]
    settling_time_s: list[float]
    steady_state_error_rad: list[float]


def step_metrics(time_s: Array, reference: Array, position: Array, band: float = 0.02,
                 tail: float = 0.1) -> StepMetrics | None:
    """Metrics of the step in ``reference`` (shape (ticks, n)); None if it is no single step.

    A single step: the reference takes exactly two values per joint, changing once at the
    same tick for every joint that moves (at least one must).
    """
    time_s = np.asarray(time_s, dtype=float).reshape(-1)
    reference = np.asarray(reference, dtype=float).reshape(len(time_s), -1)
    position = np.asarray(position, dtype=float).reshape(reference.shape)
    if len(time_s) < 3 or not 0 < band < 1 or not 0 < tail <= 1:
        return None
    changes = np.flatnonzero(np.any(np.diff(reference, axis=0) != 0.0, axis=1))
    if changes.size != 1:
        return None
    k0 = int(changes[0]) + 1
    final = reference[-1]
    size = final - reference[0]
    after = position[k0:]
    tail_start = max(int(len(time_s) * (1.0 - tail)), k0)
    overshoot, settling, sse = [], [], []
    for j in range(reference.shape[1]):
        steady = abs(float(final[j] - np.mean(position[tail_start:, j])))
        sse.append(steady)
        amplitude = abs(float(size[j]))
        if amplitude == 0.0:
            overshoot.append(0.0)
            settling.append(0.0)
            continue
        excess = (after[:, j] - final[j]) * math.copysign(1.0, float(size[j]))
        overshoot.append(100.0 * max(0.0, float(np.max(excess))) / amplitude)
        outside = np.flatnonzero(np.abs(after[:, j] - final[j]) > band * amplitude)
        if outside.size == 0:
            settling.append(0.0)
        elif outside[-1] == len(after) - 1:
            settling.append(math.nan)
        else:
            settling.append(float(time_s[k0 + outside[-1] + 1] - time_s[k0]))
    return StepMetrics(float(time_s[k0]), size.tolist(), overshoot, settling, sse)
