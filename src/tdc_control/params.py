"""One configuration format everywhere: ROS 2 params files.

The live nodes load ``config/*.yaml`` with ``--ros-args --params-file``; the offline tools
(``tdc sim``, ``tdc analyze``, ...) load the very same files with :func:`load_params_file`.
Nested maps under ``ros__parameters`` flatten to dotted names (``ipid: {k: ...}`` is the
parameter ``ipid.k``), exactly as rcl's params-file parser does.

Every configurable value is described once by a :class:`ParamSpec` (name, default, type,
description, range, read-only flag). The laws and plants publish their specs; the nodes turn
them into ``rcl_interfaces/ParameterDescriptor`` and the CLI validates ``--set`` overrides
against them. No ROS import here.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ParamValue = bool | int | float | str | list[float] | list[int] | list[str] | list[bool]
Params = dict[str, Any]

# The parameter types a spec may have; names follow rcl_interfaces/ParameterType.
PARAM_TYPES = ('bool', 'integer', 'double', 'string', 'double_array', 'integer_array',
               'string_array')


@dataclass(frozen=True)
class ParamSpec:
    """Description of one parameter: the single source for nodes, configs and CLI."""

    name: str
    default: Any
    type: str
    description: str
    min_value: float | None = None
    max_value: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if self.type not in PARAM_TYPES:
            raise ValueError(f'ParamSpec {self.name!r}: type {self.type!r} is not one of '
                             f'{PARAM_TYPES}')


class _ParamsLoader(yaml.SafeLoader):
    """YAML as rcl's params-file parser reads it: ``1e7`` and ``1.0e7`` are doubles (plain
    PyYAML, following YAML 1.1, reads them as strings)."""


_ParamsLoader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r"""^(?:[-+]?[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                   |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
                   |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                   |[-+]?\.(?:inf|Inf|INF)
                   |\.(?:nan|NaN|NAN))$""", re.X),
    list('-+0123456789.'))


def yaml_load(text: str) -> Any:
    """Parse YAML text with the params-file number rules."""
    return yaml.load(text, Loader=_ParamsLoader)


class ConfigError(ValueError):
    """A configuration file or override that cannot be used; the message says why."""


def flatten(tree: Mapping[str, Any], prefix: str = '') -> Params:
    """Flatten nested maps to dotted parameter names, as rcl's params-file parser does."""
    flat: Params = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            flat.update(flatten(value, prefix=f'{name}.'))
        else:
            flat[name] = value
    return flat


def load_params_file(path: str | Path, node_name: str | None = None) -> Params:
    """Read a ROS 2 params file and return its parameters as a flat ``{name: value}`` map.

    Sections for ``/**`` (every node) apply first, then the section of ``node_name`` if one is
    given, so node-specific values win, as with ``--params-file``.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding='utf-8')
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read params file ({exc.strerror})') from None
    try:
        document = yaml_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path}: not valid YAML ({exc})') from None
    if not isinstance(document, Mapping):
        raise ConfigError(f'{path}: expected a map of node names to ros__parameters, '
                          f'got {type(document).__name__}')
    sections = ['/**']
    if node_name:
        sections += [node_name, f'/{node_name}']
    params: Params = {}
    found = False
    for section in sections:
        if section not in document:
            continue
        body = document[section]
        if not isinstance(body, Mapping) or 'ros__parameters' not in body:
            raise ConfigError(f'{path}: section {section!r} has no ros__parameters map')
        if not isinstance(body['ros__parameters'], Mapping):
            raise ConfigError(f'{path}: {section}.ros__parameters must be a map')
        params.update(flatten(body['ros__parameters']))
        found = True
    if not found:
        raise ConfigError(f'{path}: no section {" or ".join(sections)!s} with ros__parameters')
    return params


def parse_override(text: str) -> tuple[str, Any]:
    """Parse one ``NAME=VALUE`` override; the value is read as YAML (``[35.0]``, ``ipid``)."""
    name, sep, raw = text.partition('=')
    name = name.strip()
    if not sep or not name:
        raise ConfigError(f'--set {text!r}: expected NAME=VALUE, e.g. k_d=[35.0]')
    try:
        value = yaml_load(raw) if raw.strip() else ''
    except yaml.YAMLError as exc:
        raise ConfigError(f'--set {text!r}: value is not valid YAML ({exc})') from None
    return name, value


def apply_defaults(params: Mapping[str, Any], specs: Iterable[ParamSpec]) -> Params:
    """Return ``params`` with every spec's default filled in where the name is absent."""
    merged: Params = {spec.name: spec.default for spec in specs}
    merged.update(params)
    return merged


def check_choice(name: str, value: Any, choices: Sequence[str]) -> str:
    """Return ``value`` if it is one of ``choices``; else a ValueError naming all three."""
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f'{name}: {value!r} is not one of {", ".join(choices)}')
    return value


def joint_array(name: str, value: Any, n_joints: int, *, positive: bool = False,
                non_negative: bool = False, allow_inf: bool = False) -> np.ndarray:
    """Per-joint float array of length ``n_joints`` from a scalar or a length 1 or n list.

    Raises ``ValueError`` naming the parameter, the value and the rule that it breaks.
    """
    try:
        array = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f'{name}: {value!r} is not a number or a list of numbers') from None
    if array.size == 1:
        array = np.full(n_joints, array[0])
    elif array.size != n_joints:
        raise ValueError(f'{name}: {value!r} has {array.size} values; expected 1 or '
                         f'{n_joints} (one per joint)')
    if np.isnan(array).any() or (not allow_inf and np.isinf(array).any()):
        raise ValueError(f'{name}: {value!r} must be finite')
    if positive and (array <= 0).any():
        raise ValueError(f'{name}: {value!r} must be > 0')
    if non_negative and (array < 0).any():
        raise ValueError(f'{name}: {value!r} must be >= 0')
    return array


def positive_float(name: str, value: Any) -> float:
    """A finite float > 0, or a ValueError naming the parameter and the value."""
    number = finite_float(name, value)
    if number <= 0:
        raise ValueError(f'{name}: {value!r} must be > 0')
    return number


def finite_float(name: str, value: Any) -> float:
    """A finite float, or a ValueError naming the parameter and the value."""
    if isinstance(value, bool):
        raise ValueError(f'{name}: {value!r} is not a number')
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ValueError(f'{name}: {value!r} is not a number') from None
    if not math.isfinite(number):
        raise ValueError(f'{name}: {value!r} must be finite')
    return number


def positive_int(name: str, value: Any) -> int:
    """An integer >= 1, or a ValueError naming the parameter and the value."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ValueError(f'{name}: {value!r} must be an integer >= 1')
    return int(value)


def to_param_value(value: Any) -> Any:
    """Convert numpy values to plain Python (lists of float) for YAML and ROS parameters."""
    if isinstance(value, np.ndarray):
        return [float(v) for v in value.reshape(-1)]
    if isinstance(value, np.generic):
        return value.item()
    return value


def dump_params_yaml(params: Mapping[str, Any], node: str = '/**') -> str:
    """Render flat dotted parameters as a params-file YAML (nested maps, one node section)."""
    tree: dict[str, Any] = {}
    for name, value in params.items():
        parts = name.split('.')
        branch = tree
        for part in parts[:-1]:
            branch = branch.setdefault(part, {})
        branch[parts[-1]] = to_param_value(value)
    return yaml.safe_dump({node: {'ros__parameters': tree}}, sort_keys=False,
                          default_flow_style=None)
