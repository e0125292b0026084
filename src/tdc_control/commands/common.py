"""Helpers the sub-commands share: loading controller/plant configs with --set overrides."""

from __future__ import annotations

import json
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from tdc_control import interface
from tdc_control.laws import law_specs
from tdc_control.params import Params, load_params_file, parse_override
from tdc_control.reference import REFERENCE_SPECS
from tdc_plant_sim import plant_specs
from tdc_plant_sim.registry import MODEL_SPEC

CONTROLLER_NODE = interface.CONTROLLER_NODE
PLANT_NODE = interface.PLANT_NODE


def load_configs(controller_path: str, plant_path: str,
                 overrides: Sequence[str] = ()) -> tuple[Params, Params]:
    """Load both params files and apply ``NAME=VALUE`` overrides.

    An override goes to every file that has the name; a name neither has goes to the file
    whose law/model declares it; a name nobody declares is an error.
    """
    controller = load_params_file(controller_path, CONTROLLER_NODE)
    plant = load_params_file(plant_path, PLANT_NODE)
    controller_names = {s.name for s in law_specs() + REFERENCE_SPECS} | {'joints'}
    model = plant.get('model', MODEL_SPEC.default)
    plant_names = {s.name for s in plant_specs(model)}
    for text in overrides:
        name, value = parse_override(text)
        targets = [params for params in (controller, plant) if name in params]
        if not targets:
            if name in controller_names:
                targets = [controller]
            elif name in plant_names:
                targets = [plant]
            else:
                raise ValueError(f'--set {name}: no such parameter in {controller_path} or '
                                 f'{plant_path}, nor of law {controller.get("law")!r} or '
                                 f'model {model!r}')
        for params in targets:
            params[name] = value
    return controller, plant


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
