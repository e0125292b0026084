"""tdc_control.metrics.spectrum against scipy.signal, which it replaces in the run metrics."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from tdc_control.metrics.spectrum import hann_power, zero_phase_highpass

PERIOD_S = 1e-3


def chattering_effort(count: int, seed: int = 0) -> np.ndarray:
    """A slow arm motion's effort, a 19 Hz chatter on top and some noise (two columns)."""
    t = np.arange(count) * PERIOD_S
    rng = np.random.default_rng(seed)
    slow = 20.0 * np.sin(2 * np.pi * 0.5 * t) + 9.8 * np.cos(0.3 * t) + 3.0 * t
    chatter = 2.0 * np.sin(2 * np.pi * 19.0 * t + 0.4)
    return np.column_stack([slow + chatter + 0.2 * rng.standard_normal(count),
                            0.5 * slow - chatter + 0.2 * rng.standard_normal(count)])


@pytest.mark.parametrize('count', [2000, 3001])
@pytest.mark.parametrize('cutoff_hz', [5.0, 40.0])
def test_the_highpass_matches_butterworth_sosfiltfilt_away_from_the_ends(
        count: int, cutoff_hz: float) -> None:
    effort = chattering_effort(count)
    sos = signal.butter(4, cutoff_hz, 'highpass', fs=1.0 / PERIOD_S, output='sos')
    reference = signal.sosfiltfilt(sos, effort, axis=0)
    ours = zero_phase_highpass(effort, PERIOD_S, cutoff_hz, 4)
    # the two differ only by their end transients (sosfiltfilt's from its padding), which
    # fade within three periods of the cutoff; in between they agree to the filter's design
    edge = int(3.0 / (cutoff_hz * PERIOD_S))
    interior = slice(edge, count - edge)
    scale = np.sqrt(np.mean(reference[interior] ** 2))
    assert np.max(np.abs(ours[interior] - reference[interior])) < 0.005 * scale
    # and the run metrics' figure, the RMS of the whole settled trace, within a percent
    settled = slice(200, None)
    rms = np.sqrt(np.mean(ours[settled] ** 2, axis=0))
    expected = np.sqrt(np.mean(reference[settled] ** 2, axis=0))
    np.testing.assert_allclose(rms, expected, rtol=0.005)


def test_the_highpass_removes_a_ramp_and_a_constant() -> None:
    t = np.arange(1000) * PERIOD_S
    assert np.max(np.abs(zero_phase_highpass(4.0 + 7.0 * t, PERIOD_S, 5.0, 4))) < 1e-9


def test_a_1d_trace_keeps_its_shape() -> None:
    effort = chattering_effort(500)[:, 0]
    assert zero_phase_highpass(effort, PERIOD_S, 5.0, 4).shape == effort.shape


@pytest.mark.parametrize('count', [1000, 1001])
def test_the_power_is_scipy_s_hann_periodogram_without_its_one_sided_doubling(
        count: int) -> None:
    values = chattering_effort(count)[:, 0]
    freqs, power = hann_power(values, PERIOD_S)
    ref_freqs, ref_power = signal.periodogram(values, fs=1.0 / PERIOD_S, window='hann',
                                              detrend='constant')
    np.testing.assert_allclose(freqs, ref_freqs)
    inner = slice(1, count // 2 if count % 2 == 0 else None)  # doubled by scipy
    ratio = ref_power[inner] / power[inner]
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9)
