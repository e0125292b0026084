"""A campaign's table in words: the worst runs first, and per grid point how many runs
chatter, saturate, diverge or fail (``tdc campaign --summary DIR``).

A run's *worst* figure is its largest per-joint RMS tracking error (rad), the headline of
``tdc sim``; a run that diverged or failed ranks above every finite one. It chatters when a
joint's effort chatters (:mod:`tdc_control.metrics.run`), saturates when a joint's command
is clamped more than ``SATURATED_REPORT_FRACTION`` of the settled ticks (what ``tdc sim``
calls SATURATED).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import pyarrow as pa

from tdc_control.campaign.results import PARAM_PREFIX, decode_param
from tdc_control.metrics.run import SATURATED_REPORT_FRACTION

# Worst runs listed by the summary.
WORST_LISTED = 10


def _worst(values: Any) -> float:
    finite = [v for v in values or () if v is not None and math.isfinite(v)]
    return max(finite) if finite else math.nan


@dataclass(frozen=True)
class RunOutcome:
    """One row, reduced to what the summary ranks and counts."""

    run_id: str
    grid_point: int
    params: dict[str, Any]
    worst_rms_rad: float
    worst_max_error_rad: float
    chatter: bool
    saturated: bool
    diverged: bool
    error: str | None

    @property
    def rank(self) -> tuple[int, float]:
        """Sort key, worst first: failed, diverged, then the largest RMS error."""
        if self.error:
            return (0, 0.0)
        if self.diverged:
            return (1, 0.0)
        rms = self.worst_rms_rad
        return (2, -rms if math.isfinite(rms) else 0.0)

    @property
    def flags(self) -> str:
        words = [word for word, on in (('FAILED', bool(self.error)),
                                       ('DIVERGED', self.diverged), ('CHATTER', self.chatter),
                                       ('SATURATED', self.saturated)) if on]
        return ' '.join(words)


def param_names(table: pa.Table) -> list[str]:
    return [name[len(PARAM_PREFIX):] for name in table.column_names
            if name.startswith(PARAM_PREFIX)]


def outcomes(table: pa.Table) -> list[RunOutcome]:
    names = param_names(table)
    result = []
    for row in table.to_pylist():
        saturated = any(v is not None and v > SATURATED_REPORT_FRACTION
                        for v in row['saturated_fraction'] or ())
        result.append(RunOutcome(
            row['run_id'], int(row['grid_point']),
            {name: decode_param(row[PARAM_PREFIX + name]) for name in names},
            _worst(row['rms_error_rad']), _worst(row['max_error_rad']),
            any(row['chatter'] or ()), saturated, bool(row['diverged']), row['error']))
    return result


def varied(runs: Sequence[RunOutcome]) -> list[str]:
    """Parameter names by how many distinct values the runs give them, most first (the ones
    with a single value left out)."""
    counts = {}
    for name in (runs[0].params if runs else {}):
        counts[name] = len({repr(run.params[name]) for run in runs})
    return [name for name, count in sorted(counts.items(), key=lambda kv: -kv[1])
            if count > 1]


def _value(value: Any) -> str:
    if isinstance(value, float):
        return f'{value:.4g}'
    if isinstance(value, list):
        return '[' + ', '.join(_value(v) for v in value) + ']'
    return str(value)


def _params(params: dict[str, Any], names: Sequence[str]) -> str:
    return ' '.join(f'{name}={_value(params[name])}' for name in names)


def summary_lines(table: pa.Table, grid_names: Sequence[str] = (),
                  worst_listed: int = WORST_LISTED) -> list[str]:
    """The summary's lines (module docstring); ``grid_names``: the spec's grid parameters,
    by which the runs are grouped (all parameters' grid point without them)."""
    runs = outcomes(table)
    if not runs:
        return ['no finished runs']
    names = varied(runs)
    grid_names = [n for n in grid_names if n in runs[0].params]
    total = len(runs)
    count = {key: sum(getattr(r, key) for r in runs) for key in ('chatter', 'saturated',
                                                                 'diverged')}
    failed = sum(bool(r.error) for r in runs)
    finite = sorted(r.worst_rms_rad for r in runs if math.isfinite(r.worst_rms_rad)
                    and not r.diverged and not r.error)
    lines = [f'{total} runs: {failed} failed, {count["diverged"]} diverged, '
             f'{count["chatter"]} chatter, {count["saturated"]} saturate']
    if finite:
        median = finite[len(finite) // 2]
        lines.append(f'worst-joint RMS error [rad]: median {median:.4g}, max {finite[-1]:.4g}'
                     f' (over {len(finite)} finished runs)')
    lines.append(f'worst runs (of {total}):')
    for run in sorted(runs, key=lambda r: r.rank)[:worst_listed]:
        what = run.error if run.error else (f'RMS {run.worst_rms_rad:.4g} rad, max '
                                            f'{run.worst_max_error_rad:.4g} rad')
        lines.append(f'  {run.run_id}  {run.flags or "ok":<18} {what}  '
                     f'{_params(run.params, names)}')
    groups: dict[int, list[RunOutcome]] = {}
    for run in runs:
        groups.setdefault(run.grid_point, []).append(run)
    if len(groups) > 1 or grid_names:
        lines.append('per grid point (runs, failed, diverged, chatter, saturate, '
                     'worst RMS [rad]):')
        for _, group in sorted(groups.items()):
            rms = [r.worst_rms_rad for r in group if math.isfinite(r.worst_rms_rad)]
            worst = f'{max(rms):.4g}' if rms else 'n/a'
            lines.append(
                f'  {_params(group[0].params, grid_names) or f"point {group[0].grid_point}"}'
                f': {len(group)}, {sum(bool(r.error) for r in group)}, '
                f'{sum(r.diverged for r in group)}, {sum(r.chatter for r in group)}, '
                f'{sum(r.saturated for r in group)}, {worst}')
    return lines


__all__ = ['RunOutcome', 'outcomes', 'param_names', 'summary_lines', 'varied']
