"""ParamSpec ↔ rcl parameters: the one bridge both nodes use.

A :class:`~tdc_control.params.ParamSpec` becomes an ``rcl_interfaces/ParameterDescriptor``
(description, FloatingPointRange/IntegerRange for scalars, the rule in
``additional_constraints`` for arrays and choices, read_only), is declared on a node with
its params-file override if one was given (``--ros-args --params-file``, ``-p``), and the
node's parameters come back as the flat ``{dotted name: python value}`` dict the laws,
references and plants take.

Two rclpy details handled here so the nodes need not care:

- an empty-array default (``ipid.k: []``) would be typed BYTE_ARRAY by rclpy's inference;
  it is declared with the spec's type (DOUBLE_ARRAY) explicitly;
- a params file may write a double as ``1`` or ``[35]``; rclpy would then refuse the
  declared DOUBLE type, so integer overrides of double specs are converted first (and only
  those: a bool or a nested list is refused by name, :meth:`ParamSpec.check`).

Start-up errors (a bad or unknown override, a missing or malformed ``--params-file``) are one
line on stderr and exit code 2 (:func:`run_node`).
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import re
import sys
import tempfile
from collections.abc import Callable, Iterable, Iterator, Mapping, Sequence
from typing import Any

import rclpy
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from tdc_control.param_sections import (
    name_origins,
    package_parameter_names,
    params_files,
    sort_unknown,
)
from tdc_control.params import ConfigError, Params, ParamSpec, check_names

# moved to tdc_control.ros.input; the name stays importable from here

_TYPES: dict[str, Parameter.Type] = {
    'bool': Parameter.Type.BOOL,
    'integer': Parameter.Type.INTEGER,
    'double': Parameter.Type.DOUBLE,
    'string': Parameter.Type.STRING,
    'double_array': Parameter.Type.DOUBLE_ARRAY,
    'integer_array': Parameter.Type.INTEGER_ARRAY,
    'string_array': Parameter.Type.STRING_ARRAY,
}
_INT_MAX = 2**63 - 1


def parameter_type(spec: ParamSpec) -> Parameter.Type:
    return _TYPES[spec.type]


def descriptor(spec: ParamSpec) -> ParameterDescriptor:
    """The ParameterDescriptor of ``spec`` (what ``ros2 param describe`` and rqt show).

    The range is the spec's closed hull (a ROS range is closed: "> 0" shows as [0, …]);
    ``additional_constraints`` always states the exact rule (:meth:`ParamSpec.rule`), which is
    what the node accepts, and says so when the range is only the hull of an open bound.
    """
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only,
                               type=parameter_type(spec).value)
    low = -math.inf if spec.min_value is None else spec.min_value
    high = math.inf if spec.max_value is None else spec.max_value
    if spec.min_value is not None or spec.max_value is not None:
        if spec.type == 'double':
            # rclpy compares with the bounds; keep them finite for tools that draw sliders.
            desc.floating_point_range = [FloatingPointRange(
                from_value=max(low, -sys.float_info.max),
                to_value=min(high, sys.float_info.max), step=0.0)]
        elif spec.type == 'integer':
            desc.integer_range = [IntegerRange(
                from_value=-_INT_MAX if math.isinf(low) else math.ceil(low),
                to_value=_INT_MAX if math.isinf(high) else math.floor(high), step=0)]
    constraints = spec.rule()
    if spec.open_bounds and spec.type in ('double', 'integer'):
        constraints += ' (the range is the closed hull: its open end is not accepted)'
    desc.additional_constraints = constraints
    return desc


def coerce(spec: ParamSpec, value: Any) -> Any:
    """``value`` in the Python type rclpy expects for ``spec.type``, checked by the spec's
    rule (:meth:`ParamSpec.check`: ints to floats for doubles, nothing else coerced)."""
    return spec.check(value)


def to_parameter(spec: ParamSpec, value: Any) -> Parameter:
    """An rclpy Parameter of the spec's declared type (also for empty arrays)."""
    return Parameter(spec.name, parameter_type(spec), coerce(spec, value))


