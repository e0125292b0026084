"""Parameters: one rule per parameter, and the errors the user can fix.

Every configurable value is described once by a :class:`ParamSpec` (name, default, type,
description, its rule, read-only flag). The laws and plants publish their specs; the nodes turn
them into ``rcl_interfaces/ParameterDescriptor`` and validate with them, and the CLI refuses
unknown names and checks every value against them: one rule per parameter, so what
``ros2 param describe`` shows is what is accepted. The params files they come from are read by
:mod:`tdc_control.params_files`. No ROS import here, and numpy only inside the functions that
make arrays: the CLI's parsers and errors come from here before any command runs.
"""

from __future__ import annotations

import array
import difflib
import math
import numbers
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    import numpy as np

ParamValue = bool | int | float | str | list[float] | list[int] | list[str] | list[bool]
Params = dict[str, Any]

# The parameter types a spec may have; names follow rcl_interfaces/ParameterType.
PARAM_TYPES = ('bool', 'integer', 'double', 'string', 'double_array', 'integer_array',
               'string_array')


class UserError(Exception):
    """Root of the errors the user causes and can fix (configuration, files, arguments):
    printed as one line, exit code 2. Anything else is a bug and shows its traceback."""


class ConfigError(UserError, ValueError):
    """A configuration the user can fix (params file, override, parameter value): one line
    naming the field, the value and the rule; the CLI exits 2, a node at start-up too.

    A ``ValueError`` for callers that catch those."""

    @property
    def field(self) -> str:
        """The parameter the message names first (messages read ``field: value …``)."""
        return str(self).split(': ', 1)[0]


