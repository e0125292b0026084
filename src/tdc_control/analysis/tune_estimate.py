"""``tdc tune`` on a loop with a delay: the time-delay estimate and M̄ chosen together.

With a loop delay (a stock ros2_control chain: one period) which effort the estimate pairs
with θ̈(k−1) (``tde_effort``, :mod:`tdc_control.laws.tde_effort`) decides whether any M̄ is
stable at all: at TDCIM's section-4 gains and one period, ``commanded`` and ``measured``
leave none, ``aligned`` a window close to the delay-free one. So each estimate is tuned
(:func:`tdc_control.tune.tune_loop`) and the one that has a robust M̄ with the best predicted
tracking is kept, with the reasons (each candidate's verdict) in the result.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from typing import Any

from tdc_control.analysis.tune import LoopTuneResult

# tried in this order: a tie in predicted tracking keeps the earlier one
CANDIDATES = ('aligned', 'measured', 'commanded')


def verdict(kind: str, result: LoopTuneResult) -> str:
    """One candidate in words: its scale window and predicted tracking, or why none."""
    name = f'{kind} (loop_delay {result.loop_delay * 1e3:g} ms)' if kind == 'aligned' else kind
    if not result.feasible:
        return f'{name}: no diagonal M̄ stable with margin {result.margin:g} on every sample'
    low, high = result.scale_window
    return (f'{name}: M̄ × c stable for {low:.4g} < c < {high:.4g}, predicted tracking '
            f'{result.cost:.4g} rad²·s per (N·m)²')


def choose_estimate(tune: Callable[..., LoopTuneResult], latency_s: float,
                    **kwargs: Any) -> LoopTuneResult:
    """Tune with each estimate (``tune(..., estimate=(kind, loop_delay))``, aligned with the
    loop's delay ``latency_s``) and return the feasible one with the lowest predicted cost
    (the first candidate when none is feasible, with its remedies), its
    ``estimate_reasons`` saying why."""
    results = [tune(**kwargs, estimate=(kind, latency_s if kind == 'aligned' else 0.0))
               for kind in CANDIDATES]
    feasible = [r for r in results if r.feasible]
    best = min(feasible, key=lambda r: r.cost) if feasible else results[0]
    reasons = [verdict(kind, r) for kind, r in zip(CANDIDATES, results)]
    if feasible:
        others = [r for r in feasible if r is not best]
        why = (f'chosen: {best.tde_effort}, the only estimate with a robust M̄ at a '
               f'{latency_s * 1e3:g} ms loop delay' if not others else
               f'chosen: {best.tde_effort}, the best predicted tracking of the estimates with '
               'a robust M̄')
        if best.tde_effort == 'aligned':
            why += ("; it pairs θ̈(k−1) with the commands applied over the acceleration's "
                    'window, the others with efforts shifted by the delay')
    else:
        why = 'no estimate has a robust M̄ at these gains: see the remedies'
    return dataclasses.replace(best, estimate_reasons=tuple(reasons + [why]))


def wants_choice(effort_argument: str | None, controller: dict[str, Any],
                 latency_s: float) -> bool:
    """Whether ``tdc tune`` chooses the estimate: a delay, and neither ``--effort`` nor the
    controller config names one."""
    return (effort_argument is None and 'tde_effort' not in controller
            and 'use_measured_effort' not in controller and math.isfinite(latency_s)
            and latency_s > 0.0)
