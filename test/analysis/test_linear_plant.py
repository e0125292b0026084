"""The plant linearised at a pose and its exact zero-order-hold discretisation with a
latency (analysis.linear_plant)."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from support.loop_validation import (
    PERIOD,
)

from tdc_control.analysis.linear_plant import delayed_zoh, small_expm


# ------------------------------------------------------------------ pieces
def test_small_expm_is_scipys() -> None:
    rng = np.random.default_rng(1)
    for scale in (1e-3, 0.3, 5.0):
        x = rng.normal(size=(6, 6)) * scale
        np.testing.assert_allclose(small_expm(x), scipy.linalg.expm(x), rtol=1e-12,
                                   atol=1e-13 * np.abs(scipy.linalg.expm(x)).max())


def test_fractional_delay_splits_the_period() -> None:
    """Γ₀ + Γ₁ is the whole-period ZOH input matrix, whatever the split; d = m·L + d'."""
    a = np.array([[0.0, 1.0], [-4.0, -0.5]])
    b = np.array([[0.0], [2.0]])
    whole = delayed_zoh(a, b, PERIOD, 0.0)
    for latency in (0.0003, 0.001, 0.0023):
        phi, g0, g1, m, frac = delayed_zoh(a, b, PERIOD, latency)
        assert m == int(latency // PERIOD + 1e-9) and frac == pytest.approx(latency - m * PERIOD,
                                                                            abs=1e-15)
        np.testing.assert_allclose(phi, whole[0])
        np.testing.assert_allclose(g0 + g1, whole[1], rtol=1e-12)
    with pytest.raises(ValueError, match='latency'):
        delayed_zoh(a, b, PERIOD, -1e-3)