# Parameters rclpy or rcl declare themselves or read from overrides for their own use.
_FRAMEWORK_PREFIXES = ('qos_overrides.',)
_FRAMEWORK_NAMES = ('use_sim_time', 'start_type_description_service')


# The arguments rclpy was initialised with by run_node (None: sys.argv's), for the paths of
# the params files: rclpy keeps only the parameters they gave, not which section gave them.
_init_args: list[str] | None = None


def check_overrides(node: Node, specs: Iterable[ParamSpec]) -> None:
    """Refuse overrides (``-p NAME:=…``, params file entries) that name no parameter of
    the node: a typo such as ``m_barr`` would otherwise be ignored in silence. A name that
    only a wildcard section (``/**``) of a params file gives is another node's there: one of
    this package's other node is skipped, any other one logged as a warning
    (:mod:`tdc_control.param_sections`)."""
    overrides: Mapping[str, Parameter] = getattr(node, '_parameter_overrides', {})
    names = [name for name in overrides if not name.startswith(_FRAMEWORK_PREFIXES)
             and name not in _FRAMEWORK_NAMES]
    known = {spec.name for spec in specs} | set(node._parameters)
    where = 'parameter overrides (--ros-args -p, --params-file)'
    if all(name in known for name in names):
        return
    files = params_files(sys.argv if _init_args is None else _init_args)
    origins = name_origins(files, node.get_fully_qualified_name())
    _, warnings = sort_unknown(names, known, package_parameter_names(node.get_name()),
                               origins, where)
    for line in warnings:
        node.get_logger().warning(line)


def declare_specs(node: Node, specs: Iterable[ParamSpec],
                  defaults: Mapping[str, Any] | None = None, *,
                  complete: bool = True,
                  refused: dict[str, ConfigError] | None = None) -> Params:
    """Declare every spec on ``node`` and return the resulting flat parameters.

    The value is, in this order: the node's override (params file, ``-p``), ``defaults``
    (node-specific defaults), the spec's default; each is checked by its spec's rule, so a
    bad override is a :class:`ConfigError` naming it. With ``complete`` (the last call of a
    node's declarations) an override that names no parameter declared is refused too.

    With ``refused`` (a managed node that starts unconfigured and checks at configure) a
    value that breaks its rule is not raised: the spec's default is declared instead and
    the error kept in ``refused`` under the name, for the node to report until the
    parameter is set. (rcl cannot hold the bad value: the descriptor's type and range
    refuse it.)
    """
    specs = tuple(specs)
    overrides: Mapping[str, Parameter] = getattr(node, '_parameter_overrides', {})
    values: Params = {}
    for spec in specs:
        if node.has_parameter(spec.name):
            values[spec.name] = node.get_parameter(spec.name).value
            continue
        if spec.name in overrides:
            value = overrides[spec.name].value
        elif defaults is not None and spec.name in defaults:
            value = defaults[spec.name]
        else:
            value = spec.default
        try:
            parameter = to_parameter(spec, value)
        except ConfigError as exc:
            if refused is None:
                raise
            refused[spec.name] = exc
            parameter = to_parameter(spec, spec.default)
        if isinstance(parameter.value, list) and not parameter.value:
            # declare_parameter() re-infers the type from the value and calls an empty list
            # BYTE_ARRAY; declare the typed Parameter the way declare_parameters() does.
            node._declare_parameter_common([parameter], {spec.name: descriptor(spec)})
        else:
            node.declare_parameter(spec.name, parameter.value, descriptor(spec),
                                   ignore_override=True)
        values[spec.name] = parameter.value
    if complete:
        check_overrides(node, specs)
    return values


def parameters_to_dict(parameters: Sequence[Parameter]) -> Params:
    """rclpy Parameters (e.g. those handed to an on-set callback) as a flat dict."""
    out: Params = {}
    for parameter in parameters:
        value = parameter.value
        if parameter.type_ in (Parameter.Type.DOUBLE_ARRAY, Parameter.Type.INTEGER_ARRAY,
                               Parameter.Type.STRING_ARRAY, Parameter.Type.BOOL_ARRAY):
            value = list(value)
        out[parameter.name] = value
    return out


def node_params(node: Node, names: Iterable[str]) -> Params:
    """The present values of ``names`` on ``node`` as a flat dict."""
    return parameters_to_dict(node.get_parameters(list(names)))


