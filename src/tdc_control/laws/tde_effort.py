"""Which effort the time-delay estimate pairs with θ̈(k−1): ``tde_effort`` and ``loop_delay``.

The estimate of TDC, TDCIM and iPID (000-eqs. 4, 5, 13, 32) and of filtered TDC (001-eq. 9,
``tde_loop`` placement) is Ĥ(k) = τ̃(k−1) − M̄·θ̈(k−1), with θ̈(k−1) the central difference
of 000-eq. (14),

    θ̈(k−1) = (θ(k) − 2θ(k−1) + θ(k−2)) / L²,

a quotient of three samples spanning the window [(k−2)L, kL]. τ̃(k−1) is meant to be the
effort that *caused* that acceleration. Three choices:

``commanded``
    τ̃(k−1) = u(k−1), the law's own (clamped) command of the last sample: the paper's form.
``measured``
    τ̃(k−1) = the effort the drive reports with the sample (``joint_states.effort``; the
    law's own command where the sample has none): the mean applied effort over the last
    period [(k−1)L, kL].
``aligned``
    τ̃(k−1) = a weighted sum Σ_i w_i(d)·u(k−i) of the law's own commands, with the weights
    from the known loop delay d = ``loop_delay`` (the time from the sample to its command
    taking effect; ros2_control's read → update → write chain: one period).

The alignment. Command u(j) computed from the sample at jL takes effect at jL + d and holds
until u(j+1) takes effect at (j+1)L + d, so the applied effort is the piecewise-constant
signal τ_a(t) = u(j) on [jL + d, (j+1)L + d). Without delay (d = 0) the paper pairs θ̈(k−1)
with the effort applied over the last period, [(k−1)L, kL], which is u(k−1): the law at d = 0
is today's law exactly. With a delay the effort that shaped the three samples lies further
back; the aligned τ̃(k−1) is the time-average of τ_a over the window

    W(d) = [kL − L − min(d, L), kL],

the last period stretched back by the delay until it is the acceleration's own window
[(k−2)L, kL] (reached at d = L and kept for larger d). So the weight of u(k−i) is the length
of [(k−i)L + d, (k−i+1)L + d) ∩ W(d) over |W(d)| (:func:`aligned_weights`):

    d = 0:      u(k−1)                              (the paper's law, bit for bit)
    d = L/2:    (u(k−1) + 2·u(k−2)) / 3
    d = L:      (u(k−2) + u(k−3)) / 2               (ros2_control's one period)
    d = 3L/2:   (u(k−2) + 2·u(k−3) + u(k−4)) / 4
    d = 2L:     (u(k−3) + u(k−4)) / 2

For d ≥ L this is exactly the time-average over [(k−2)L, kL]; below L the window grows
continuously from the paper's [(k−1)L, kL] (a time-average over the full [(k−2)L, kL] at
d = 0 would be (u(k−1) + u(k−2))/2: not the paper's law, and not continuous with it). The
weights sum to 1, so a constant effort is estimated exactly and the law stays incremental
(no windup: the u(j) are clamped outputs). TDCIM and iPID read τ̃(k−1) in the same place
(000-eq. 13: the estimate; 000-eq. 32: the base of the increment, which Table 1 makes the
same term), so they stay equal to round-off under every choice.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from tdc_control.laws.vectors import Array, PathVectors, Values
from tdc_control.params import ConfigError, ParamSpec

TDE_EFFORTS = ('commanded', 'measured', 'aligned')
# The aligned estimate covers delays up to this many periods (the weights reach u(k−4)).
MAX_DELAY_PERIODS = 2.0
# the number of past commands u(k−1) … u(k−N) the aligned sum may read
HISTORY = 4

TDE_EFFORT_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('tde_effort', 'measured', 'string',
              'The effort τ̃(k−1) the time-delay estimate pairs with θ̈(k−1): commanded (the '
              "law's own last command, the paper's form), measured (joint_states.effort, the "
              'last command where absent) or aligned (the mean of the commands applied over '
              "the acceleration's window, given loop_delay; use it on ros2_control, where a "
              'command takes effect one period after its sample). Replaces the deprecated '
              'use_measured_effort (false: commanded).', choices=TDE_EFFORTS),
    ParamSpec('loop_delay', 0.0, 'double',
              'The loop delay d (s) from a sample to its command taking effect, for '
              'tde_effort aligned: 0 for a plant that applies the command at once, '
              'sample_period on a stock ros2_control chain (read → update → write), at most '
              '2·sample_period.', ge=0.0, le=1.0),
)
TDE_EFFORT_SPEC, LOOP_DELAY_SPEC = TDE_EFFORT_SPECS

DEPRECATED_SPEC = 'use_measured_effort'


def aligned_weights(loop_delay_s: float, sample_period_s: float) -> tuple[float, ...]:
    """(w_1, …, w_N): the weight of u(k−i) in the aligned τ̃(k−1) (module docstring).

    Trailing zero weights are dropped; at d = 0 the result is exactly ``(1.0,)``. A delay
    within 1e-9 periods of a multiple of L is taken as that multiple (a delay given as
    0.001 s at L = 0.001 s must not leave a 1e-13 weight on u(k−1))."""
    delay = float(loop_delay_s) / float(sample_period_s)
    nearest = round(delay)
    if abs(delay - nearest) < 1e-9:
        delay = float(nearest)
    if not 0.0 <= delay <= MAX_DELAY_PERIODS:
        raise ConfigError(f'loop_delay: {loop_delay_s!r} s is {delay:.6g} periods of '
                          f'{sample_period_s:g} s; expected 0 … {MAX_DELAY_PERIODS:g} periods')
    start = -1.0 - min(delay, 1.0)               # W(d) in periods relative to kL
    weights = []
    for lag in range(1, HISTORY + 1):
        overlap = min(0.0, 1.0 - lag + delay) - max(start, delay - lag)
        weights.append(max(overlap, 0.0) / -start)
    while len(weights) > 1 and weights[-1] == 0.0:
        weights.pop()
    return tuple(weights)


class TdeEffort:
    """A checked (tde_effort, loop_delay) pair at period L and what it implies."""

    def __init__(self, tde_effort: Any, loop_delay: Any, sample_period: float) -> None:
        self.kind = TDE_EFFORT_SPEC.check(tde_effort)
        self.loop_delay = float(LOOP_DELAY_SPEC.check(loop_delay))
        self.sample_period = float(sample_period)
        if self.kind == 'aligned':
            self.weights = aligned_weights(self.loop_delay, self.sample_period)
        else:
            self.weights = (1.0,)
        # (lag, weight) of the non-zero weights, oldest last
        self.terms = tuple((lag, w) for lag, w in enumerate(self.weights, start=1) if w != 0.0)
        # u(k−1) alone: the estimate reads the last command itself (no arithmetic)
        self.last_command_only = self.terms == ((1, 1.0),)

    @property
    def reads_measured(self) -> bool:
        """Whether the estimate reads the sample's effort (``measured``)."""
        return self.kind == 'measured'

    def estimate(self, commands: tuple[Values, ...], scalar: bool) -> Values:
        """τ̃(k−1) = Σ w_i·u(k−i) from the law's commands ``commands`` = (u(k−1), u(k−2), …)
        (lists of floats when ``scalar``, else arrays), summed in one order on both paths so
        they give the same bits."""
        (lag, weight), *rest = self.terms
        if scalar:
            total = [weight * u for u in commands[lag - 1]]
            for lag, weight in rest:
                total = [t + weight * u for t, u in zip(total, commands[lag - 1])]
            return total
        total = weight * commands[lag - 1]
        for lag, weight in rest:
            total = total + weight * commands[lag - 1]
        return total

    def describe(self) -> str:
        if self.kind != 'aligned':
            return self.kind
        terms = ' + '.join(f'{w:.4g}·u(k−{lag})' for lag, w in self.terms)
        return f'aligned to {self.loop_delay * 1e3:g} ms: τ̃(k−1) = {terms}'


