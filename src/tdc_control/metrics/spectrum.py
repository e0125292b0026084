"""The two spectral tools of the run metrics, on numpy's FFT alone (no ROS, no scipy).

``scipy.signal`` takes 0.7–1.4 s to import — more than a whole 1-DOF ``tdc sim`` — for two
operations that are a few lines on an FFT:

- :func:`hann_power`: the Hann-windowed periodogram |X(f)|² of the mean-removed trace
  (``scipy.signal.periodogram(window='hann', detrend='constant')`` up to its constant
  scaling and its doubling of the bins between DC and Nyquist, which a peak search does not
  need and which would make Nyquist look half as strong).
- :func:`zero_phase_highpass`: a digital Butterworth high-pass of order N applied forwards
  and backwards, the magnitude |H(e^{jω})|² = 1 / (1 + (tan(ω_c/2) / tan(ω/2))^{2N}) of the
  bilinear design that ``scipy.signal.butter`` + ``sosfiltfilt`` apply, applied on the FFT
  of the trace minus the line through its end points, odd-extended to twice its length
  (periodic and smooth to the first derivative, so no wrap-around step; the removed line is
  a ramp, which a high-pass of order ≥ 1 removes anyway). It matches ``sosfiltfilt`` away
  from the ends (within three periods of the cutoff each filter has its own end transient).
"""

from __future__ import annotations

import numpy as np

Array = np.ndarray


def hann_power(values: Array, sample_period: float) -> tuple[Array, Array]:
    """(frequencies in Hz, |X(f)|²) of ``values`` (1-D) minus its mean under a periodic Hann
    window, f from 0 to Nyquist (``numpy.fft.rfftfreq``)."""
    values = np.asarray(values, dtype=float)
    count = len(values)
    window = 0.5 - 0.5 * np.cos(2.0 * np.pi * np.arange(count) / count)
    spectrum = np.fft.rfft((values - values.mean()) * window)
    return np.fft.rfftfreq(count, sample_period), np.abs(spectrum) ** 2


def zero_phase_highpass(values: Array, sample_period: float, cutoff_hz: float,
                        order: int) -> Array:
    """``values`` (ticks × columns, or 1-D) high-passed above ``cutoff_hz`` by the zero-phase
    Butterworth of ``order`` (module docstring); ``cutoff_hz`` below Nyquist."""
    values = np.asarray(values, dtype=float)
    flat = values.ndim == 1
    x = values.reshape(len(values), -1)
    count = len(x)
    ramp = np.linspace(0.0, 1.0, count)[:, None]
    y = x - (x[0] + ramp * (x[-1] - x[0]))        # zero at both ends
    # odd extension about the last sample: y, −y reversed (without repeating the zeros)
    extended = np.concatenate([y, -y[-2:0:-1]]) if count > 2 else y
    omega = 2.0 * np.pi * np.fft.rfftfreq(len(extended))  # rad/sample, 0 … π
    with np.errstate(divide='ignore'):
        ratio = np.tan(np.pi * cutoff_hz * sample_period) / np.tan(0.5 * omega)
    gain = 1.0 / (1.0 + ratio ** (2 * order))       # 0 at DC (ratio = inf), 1 at Nyquist
    high = np.fft.irfft(np.fft.rfft(extended, axis=0) * gain[:, None], n=len(extended),
                        axis=0)[:count]
    return high.reshape(-1) if flat else high