_NUMBER_TYPES = ('double', 'integer', 'double_array', 'integer_array')
_ARRAY_ELEMENT = {'double_array': 'double', 'integer_array': 'integer', 'string_array': 'string',
                  'bool_array': 'bool'}


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: name, default, type, description and its rule, the single source for
    the nodes' ParameterDescriptors (what ``ros2 param describe`` shows), the validation of
    the nodes and of the CLI, and the params files.

    The rule: bounds ``ge`` (≥; ``min_value`` is an alias), ``gt`` (>), ``le`` (≤;
    ``max_value``), ``lt`` (<) on a number or on each value of an array; ``finite`` (NaN is
    never accepted; ±inf only when ``finite`` is False); ``choices`` for strings;
    ``per_joint`` for arrays (k: k values, or k per joint), ``allow_empty`` for an array
    that may be empty. After construction ``min_value`` / ``max_value`` hold the closed hull
    of the bounds (a ROS range cannot say "> 0"; :meth:`rule` says it).

    >>> ParamSpec('m_bar', [0.5], 'double_array', 'M̄ (kg·m²).', gt=0.0, per_joint=1).rule()
    'each value > 0 and finite; 1 or n_joints values'
    """

    name: str
    default: Any
    type: str
    description: str
    min_value: float | None = None
    max_value: float | None = None
    read_only: bool = False
    choices: tuple[str, ...] = ()
    gt: float | None = None
    ge: float | None = None
    lt: float | None = None
    le: float | None = None
    finite: bool = True
    per_joint: int = 0
    allow_empty: bool = False

    def __post_init__(self) -> None:
        if self.type not in PARAM_TYPES:
            raise ValueError(f'ParamSpec {self.name!r}: type {self.type!r} is not one of '
                             f'{PARAM_TYPES}')
        if self.min_value is not None and self.ge is None and self.gt is None:
            object.__setattr__(self, 'ge', self.min_value)
        if self.max_value is not None and self.le is None and self.lt is None:
            object.__setattr__(self, 'le', self.max_value)
        low = self.ge if self.gt is None else self.gt
        high = self.le if self.lt is None else self.lt
        object.__setattr__(self, 'min_value', low)
        object.__setattr__(self, 'max_value', high)

    # ------------------------------------------------------------------ the rule
    @property
    def open_bounds(self) -> bool:
        """True when a bound is strict (> or <): a ROS range shows its closed hull only."""
        return self.gt is not None or self.lt is not None

    def rule(self) -> str:
        """The rule in words, e.g. ``each value > 0 and finite; 1 or n_joints values``."""
        parts = []
        bounds = [self._bounds_text()] if self._bounds_text() else []
        if self.type in _NUMBER_TYPES:
            if self.type.endswith('array'):
                what = 'each value'
            else:
                what = 'a number' if self.type == 'double' else 'an integer'
            if self.type.startswith('double'):
                bounds.append('finite' if self.finite else 'not NaN')
            parts.append(f'{what} {" and ".join(bounds)}' if bounds else what)
        if self.choices:
            parts.append('one of: ' + ', '.join(self.choices))
        if self.type.endswith('array'):
            if self.per_joint == 1:
                parts.append('1 or n_joints values')
            elif self.per_joint > 1:
                parts.append(f'{self.per_joint} values or {self.per_joint} per joint')
            if self.allow_empty:
                parts.append('or empty')
        return '; '.join(parts)

    def _refuse(self, value: Any, problem: str) -> ConfigError:
        rule = self.rule()
        return ConfigError(f'{self.name}: {value!r} {problem}' + (f' (rule: {rule})'
                                                                  if rule else ''))

    def _bounds_text(self) -> str:
        bounds = [f'{op} {value:g}' for op, value in (('>', self.gt), ('>=', self.ge),
                                                       ('<', self.lt), ('<=', self.le))
                  if value is not None]
        return ' and '.join(bounds)

    def check(self, value: Any, n_joints: int | None = None, shown: Any = None) -> Any:
        """``value`` if it satisfies this spec (ints as floats for doubles, arrays as lists),
        else a :class:`ConfigError` naming the field, the value (``shown`` if given) and the
        rule. Types are not coerced: a bool is not a number, a string not a list, a nested
        list not an array. ``n_joints`` (if given) checks the length of per-joint arrays."""
        whole = value if shown is None else shown
        kind = self.type
        if kind.endswith('_array'):
            if not isinstance(value, (list, tuple, array.array)):   # array: rclpy's arrays
                raise self._refuse(whole, f'is not a list (type {kind})')
            element = _ARRAY_ELEMENT[kind]
            items = [self._element(v, element, whole) for v in value]
            if not items and not self.allow_empty and self.per_joint:
                raise self._refuse(whole, 'is empty')
            group = self.per_joint
            if items and group and n_joints is not None and len(items) not in (
                    group, group * n_joints):
                expected = f'{group} or {group * n_joints}' if n_joints > 1 else f'{group}'
                raise self._refuse(whole, f'has {len(items)} values; expected {expected} '
                                   f'({"one" if group == 1 else group} per joint)')
            return items
        return self._element(value, kind, whole)

    def _element(self, item: Any, kind: str, whole: Any) -> Any:
        if kind == 'bool':
            if not isinstance(item, bool):
                raise self._refuse(whole, f'is not a bool (type {self.type})')
            return item
        if kind == 'string':
            if not isinstance(item, str):
                raise self._refuse(whole, f'is not a string (type {self.type})')
            if self.choices and item not in self.choices:
                raise self._refuse(whole, f'is not one of {", ".join(self.choices)}')
            return item
        # numbers.Real and numbers.Integral: Python's and numpy's numbers (numpy registers its
        # scalar types with them), without importing numpy here
        if isinstance(item, bool) or not isinstance(item, numbers.Real):
            noun = 'an integer' if kind == 'integer' else 'a number'
            raise self._refuse(whole, f'is not {noun} (type {self.type})')
        if kind == 'integer':
            if not isinstance(item, numbers.Integral):
                raise self._refuse(whole, f'is not an integer (type {self.type})')
            number: float = int(item)
        else:
            number = float(item)
            if math.isnan(number) or (self.finite and math.isinf(number)):
                raise self._refuse(whole, 'must be finite' if self.finite else 'must not be NaN')
        if ((self.gt is not None and not number > self.gt)
                or (self.ge is not None and not number >= self.ge)
                or (self.lt is not None and not number < self.lt)
                or (self.le is not None and not number <= self.le)):
            raise self._refuse(whole, f'must be {self._bounds_text()}')
        return number


def check_specs(params: Mapping[str, Any], specs: Iterable[ParamSpec],
                n_joints: int | None = None) -> Params:
    """Check each value of ``params`` that has a spec (:meth:`ParamSpec.check`); the checked
    values (ints as floats for doubles, arrays as lists), other names unchanged."""
    by_name = {spec.name: spec for spec in specs}
    return {name: (by_name[name].check(value, n_joints) if name in by_name else value)
            for name, value in params.items()}


def check_names(names: Iterable[str], known: Iterable[str], where: str) -> None:
    """Refuse names not in ``known`` (typos such as ``m_barr``, or ``''``), in one line
    naming them all and the closest known names; ``where`` says whose parameters."""
    known = set(known)
    unknown = sorted({name for name in names if name not in known})
    if not unknown:
        return
    hints = []
    for name in unknown:
        close = difflib.get_close_matches(name, sorted(known), n=1)
        hints.append(f'{name!r}' + (f' (did you mean {close[0]!r}?)' if close else ''))
    raise ConfigError(f'{where}: unknown parameter{"s" if len(unknown) > 1 else ""} '
                      + ', '.join(hints))


def apply_defaults(params: Mapping[str, Any], specs: Iterable[ParamSpec]) -> Params:
    """Return ``params`` with every spec's default filled in where the name is absent."""
    merged: Params = {spec.name: spec.default for spec in specs}
    merged.update(params)
    return merged