def older_commands(effort_prev: Array, commands: Array | None, count: int,
                   vectors: PathVectors) -> tuple[Values, ...]:
    """u(k−2), …, u(k−count) in the path's representation from a history's rows (newest
    first); the ones it does not carry repeat the oldest known (u(k−1) = ``effort_prev`` when
    none)."""
    older = [] if commands is None else [vectors.finite('recent_commands', row)
                                         for row in np.asarray(commands, dtype=float)]
    rows = [effort_prev] + older
    rows = (rows + [rows[-1]] * count)[1:count]
    return tuple(row.tolist() if vectors.scalar else row for row in rows)


def resolve_tde_effort(params: Mapping[str, Any]) -> tuple[str, str]:
    """(tde_effort, a deprecation note or '') from flat parameters.

    ``use_measured_effort`` (deprecated) maps onto the first two choices: false with
    ``tde_effort`` at its default (measured) is ``commanded``; true is the default anyway.
    A ``tde_effort`` other than the default wins over it (and the note says so)."""
    kind = TDE_EFFORT_SPEC.check(params.get(TDE_EFFORT_SPEC.name, TDE_EFFORT_SPEC.default))
    legacy = params.get(DEPRECATED_SPEC, True)
    if not isinstance(legacy, bool):
        raise ConfigError(f'{DEPRECATED_SPEC}: {legacy!r} must be true or false')
    if legacy:
        return kind, ''
    if kind == TDE_EFFORT_SPEC.default:
        return 'commanded', (f'{DEPRECATED_SPEC} is deprecated: false is taken as tde_effort: '
                             'commanded; set tde_effort (commanded, measured or aligned) '
                             'instead')
    return kind, (f'{DEPRECATED_SPEC} is deprecated and ignored: tde_effort: {kind} is set')


def with_resolved_tde_effort(params: Mapping[str, Any]) -> dict[str, Any]:
    """``params`` with ``tde_effort`` resolved from the deprecated flag (no note)."""
    kind, _ = resolve_tde_effort(params)
    return {**params, TDE_EFFORT_SPEC.name: kind}
