"""The shared test helpers themselves (test/support/)."""

from __future__ import annotations

import os

from support.bags import PUBLISHER, TDC


def test_publisher_script_compiles() -> None:
    compile(PUBLISHER, '<publisher>', 'exec')
    assert os.path.exists(TDC)