# Above this many control periods a run (``tdc sim --duration``, ``tdc demo``) is refused
# before anything is allocated: 10⁸ periods are 28 h at 1 kHz, and ~10 GB of float arrays.
MAX_PERIODS = 100_000_000


def period_count(duration_s: Any, sample_period: float, name: str = 'duration') -> int:
    """The number of whole periods in ``duration_s``: at least 1, at most
    :data:`MAX_PERIODS`; else a ConfigError naming ``name``, the value and the rule."""
    duration = finite_float(name, duration_s)
    ticks = round(duration / sample_period) if duration > 0 else 0
    if ticks < 1:
        raise ConfigError(f'{name}: {duration_s!r} s is less than one sample period '
                          f'({sample_period:g} s); expected at least one period')
    if ticks > MAX_PERIODS:
        raise ConfigError(f'{name}: {duration_s!r} s is {ticks:.3g} periods of {sample_period:g} '
                          f's; expected at most {MAX_PERIODS:.0e} periods')
    return int(ticks)


def spec_array(spec: ParamSpec, value: Any, n_joints: int) -> np.ndarray:
    """A per-joint parameter as a float array of length ``n_joints`` (length 1 broadcasts,
    ``per_joint = k`` gives k·n values), checked by ``spec``'s rule. Also takes numbers and
    numpy arrays (the Python API of the laws); a params-file value must be a list."""
    import numpy as np
    shown = value
    if isinstance(value, np.ndarray) or isinstance(value, (int, float, np.number)) and (
            not isinstance(value, bool)):
        value = np.asarray(value, dtype=float).reshape(-1).tolist()
    items = spec.check(value, n_joints, shown=shown)
    if not items:
        return np.zeros(0)
    array = np.asarray(items, dtype=float)
    group = max(spec.per_joint, 1)
    return np.tile(array, n_joints) if array.size == group and n_joints > 1 else array


def check_choice(name: str, value: Any, choices: Sequence[str]) -> str:
    """Return ``value`` if it is one of ``choices``; else a ValueError naming all three."""
    if not isinstance(value, str) or value not in choices:
        raise ConfigError(f'{name}: {value!r} is not one of {", ".join(choices)}')
    return value


def joint_array(name: str, value: Any, n_joints: int, *, positive: bool = False,
                non_negative: bool = False, allow_inf: bool = False) -> np.ndarray:
    """Per-joint float array of length ``n_joints`` from a scalar or a length 1 or n list.

    Raises ``ValueError`` naming the parameter, the value and the rule that it breaks.
    """
    import numpy as np
    try:
        array = np.array(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ConfigError(f'{name}: {value!r} is not a number or a list of numbers') from None
    if array.size == 1:
        array = np.full(n_joints, array[0])
    elif array.size != n_joints:
        raise ConfigError(f'{name}: {value!r} has {array.size} values; expected 1 or '
                         f'{n_joints} (one per joint)')
    if np.isnan(array).any() or (not allow_inf and np.isinf(array).any()):
        raise ConfigError(f'{name}: {value!r} must be finite')
    if positive and (array <= 0).any():
        raise ConfigError(f'{name}: {value!r} must be > 0')
    if non_negative and (array < 0).any():
        raise ConfigError(f'{name}: {value!r} must be >= 0')
    return array


def positive_float(name: str, value: Any) -> float:
    """A finite float > 0, or a ValueError naming the parameter and the value."""
    number = finite_float(name, value)
    if number <= 0:
        raise ConfigError(f'{name}: {value!r} must be > 0')
    return number


def all_finite(values: np.ndarray) -> bool:
    """No NaN or ±inf among ``values``: a finite sum proves it (in Python floats: no numpy
    error-state machinery on the hot path); a sum that overflowed is not proof of the
    contrary, so only then is every value checked."""
    floats = values.tolist()
    return math.isfinite(sum(floats)) or all(map(math.isfinite, floats))


def finite_float(name: str, value: Any) -> float:
    """A finite float, or a ValueError naming the parameter and the value."""
    if isinstance(value, bool):
        raise ConfigError(f'{name}: {value!r} is not a number')
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ConfigError(f'{name}: {value!r} is not a number') from None
    if not math.isfinite(number):
        raise ConfigError(f'{name}: {value!r} must be finite')
    return number


def positive_int(name: str, value: Any) -> int:
    """An integer >= 1, or a ValueError naming the parameter and the value."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < 1:
        raise ConfigError(f'{name}: {value!r} must be an integer >= 1')
    return int(value)
