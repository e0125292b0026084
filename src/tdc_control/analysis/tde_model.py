"""The effort each ``tde_effort`` choice feeds the time-delay estimate, as a linear map of
the commands: what the loop analysis needs to model every choice exactly.

With the commands τ(j) taking effect at jL + d_plant (d_plant = m·L + d', 0 ≤ d' < L, the
loop's real latency; :func:`tdc_control.loop_analysis.delayed_zoh`), the estimate's τ̃(k−1)
is Σ_i w_i·τ(k−i) with

``commanded``  w_1 = 1: the law's own last command;
``measured``   the plant's report of the period before the sample, the mean applied effort
               over [(k−1)L, kL]: w_{m+1} = 1 − d'/L, w_{m+2} = d'/L (w_1 = 1 without
               latency);
``aligned``    the weights of :func:`tdc_control.laws.tde_effort.aligned_weights` for the
               law's ``loop_delay`` (which the analysis does not assume equal to d_plant: a
               mis-set ``loop_delay`` is analysed as it is).
"""

from __future__ import annotations

from typing import Any

from tdc_control.laws.tde_effort import TDE_EFFORT_SPEC, aligned_weights

# (lag i ≥ 1, weight w_i) of τ(k−i)
Lags = tuple[tuple[int, float], ...]


def effective_tde_effort(tde_effort: str | None, use_measured_effort: bool) -> str:
    """The choice a loop runs: ``tde_effort`` (None: from the deprecated flag); a loop that
    does not pass the measured effort (``use_measured_effort`` false) runs ``measured`` as
    ``commanded`` (the law then falls back to its own command)."""
    kind = TDE_EFFORT_SPEC.check(tde_effort) if tde_effort is not None else (
        'measured' if use_measured_effort else 'commanded')
    if kind == 'measured' and not use_measured_effort:
        return 'commanded'
    return kind


def estimate_lags(kind: str, loop_delay_s: float, period_s: float, whole: int,
                  frac_s: float) -> Lags:
    """τ̃(k−1) as (lag, weight) pairs of τ(k−lag) (module docstring), zero weights left out;
    ``whole``, ``frac_s``: the plant latency as m periods plus d' seconds."""
    if kind == 'commanded':
        return ((1, 1.0),)
    if kind == 'measured':
        if whole == 0 and frac_s == 0.0:
            return ((1, 1.0),)
        share = frac_s / period_s
        lags = ((whole + 1, 1.0 - share), (whole + 2, share))
        return tuple((lag, w) for lag, w in lags if w != 0.0)
    weights = aligned_weights(loop_delay_s, period_s)
    return tuple((lag, w) for lag, w in enumerate(weights, start=1) if w != 0.0)


def describe_estimate(kind: str, loop_delay_s: float) -> str:
    """τ̃(k−1) in words, for the analysis reports."""
    if kind == 'aligned':
        return f'the commands aligned with a {loop_delay_s * 1e3:g} ms loop delay'
    return {'commanded': "the law's own last command",
            'measured': 'the reported (measured) effort'}[kind]


def spec_fields(law: Any) -> dict[str, Any]:
    """The LoopSpec fields of a built law's estimate (tde_effort, loop_delay)."""
    tde = getattr(law, 'tde', None)
    if tde is None:
        return {'tde_effort': None, 'loop_delay': 0.0}
    return {'tde_effort': tde.kind, 'loop_delay': tde.loop_delay}


def with_effort_argument(params: dict[str, Any], effort: str | None,
                         loop_delay: float | None, latency_s: float) -> dict[str, Any]:
    """Controller params with ``--effort`` (reported = measured) and ``--loop-delay`` applied:
    ``aligned`` without a loop_delay configured or given aligns with the analysed latency."""
    out = dict(params)
    if effort is not None:
        out['tde_effort'] = 'measured' if effort == 'reported' else effort
        out['use_measured_effort'] = True
    if loop_delay is not None:
        out['loop_delay'] = float(loop_delay)
    elif out.get('tde_effort') == 'aligned' and not out.get('loop_delay'):
        out['loop_delay'] = float(latency_s)
    return out
