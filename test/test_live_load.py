"""The recorder's load publisher (tdc_control.live_load) is a valid script."""

from __future__ import annotations

import os

from tdc_control.live_load import PUBLISHER, TDC


def test_publisher_script_compiles() -> None:
    compile(PUBLISHER, '<publisher>', 'exec')
    assert os.path.exists(TDC)
