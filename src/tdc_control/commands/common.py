"""Helpers the sub-commands share: loading controller/plant configs with --set overrides,
checked as the nodes check them (unknown names, types, rules: one line naming the field)."""

from __future__ import annotations

import json
from collections.abc import Iterable
from typing import Any

import numpy as np


def add_config_arguments(parser: Any, controller_example: str | None,
                         plant_example: str) -> None:
    """``--controller`` (unless ``controller_example`` is None), ``--plant`` and ``--set``:
    the params files and overrides every offline command takes, read by :func:`load_configs`.
    """
    if controller_example is not None:
        parser.add_argument('--controller', required=True, metavar='CONFIG',
                            help=f'controller params file (e.g. {controller_example})')
    parser.add_argument('--plant', required=True, metavar='CONFIG',
                        help=f'plant params file (e.g. {plant_example})')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        dest='overrides', help='override a parameter of the params file(s) '
                        '(YAML value), e.g. --set law=ipid --set k_d=[35.0]')


def print_json(data: Any) -> None:
    """One JSON object on stdout (numpy values converted)."""
    def default(value: Any) -> Any:
        if isinstance(value, np.ndarray):
            return value.tolist()
        if isinstance(value, np.generic):
            return value.item()
        raise TypeError(f'not JSON serialisable: {type(value).__name__}')
    def finite(value: Any) -> Any:
        # JSON has no NaN or infinity: a value that is not a number is null.
        if isinstance(value, float | np.floating) and not np.isfinite(value):
            return None
        if isinstance(value, np.ndarray):
            return finite(value.tolist())
        if isinstance(value, dict):
            return {k: finite(v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [finite(v) for v in value]
        return value
    print(json.dumps(finite(data), default=default, allow_nan=False))


def format_joint_values(values: Iterable[float], fmt: str = '{:.6g}') -> str:
    return ', '.join(fmt.format(v) for v in values)