def check_types(specs: Mapping[str, ParamSpec], changes: Sequence[Parameter]) -> None:
    """Raise :class:`ConfigError` naming the field if a change names no parameter (``''``
    included), has another type than its spec or breaks the spec's rule."""
    for parameter in changes:
        spec = specs.get(parameter.name)
        if spec is None:
            check_names([parameter.name], specs, 'SetParameters')
            continue
        if parameter.type_ != parameter_type(spec):
            raise ConfigError(f'{parameter.name}: {parameter.value!r} is of type '
                              f'{parameter.type_.name.lower()}; expected {spec.type}')
        spec.check(parameters_to_dict([parameter])[parameter.name])


class CheckedParameters(Node):
    """A node whose SetParameters answers name the field: unknown names (also ``''``,
    which rclpy would create), wrong types and values that break a spec's rule are refused
    with the field, the value and the rule before rclpy's own checks (whose reasons say
    ``Wrong parameter type, expected 'Type.DOUBLE_ARRAY' got 'Type.STRING'``, or list no
    name at all). Subclasses set ``self._specs`` (name → spec) before parameters change."""

    _specs: Mapping[str, ParamSpec] = {}

    def set_parameters(self, parameter_list: list[Parameter]) -> list[SetParametersResult]:
        return [self.set_parameters_atomically([parameter]) for parameter in parameter_list]

    def set_parameters_atomically(self, parameter_list: list[Parameter]
                                  ) -> SetParametersResult:
        if self._specs:
            try:
                check_types(self._specs, parameter_list)
            except ConfigError as exc:
                return SetParametersResult(successful=False, reason=str(exc))
        return super().set_parameters_atomically(parameter_list)


# ---------------------------------------------------------------------- running a node
def run_node(factory: Callable[[], Node], name: str, args: Sequence[str] | None = None
             ) -> int:
    """The Jazzy ``main()`` of ros2/demos for one node: init, build, spin until shutdown
    (or until the node's ``finished`` future, if it has one, completes), clean up.

    What the user can fix prints one line on stderr and returns exit code 2: arguments
    rcl refuses (a missing or malformed ``--params-file``, a bad ``-p``), and a
    :class:`ConfigError` from the node's constructor (a value breaking its rule, an unknown
    parameter name). Anything else is a bug and keeps its traceback.
    """
    global _init_args
    _init_args = None if args is None else list(args)
    try:
        with _stderr_kept_on_success():
            rclpy.init(args=_init_args)
    except (RuntimeError, ValueError) as exc:  # rcl refuses the arguments (RCLError)
        print(f'{name}: error: {rcl_error_line(exc)}', file=sys.stderr)
        return 2
    try:
        node = factory()
    except ConfigError as exc:
        print(f'{name}: error: {" ".join(str(exc).split())}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    # rclpy.experimental.EventsExecutor would cut the per-callback overhead, but in this
    # rclpy (7.1) it busy-spins and ignores SIGTERM; the standard executor it is.
    # Everything built so far lives as long as the node: move it out of the collector's
    # reach, so that a full collection in the loop does not stall a tick by milliseconds.
    gc.collect()
    gc.freeze()
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    try:
        finished = getattr(node, 'finished', None)
        if finished is None:
            executor.spin()
        else:
            executor.spin_until_future_complete(finished)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        close = getattr(node, 'close', None)
        if close is not None:
            close()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


@contextlib.contextmanager
def _stderr_kept_on_success() -> Iterator[None]:
    """Hold what C code writes to stderr (rcl logs ``Failed to parse global arguments``
    besides raising) and pass it on only if the block succeeds: a failure is one line."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        ok = False
        try:
            yield
            ok = True
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            if ok:
                held.seek(0)
                sys.stderr.write(held.read().decode(errors='replace'))


def rcl_error_line(exc: BaseException) -> str:
    """rcl's argument error as one line: its first line (rcl appends ``, at
    ./src/rcl/arguments.c:…`` and the error-state backtrace), whitespace folded."""
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    text = re.sub(r',? at \S+\.c:\d+.*$', '', text)
    return ' '.join(text.split())
