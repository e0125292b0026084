"""Control-loop parameter sets for the tests (no tests here)."""

from __future__ import annotations

from typing import Any

from tdc_control.loop.config import loop_specs
from tdc_control.params import Params


def default_params(**overrides: Any) -> Params:
    """The defaults of every parameter the loop reads, with ``overrides`` (dotted names via a
    dict)."""
    return {**{spec.name: spec.default for spec in loop_specs()}, **overrides}
