"""Per-joint metrics that catch a bad run at a glance (numpy only, no ROS).

An RMS error of a millirad and a max effort at the limit say nothing about a loop whose
effort oscillates between the torque limits; these do. From the effort τ(k) (the command),
the tracking error e(k) and, where known, the effort limit or which ticks were saturated:

- ``saturated_fraction``: the share of ticks after the settling window at the effort limit
  (τ ≠ its unsaturated value where that is known, else |τ| ≥ limit·(1 − 1e-9)); NaN when
  neither is known.
- ``effort_hf_rms``: the RMS after the settling window of the effort's high-frequency part,
  τ's zero-phase 4th-order Butterworth high-pass (:mod:`tdc_control.metrics.spectrum`, cutoff
  ``cutoff_hz``, default 5 Hz: above the motions an arm tracks, below the 17–22 Hz at which
  TDC chatters on real arms); ``effort_lf_rms`` the RMS of the rest, τ minus it (load,
  gravity, motion).
- ``oscillation_hz``: the dominant frequency of that high-frequency part (peak of its
  Hann-windowed periodogram above the cutoff, refined by a parabola through the log power of
  the peak bin and its neighbours when both are in the band); never outside the band, NaN
  without a peak (flat, constant or non-finite trace).
- ``chatter``: ``effort_hf_rms`` above ``CHATTER_LIMIT_SHARE`` (5 %) of the effort limit or
  above ``CHATTER_LOW_SHARE`` (25 %) of ``effort_lf_rms`` — a clean TDC run on an arm has a
  high-frequency share of a few percent (friction reversals), a chattering one tens of
  percent of the limit.
- the error and effort maxima (and the RMS error) over the whole run and after the settling
  window ``settle_s`` (default 0.2 s), so a start transient does not hide the rest.

Short runs (the settled part shorter than 27 ticks, ``sosfiltfilt``'s padding) get NaN for the
high-frequency metrics and no chatter verdict.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from tdc_control.metrics.spectrum import hann_power, zero_phase_highpass
from tdc_control.metrics.windows import DEFAULT_CUTOFF_HZ, DEFAULT_SETTLE_S
from tdc_control.params import ConfigError

Array = np.ndarray

CHATTER_LIMIT_SHARE = 0.05
CHATTER_LOW_SHARE = 0.25
# The text summary says SATURATED above this share of the settled ticks.
SATURATED_REPORT_FRACTION = 0.05
FILTER_ORDER = 4
# A band whose bins differ by less than this share of its peak is flat (rounding only).
FLAT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class RunMetrics:
    """Per-joint lists (length n) plus the windows they were computed with."""

    joints: list[str]
    settle_s: float
    cutoff_hz: float
    saturated_fraction: list[float]
    effort_hf_rms: list[float]
    effort_lf_rms: list[float]
    oscillation_hz: list[float]
    chatter: list[bool]
    max_error_rad: list[float]
    max_error_after_settle_rad: list[float]
    rms_error_after_settle_rad: list[float]
    max_abs_effort: list[float]
    max_abs_effort_after_settle: list[float]

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)

    def joint_warnings(self) -> dict[str, str]:
        """Joint → CHATTER / SATURATED in words, for the joints where it happens."""
        marks = {}
        for j, name in enumerate(self.joints):
            words = []
            if self.chatter[j]:
                words.append(f'CHATTER at {self.oscillation_hz[j]:.3g} Hz (effort RMS above '
                             f'{self.cutoff_hz:g} Hz: {self.effort_hf_rms[j]:.3g})')
            fraction = self.saturated_fraction[j]
            if math.isfinite(fraction) and fraction > SATURATED_REPORT_FRACTION:
                words.append(f'SATURATED {100.0 * fraction:.0f} % of the time')
            if words:
                marks[name] = ', '.join(words)
        return marks

    def warnings(self) -> list[str]:
        """One line per joint that chatters or saturates, in words."""
        return [f'{name}: {words}' for name, words in self.joint_warnings().items()]


def _rms(values: Array) -> Array:
    return np.sqrt(np.mean(values**2, axis=0)) if len(values) else np.full(values.shape[1:],
                                                                           math.nan)


def _max_abs(values: Array) -> Array:
    return np.max(np.abs(values), axis=0) if len(values) else np.full(values.shape[1:],
                                                                      math.nan)


def dominant_frequency(values: Array, sample_period: float, above_hz: float) -> float:
    """The periodogram peak of ``values`` above ``above_hz`` (Hz), in the band.

    The band is the periodogram's bins above ``above_hz`` up to Nyquist. The peak bin is
    refined by a parabola through the log power of it and its two neighbours only when both
    neighbours are in the band and the peak is a strict maximum of the three, and then by at
    most half a bin, so the result is never outside the band (a neighbour below the band,
    holding the low-frequency motion, would drag the vertex anywhere, negative frequencies
    included). NaN for fewer than 8 samples, a non-finite sample, a constant trace, and a
    flat band (no bin above the others by more than rounding).
    """
    values = np.asarray(values, dtype=float)
    if len(values) < 8 or not np.isfinite(values).all():
        return math.nan
    scale = float(np.max(np.abs(values)))
    if scale == 0.0 or float(np.ptp(values)) <= 1e-12 * scale:
        return math.nan
    freqs, power = hann_power(values, sample_period)
    band = np.flatnonzero(freqs > above_hz)
    if band.size == 0:
        return math.nan
    in_band = power[band]
    top = float(np.max(in_band))
    if not top > 0.0 or top - float(np.min(in_band)) <= FLAT_TOLERANCE * top:
        return math.nan
    index = int(np.argmax(in_band))
    frequency = float(freqs[band[index]])
    if 0 < index < band.size - 1:
        left, mid, right = in_band[index - 1], in_band[index], in_band[index + 1]
        if left > 0.0 and right > 0.0 and mid > left and mid > right:
            a, b, c = math.log(left), math.log(mid), math.log(right)
            offset = 0.5 * (a - c) / (a - 2.0 * b + c)
            frequency += min(max(offset, -0.5), 0.5) * float(freqs[1] - freqs[0])
    return frequency


def run_metrics(time_s: Array, error: Array, effort: Array, joints: Sequence[str],
                effort_limit: Any = None, saturated: Array | None = None,
                settle_s: float = DEFAULT_SETTLE_S,
                cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> RunMetrics:
    """The module docstring's metrics of one run; arrays of shape (ticks, n) on a uniform
    grid (``time_s``, s). ``effort_limit``: per joint or one value (inf: none);
    ``saturated``: per tick and joint, where the law reported it."""
    time_s = np.asarray(time_s, dtype=float).reshape(-1)
    effort = np.asarray(effort, dtype=float).reshape(len(time_s), -1)
    error = np.asarray(error, dtype=float).reshape(effort.shape)
    n = effort.shape[1]
    if len(joints) != n:
        raise ConfigError(f'joints: {list(joints)!r} does not match {n} effort columns')
    if not (math.isfinite(settle_s) and settle_s >= 0):
        raise ConfigError(f'settle: {settle_s!r} must be a time >= 0 s')
    if not (math.isfinite(cutoff_hz) and cutoff_hz > 0):
        raise ConfigError(f'cutoff: {cutoff_hz!r} must be a frequency > 0 Hz')
    period = float(np.median(np.diff(time_s))) if len(time_s) > 1 else math.nan
    limit = np.broadcast_to(np.asarray(np.inf if effort_limit is None else effort_limit,
                                       dtype=float), (n,))
    settled = (time_s - (time_s[0] if len(time_s) else 0.0)) >= settle_s - 1e-12

    if saturated is not None:
        at_limit = np.asarray(saturated, dtype=bool).reshape(effort.shape)
    else:
        at_limit = np.abs(effort) >= limit * (1.0 - 1e-9)
    known = np.full(n, saturated is not None) | np.isfinite(limit)
    count = int(settled.sum())
    fraction = (at_limit[settled].sum(axis=0) / count if count else np.full(n, math.nan))
    fraction = np.where(known, fraction, math.nan)

    hf_rms = np.full(n, math.nan)
    lf_rms = np.full(n, math.nan)
    frequency = np.full(n, math.nan)
    chatter = np.zeros(n, dtype=bool)
    nyquist = 0.5 / period if math.isfinite(period) and period > 0 else 0.0
    padding = 3 * (2 * FILTER_ORDER + 1)
    if cutoff_hz < nyquist and count > padding and np.isfinite(effort).all():
        high = zero_phase_highpass(effort, period, cutoff_hz, FILTER_ORDER)
        hf, lf = high[settled], (effort - high)[settled]
        hf_rms, lf_rms = _rms(hf), _rms(lf)
        frequency = np.array([dominant_frequency(hf[:, j], period, cutoff_hz)
                              for j in range(n)])
        with np.errstate(invalid='ignore'):
            chatter = (hf_rms > CHATTER_LIMIT_SHARE * limit) | (
                hf_rms > CHATTER_LOW_SHARE * lf_rms)
        chatter &= hf_rms > 0.0

    return RunMetrics(
        list(joints), float(settle_s), float(cutoff_hz), fraction.tolist(), hf_rms.tolist(),
        lf_rms.tolist(), frequency.tolist(), [bool(c) for c in chatter],
        _max_abs(error).tolist(), _max_abs(error[settled]).tolist(),
        _rms(error[settled]).tolist(), _max_abs(effort).tolist(),
        _max_abs(effort[settled]).tolist())
