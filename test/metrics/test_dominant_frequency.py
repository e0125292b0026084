"""run_metrics.dominant_frequency on the spectra where a parabola through the peak misleads:
a peak at the band's edge, a flat or empty spectrum, too few or non-finite samples."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tdc_control.metrics.run import dominant_frequency

PERIOD_S = 1e-3
N = 1000  # 1 Hz bins, Nyquist 500 Hz
ABOVE_HZ = 5.0
FIRST_BIN_HZ = 6.0  # the band is (5, 500] Hz
LAST_BIN_HZ = 500.0
T = np.arange(N) * PERIOD_S


def in_band(frequency: float) -> bool:
    return FIRST_BIN_HZ <= frequency <= LAST_BIN_HZ


def test_a_peak_at_the_first_bin_beside_a_stronger_one_below_the_band_stays_in_it() -> None:
    # the bin just below the band holds far more power than the band's peak: a parabola
    # through it points out of the band (the negative frequencies of a non-chattering joint)
    values = 100.0 * np.sin(2 * np.pi * 5.0 * T) + np.sin(2 * np.pi * FIRST_BIN_HZ * T)
    frequency = dominant_frequency(values, PERIOD_S, ABOVE_HZ)
    assert in_band(frequency), frequency
    assert frequency == pytest.approx(FIRST_BIN_HZ, abs=0.5)


@pytest.mark.parametrize('low_hz', [0.5, 1.0, 2.0, 3.0, 4.0, 4.5])
def test_a_low_frequency_trace_with_little_in_the_band_is_never_negative(low_hz: float) -> None:
    rng = np.random.default_rng(int(10 * low_hz))
    values = np.sin(2 * np.pi * low_hz * T) + 1e-6 * rng.standard_normal(N)
    frequency = dominant_frequency(values, PERIOD_S, ABOVE_HZ)
    assert math.isnan(frequency) or in_band(frequency), frequency


def test_a_peak_at_the_band_s_last_bin_is_nyquist() -> None:
    values = np.cos(np.pi * np.arange(N)) + 0.1 * np.sin(2 * np.pi * 499.0 * T)
    frequency = dominant_frequency(values, PERIOD_S, ABOVE_HZ)
    assert in_band(frequency), frequency
    assert frequency == pytest.approx(LAST_BIN_HZ, abs=0.5)


def test_a_peak_inside_the_band_is_refined_between_bins() -> None:
    values = np.sin(2 * np.pi * 20.3 * T)
    assert dominant_frequency(values, PERIOD_S, ABOVE_HZ) == pytest.approx(20.3, abs=0.1)


def test_a_flat_spectrum_has_no_dominant_frequency() -> None:
    # one impulse: its Hann-windowed periodogram is the same in every bin above the first
    values = np.zeros(N)
    values[N // 2] = 1.0
    assert math.isnan(dominant_frequency(values, PERIOD_S, ABOVE_HZ))


@pytest.mark.parametrize('values', [np.full(N, 0.1), np.full(N, -3.7), np.zeros(N),
                                    np.ones(1), np.array([]), np.ones(7)],
                         ids=['constant', 'negative-constant', 'all-zero', 'one-sample',
                              'empty', 'seven-samples'])
def test_no_signal_has_no_dominant_frequency(values: np.ndarray) -> None:
    assert math.isnan(dominant_frequency(values, PERIOD_S, ABOVE_HZ))


@pytest.mark.parametrize('bad', [math.nan, math.inf, -math.inf])
def test_a_non_finite_sample_gives_nan(bad: float) -> None:
    values = np.sin(2 * np.pi * 20.0 * T)
    values[123] = bad
    assert math.isnan(dominant_frequency(values, PERIOD_S, ABOVE_HZ))


def test_nothing_above_the_band_start_gives_nan() -> None:
    values = np.sin(2 * np.pi * 20.0 * T)
    assert math.isnan(dominant_frequency(values, PERIOD_S, 600.0))
