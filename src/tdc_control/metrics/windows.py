"""The default windows of the run metrics (:mod:`tdc_control.metrics.run`), apart from them:
``tdc sim --help`` and ``tdc bag stats --help`` show them without loading numpy."""

from __future__ import annotations

# effort above this frequency is the high-frequency part of the chatter metrics (Hz)
DEFAULT_CUTOFF_HZ = 5.0
# the start of a run left out of the "after settle" maxima, saturation and chatter (s)
DEFAULT_SETTLE_S = 0.2
