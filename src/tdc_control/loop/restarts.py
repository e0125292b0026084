"""The law's sample history when the stream of samples breaks: after a gap or skipped samples
the difference quotients of the time-delay estimate (000-eqs. 3-4: θ̈(k−1) from θ(k), θ(k−1),
θ(k−2)) would otherwise see a step that never happened."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from tdc_control.laws import Law
from tdc_control.laws.base import LawHistory
from tdc_control.loop.envelope import Sample


def resumed_history(law: Law, sample: Sample,
                    reference_back: Callable[[int], np.ndarray]) -> LawHistory:
    """The law's history as if the arm had moved at its measured velocity (at rest if
    none): θ(k−1) = θ − θ̇·L, θ(k−2) = θ − 2θ̇·L; θ_d(k−1), θ_d(k−2) = ``reference_back(1)``,
    ``reference_back(2)`` (the reference one and two periods earlier); τ(k−1) the measured
    effort where the sample has one. The law's other state (TDCIM's Σe*, filter states) is
    kept: it is an integral, not a difference quotient, and dropping it on every missed
    sample would lose the disturbance estimate.

    """
    period = law.sample_period
    velocity = (sample.velocity if sample.velocity is not None
                else np.zeros_like(sample.position))
    history = law.history()
    history.position_prev = sample.position - velocity * period
    history.position_prev2 = sample.position - 2.0 * velocity * period
    history.reference_prev = reference_back(1)
    history.reference_prev2 = reference_back(2)
    if sample.effort is not None:
        history.effort_prev = sample.effort.copy()
    return history
