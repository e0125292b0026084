"""ParamSpec ↔ rcl parameters (in-process rclpy node, private domain)."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import pytest
import rclpy
from rcl_interfaces.msg import ParameterType
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

from tdc_control.laws import law_specs
from tdc_control.params import ParamSpec
from tdc_control.reference.generators import REFERENCE_SPECS
from tdc_control.ros.controller_node import NODE_SPECS
from tdc_control.ros.params import (
    check_types,
    declare_specs,
    descriptor,
    node_params,
    parameters_to_dict,
)
from tdc_plant_sim import PLANTS, plant_specs
from tdc_plant_sim.plant_node import NODE_SPECS as PLANT_NODE_SPECS

pytestmark = pytest.mark.ros


@pytest.fixture
def make_node(ros_env: dict[str, str]) -> Iterator[Any]:
    contexts: list[tuple[Context, Node]] = []

    def make(*args: str) -> Node:
        context = Context()
        rclpy.init(context=context, args=['node', '--ros-args', *args],
                   domain_id=int(ros_env['ROS_DOMAIN_ID']))
        node = rclpy.create_node('params_under_test', context=context)
        contexts.append((context, node))
        return node
    try:
        yield make
    finally:
        for context, node in contexts:
            node.destroy_node()
            context.try_shutdown()


def test_descriptor_carries_description_range_and_read_only() -> None:
    double = descriptor(ParamSpec('x', 1.0, 'double', 'An x (s).', min_value=0.0,
                                  max_value=2.0))
    assert double.type == ParameterType.PARAMETER_DOUBLE and double.description == 'An x (s).'
    assert double.floating_point_range[0].from_value == 0.0
    assert double.floating_point_range[0].to_value == 2.0
    integer = descriptor(ParamSpec('n', 3, 'integer', 'N.', min_value=1, read_only=True))
    assert integer.integer_range[0].from_value == 1 and integer.read_only
    array = descriptor(ParamSpec('k', [1.0], 'double_array', 'K.', min_value=0.0))
    assert not array.floating_point_range and (
        array.additional_constraints == 'each value >= 0 and finite')
    choice = descriptor(ParamSpec('m', 'a', 'string', 'M.', choices=('a', 'b')))
    assert choice.additional_constraints == 'one of: a, b'


def test_overrides_are_coerced_and_empty_arrays_typed(make_node: Any) -> None:
    node = make_node('-p', 'k_d:=[35]', '-p', 'sample_period:=1', '-p', 'law:=ipid')
    params = declare_specs(node, law_specs())
    assert params['k_d'] == [35.0] and params['sample_period'] == 1.0
    assert params['law'] == 'ipid'
    assert node.describe_parameter('ipid.k').type == ParameterType.PARAMETER_DOUBLE_ARRAY
    assert params['ipid.k'] == []
    result = node.set_parameters([Parameter('ipid.k', Parameter.Type.DOUBLE_ARRAY, [])])[0]
    assert result.successful
    assert node_params(node, ['ipid.k', 'k_d']) == {'ipid.k': [], 'k_d': [35.0]}
    out_of_range = node.set_parameters([Parameter('sample_period', value=-1.0)])[0]
    assert not out_of_range.successful and 'sample_period' in out_of_range.reason


def test_wrongly_typed_override_names_the_parameter(make_node: Any) -> None:
    node = make_node('-p', 'k_d:=fast')
    with pytest.raises(ValueError, match=r"k_d: 'fast' is not a list \(type double_array\)"):
        declare_specs(node, law_specs())


def test_defaults_argument_and_read_only(make_node: Any) -> None:
    node = make_node()
    params = declare_specs(node, NODE_SPECS, defaults={'joints': ['a', 'b']})
    assert params['joints'] == ['a', 'b']
    result = node.set_parameters([Parameter('joints', value=['c'])])[0]
    assert not result.successful and 'read-only' in result.reason


def test_every_spec_of_every_law_plant_and_node_declares(make_node: Any) -> None:
    """One node per spec set: the defaults of all specs must be valid rcl parameters."""
    sets = [law_specs() + REFERENCE_SPECS + NODE_SPECS]
    sets += [plant_specs(model) + PLANT_NODE_SPECS for model in PLANTS]
    for specs in sets:
        node = make_node()
        unique = {spec.name: spec for spec in specs}
        params = declare_specs(node, unique.values())
        for name, spec in unique.items():
            value = params[name]
            if spec.type == 'double' and isinstance(spec.default, float) and math.isnan(
                    spec.default):
                continue
            assert value == (list(spec.default) if isinstance(spec.default, tuple)
                             else spec.default), name


def test_type_check_and_dict_conversion() -> None:
    specs = {s.name: s for s in law_specs()}
    with pytest.raises(ValueError, match='k_p: .* is of type string; expected double_array'):
        check_types(specs, [Parameter('k_p', value='x')])
    assert parameters_to_dict([Parameter('k_p', value=[1.0, 2.0]),
                               Parameter('law', value='tdc')]) == {'k_p': [1.0, 2.0],
                                                                   'law': 'tdc'}
