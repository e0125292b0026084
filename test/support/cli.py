"""Running a ``tdc`` command in-process in a test and reading its ``--json`` output."""

from __future__ import annotations

import argparse
import json
from typing import Any

import pytest

from tdc_control.commands import analyze


def run_analyze(argv: list[str], capsys: pytest.CaptureFixture[str]) -> dict[str, Any]:
    """``tdc analyze ARGV --json`` in this process: its exit code must be 0; the JSON object."""
    parser = argparse.ArgumentParser()
    analyze.register(parser.add_subparsers())
    args = parser.parse_args(['analyze', *argv, '--json'])
    assert args.func(args) == 0
    result: dict[str, Any] = json.loads(capsys.readouterr().out)
    return result
