"""The controller's and the plant's params files of a run, loaded with ``--set`` overrides and
checked as the nodes check them (unknown names, types, rules: one line naming the field); the
offline tools and campaigns share them.
"""

from __future__ import annotations

import difflib
import sys
from collections.abc import Sequence
from typing import Any

from tdc_control import interface
from tdc_control.loop.validation import controller_specs, validate_params
from tdc_control.param_sections import name_origins, package_parameter_names, sort_unknown
from tdc_control.params import ConfigError, Params, check_names, check_specs, period_count
from tdc_control.params_files import load_params_file, parse_override
from tdc_plant_sim.node_specs import PLANT_NODE_SPECS

CONTROLLER_NODE = interface.CONTROLLER_NODE


PLANT_NODE = interface.PLANT_NODE


def plant_parameter_names(model: Any) -> set[str]:
    from tdc_plant_sim import plant_specs
    return {s.name for s in plant_specs(model) + PLANT_NODE_SPECS}


def _default_model() -> Any:
    from tdc_plant_sim.registry import MODEL_SPEC
    return MODEL_SPEC.default


def controller_parameter_names() -> set[str]:
    return {s.name for s in controller_specs()}


def _check_file_names(params: Params, known: set[str], path: str, node: str) -> Params:
    """``params`` of file ``path`` for ``node`` without the names its wildcard sections give
    for other nodes (:mod:`tdc_control.param_sections`: another node's of this package
    silently, any other with a warning on stderr); an unknown name of the node's own section
    is a ConfigError."""
    if all(name in known for name in params):
        return params
    origins = name_origins([path], f'/{node}')
    dropped, warnings = sort_unknown(params, known, package_parameter_names(node), origins,
                                     path)
    for line in warnings:
        print(f'warning: {line}', file=sys.stderr)
    return {name: value for name, value in params.items() if name not in dropped}


def load_node_params(path: str, node: str) -> Params:
    """The parameters of params file ``path`` for ``node`` (the controller's or the plant's
    name), without the names its wildcard sections hold for the other node
    (:func:`_check_file_names`); values not yet checked."""
    params = load_params_file(path, node)
    known = (plant_parameter_names(params.get('model', _default_model())) if node == PLANT_NODE
             else controller_parameter_names())
    return _check_file_names(params, known, path, node)


def load_controller(path: str, overrides: Sequence[str] = (),
                    n_joints: int | None = None) -> Params:
    """A controller params file with ``NAME=VALUE`` overrides, checked as the node checks
    it: unknown names refused, every value by its spec's rule, and (given ``n_joints``,
    else from its ``joints``) the whole set by :func:`validate_params`. The values as given
    (ints as floats for doubles); defaults are not filled in."""
    params = _check_file_names(load_params_file(path, CONTROLLER_NODE),
                               controller_parameter_names(), path, CONTROLLER_NODE)
    for text in overrides:
        name, value = parse_override(text)
        check_names([name], controller_parameter_names(), f'--set {name}')
        params[name] = value
    return check_controller(params, n_joints)


def check_controller(params: Params, n_joints: int | None = None) -> Params:
    """``params`` checked by :func:`validate_params` (values by their specs; the whole set
    when the number of joints is known, from ``n_joints`` or the ``joints`` parameter)."""
    joints = params.get('joints')
    if n_joints is None and isinstance(joints, list) and joints:
        n_joints = len(joints)
    checked = check_specs(params, controller_specs(), n_joints)
    if n_joints is not None:
        checked.update({k: v for k, v in validate_params(checked, n_joints).items()
                        if k in params})
    return checked


def load_plant(path: str, overrides: Sequence[str] = ()) -> Params:
    """A plant params file with ``NAME=VALUE`` overrides: names checked against the model's
    and the plant node's specs, values by their rules."""
    params = load_params_file(path, PLANT_NODE)
    model = params.get('model', _default_model())
    params = _check_file_names(params, plant_parameter_names(model), path, PLANT_NODE)
    for text in overrides:
        name, value = parse_override(text)
        params[name] = value
    return check_plant(params, path)


def check_plant(params: Params, where: str) -> Params:
    from tdc_plant_sim.registry import MODEL_SPEC, check_plant_params
    check_names(params, plant_parameter_names(params.get('model', MODEL_SPEC.default)), where)
    checked = check_plant_params(params)
    return check_specs(checked, PLANT_NODE_SPECS)


def load_configs(controller_path: str, plant_path: str,
                 overrides: Sequence[str] = ()) -> tuple[Params, Params]:
    """Load both params files and apply ``NAME=VALUE`` overrides, checked as the nodes check
    them (unknown names refused, every value by its spec, the controller's whole set by
    :func:`validate_params` for the plant's number of joints).

    An override goes to every file that has the name; a name neither has goes to the file
    whose law/model declares it; a name nobody declares is an error.
    """
    from tdc_plant_sim.registry import MODEL_SPEC
    controller = load_params_file(controller_path, CONTROLLER_NODE)
    plant = load_params_file(plant_path, PLANT_NODE)
    controller_names = controller_parameter_names()
    controller = _check_file_names(controller, controller_names, controller_path,
                                   CONTROLLER_NODE)
    model = plant.get('model', MODEL_SPEC.default)
    plant_names = plant_parameter_names(model)
    plant = _check_file_names(plant, plant_names, plant_path, PLANT_NODE)
    for text in overrides:
        name, value = parse_override(text)
        targets = [params for params in (controller, plant) if name in params]
        if not targets:
            if name in controller_names:
                targets = [controller]
            elif name in plant_names:
                targets = [plant]
            else:
                known = controller_names | plant_names
                close = difflib.get_close_matches(name, sorted(known), n=1)
                raise ConfigError(f'--set {name}: no such parameter in {controller_path} or '
                                  f'{plant_path}, nor of law {controller.get("law")!r} or '
                                  f'model {model!r}'
                                  + (f' (did you mean {close[0]!r}?)' if close else ''))
        for params in targets:
            params[name] = value
    plant = check_plant(plant, plant_path)
    joints = plant.get('joints') or controller.get('joints')
    n_joints = len(joints) if isinstance(joints, list) and joints else None
    return check_controller(controller, n_joints), plant


def check_duration(controller: Params, duration_s: Any, name: str = '--duration') -> int:
    """The run's number of periods; a ConfigError for less than one period or more than
    :data:`~tdc_control.params.MAX_PERIODS` (checked before anything is allocated)."""
    return period_count(duration_s, float(controller.get('sample_period', 0.001)), name)
