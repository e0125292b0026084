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
  declared DOUBLE type, so integer overrides of double specs are converted first.
"""

from __future__ import annotations

import gc
import math
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from typing import Any

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter

from tdc_control.params import Params, ParamSpec

# moved to tdc_control.ros.input; the name stays importable from here
from tdc_control.ros.input import DedicatedSubscription as DedicatedSubscription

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
    """The ParameterDescriptor of ``spec`` (what ``ros2 param describe`` and rqt show)."""
    desc = ParameterDescriptor(description=spec.description, read_only=spec.read_only,
                               type=parameter_type(spec).value)
    low = -math.inf if spec.min_value is None else spec.min_value
    high = math.inf if spec.max_value is None else spec.max_value
    constraints = []
    if spec.min_value is not None or spec.max_value is not None:
        if spec.type == 'double':
            # rclpy compares with the bounds; keep them finite for tools that draw sliders.
            desc.floating_point_range = [FloatingPointRange(
                from_value=max(low, -sys.float_info.max),
                to_value=min(high, sys.float_info.max), step=0.0)]
        elif spec.type == 'integer':
            desc.integer_range = [IntegerRange(
                from_value=-_INT_MAX if math.isinf(low) else int(low),
                to_value=_INT_MAX if math.isinf(high) else int(high), step=0)]
        else:
            constraints.append(f'each value in [{low:g}, {high:g}]')
    if spec.choices:
        constraints.append('one of: ' + ', '.join(spec.choices))
    desc.additional_constraints = '; '.join(constraints)
    return desc


def coerce(spec: ParamSpec, value: Any) -> Any:
    """``value`` in the Python type rclpy expects for ``spec.type`` (ints to floats for
    doubles, tuples to lists); other mismatches are left for rclpy to reject by name."""
    if spec.type == 'double' and isinstance(value, int) and not isinstance(value, bool):
        return float(value)
    if spec.type == 'double_array' and isinstance(value, (list, tuple)):
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            return [float(v) for v in value]
    if isinstance(value, tuple):
        return list(value)
    return value


def to_parameter(spec: ParamSpec, value: Any) -> Parameter:
    """An rclpy Parameter of the spec's declared type (also for empty arrays)."""
    return Parameter(spec.name, parameter_type(spec), coerce(spec, value))


def declare_specs(node: Node, specs: Iterable[ParamSpec],
                  defaults: Mapping[str, Any] | None = None) -> Params:
    """Declare every spec on ``node`` and return the resulting flat parameters.

    The value is, in this order: the node's override (params file, ``-p``), ``defaults``
    (node-specific defaults), the spec's default. Raises ``ValueError`` naming the parameter
    when an override has a type that cannot be the spec's.
    """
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
        except (TypeError, ValueError, AssertionError):
            raise ValueError(f'{spec.name}: {value!r} is not of type {spec.type}') from None
        if isinstance(parameter.value, list) and not parameter.value:
            # declare_parameter() re-infers the type from the value and calls an empty list
            # BYTE_ARRAY; declare the typed Parameter the way declare_parameters() does.
            node._declare_parameter_common([parameter], {spec.name: descriptor(spec)})
        else:
            node.declare_parameter(spec.name, parameter.value, descriptor(spec),
                                   ignore_override=True)
        values[spec.name] = parameter.value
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
    """Raise ``ValueError`` if a change has another type than its spec (for the reason)."""
    for parameter in changes:
        spec = specs.get(parameter.name)
        if spec is not None and parameter.type_ != parameter_type(spec):
            raise ValueError(f'{parameter.name}: {parameter.value!r} is of type '
                             f'{parameter.type_.name.lower()}; expected {spec.type}')


# ---------------------------------------------------------------------- running a node
def run_node(factory: Callable[[], Node], name: str, args: Sequence[str] | None = None
             ) -> int:
    """The Jazzy ``main()`` of ros2/demos for one node: init, build, spin until shutdown
    (or until the node's ``finished`` future, if it has one, completes), clean up.

    A configuration error (``ValueError`` from the constructor) prints one line, exit 2.
    """
    rclpy.init(args=None if args is None else list(args))
    try:
        node = factory()
    except ValueError as exc:
        print(f'{name}: error: {exc}', file=sys.stderr)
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
