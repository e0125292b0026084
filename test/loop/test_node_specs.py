"""One rule per parameter: what the ParameterDescriptor shows is
exactly what the code accepts.

Generated over every spec of the controller (laws, reference, node), the plants and the plant
node: each bound the descriptor states, just inside and just outside it (and NaN, ±inf), is
tried on the code path that uses the value — the whole controller set through
``validate_params`` and the node's ``build_config``, a plant through ``build_plant`` — and
acceptance must match the descriptor's range and ``additional_constraints``.
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Callable, Iterator
from typing import Any

import pytest

from tdc_control.loop.config import build_config
from tdc_control.loop.node_specs import CONTROLLER_NODE_SPECS
from tdc_control.loop.validation import controller_specs, validate_params
from tdc_control.params import ConfigError, ParamSpec
from tdc_control.ros.params import descriptor
from tdc_plant_sim import PLANTS, build_plant, plant_specs
from tdc_plant_sim.node_specs import PLANT_NODE_SPECS

_BOUND = re.compile(r'(>=|<=|>|<) (-?[0-9.e+-]+|inf)')


def descriptor_accepts(spec: ParamSpec, number: float) -> bool:
    """Whether ``describe`` says ``number`` is accepted (for a number, or each value)."""
    desc = descriptor(spec)
    for ranges in (desc.floating_point_range, desc.integer_range):
        for r in ranges:
            if not r.from_value <= number <= r.to_value:
                return False
    text = desc.additional_constraints
    if math.isnan(number):
        return False
    if math.isinf(number) and 'finite' in text:
        return False
    for op, bound_text in _BOUND.findall(text.split('(the range')[0]):
        bound = float(bound_text)
        if not {'>': number > bound, '>=': number >= bound, '<': number < bound,
                '<=': number <= bound}[op]:
            return False
    return True


def probes(spec: ParamSpec) -> Iterator[float]:
    """Each stated bound, just inside and outside it, and the non-finite values."""
    desc = descriptor(spec)
    bounds = [float(b) for _, b in _BOUND.findall(desc.additional_constraints)]
    for r in desc.floating_point_range:
        bounds += [r.from_value, r.to_value]
    for b in bounds:
        if math.isinf(b) or abs(b) == sys.float_info.max:
            continue        # ±float max: how the range encodes "no bound", not a bound
        if spec.type.startswith('integer'):
            yield from (b - 1, b, b + 1)
        else:
            yield from (b, math.nextafter(b, -math.inf), math.nextafter(b, math.inf),
                        b - 1e-3 * max(1.0, abs(b)), b + 1e-3 * max(1.0, abs(b)))
    if spec.type.startswith('double'):
        yield from (math.nan, math.inf, -math.inf)


def _with(spec: ParamSpec, number: float) -> Any:
    """The spec's default with ``number`` in place (the last element of an array)."""
    value: Any = int(number) if spec.type.startswith('integer') else float(number)
    if spec.type.endswith('_array'):
        default = list(spec.default) or [1.0]
        return default[:-1] + [value]
    return value


# The law that reads each controller parameter, with values its cross-field rules need.
_IPID = {'ipid.k': [1.0e7], 'ipid.t_d': [0.05], 'ipid.t_i': [0.2]}


def _controller_setting(name: str) -> dict[str, Any]:
    if name.startswith('ipid.'):
        return {'law': 'ipid', **_IPID}
    if name.startswith('lqr.'):
        return {'law': 'lqr_integral'}
    if name in ('b_hat', 'omega_r', 'zeta_r', 'omega_c', 'filter_placement') or (
            name.startswith('state_feedback.')):
        return {'law': 'filtered_tdc'}
    return {'law': 'tdcim'}


def _controller_accepts(spec: ParamSpec, value: Any) -> bool:
    params = {**_controller_setting(spec.name), spec.name: value}
    try:
        checked = validate_params(params, 1)
        build_config(checked, 1)
    except ConfigError:
        return False
    return True


def _plant_accepts(model: str, spec: ParamSpec, value: Any) -> bool:
    params: dict[str, Any] = {'model': model}
    if model == 'mujoco':
        # the node always passes its sample_period (mujoco.substeps divides it)
        params.update({'mujoco.model': 'models/arm6.xml', 'sample_period': 0.001})
    params[spec.name] = value
    try:
        if spec.name in {s.name for s in PLANT_NODE_SPECS}:
            spec.check(value)
        else:
            build_plant(params)
    except ConfigError:
        return False
    return True


def _cases() -> Iterator[tuple[str, ParamSpec, Callable[[Any], bool]]]:
    for spec in controller_specs():
        yield 'controller', spec, lambda v, s=spec: _controller_accepts(s, v)
    for model in PLANTS:
        if model == 'mujoco':
            pytest.importorskip('mujoco')
        for spec in plant_specs(model) + PLANT_NODE_SPECS:
            yield model, spec, lambda v, s=spec, m=model: _plant_accepts(m, s, v)


_NUMERIC = ('double', 'integer', 'double_array', 'integer_array')
# envelope.position_limits, trajectory_position_limits: their one rule beyond each value's is
# an order within each pair (low < high), which no per-value range expresses;
# test_position_limits_are_ordered_pairs holds them to what their descriptions say.
RANGE_PAIRS = ('envelope.position_limits', 'trajectory_position_limits')
CASES = [(f'{where}:{spec.name}', spec, accepts) for where, spec, accepts in _cases()
         if spec.type in _NUMERIC and spec.name not in ('initial_position', 'joints',
                                                         *RANGE_PAIRS)]


@pytest.mark.parametrize('name', RANGE_PAIRS)
def test_position_limits_are_ordered_pairs(name: str) -> None:
    spec = next(s for s in controller_specs() if s.name == name)
    assert '[low, high]' in spec.description
    assert _controller_accepts(spec, [-1.0, 1.0]) and _controller_accepts(spec, [-1e9, 1e9])
    assert _controller_accepts(spec, [float('-inf'), float('inf')])
    for bad in ([1.0, -1.0], [0.5, 0.5], [float('-inf'), float('-inf')], [0.0, 1.0, 2.0],
                [float('nan'), 1.0]):
        assert not _controller_accepts(spec, bad), bad


@pytest.mark.parametrize('case', CASES, ids=[c[0] for c in CASES])
def test_descriptor_matches_acceptance(case: tuple[str, ParamSpec, Any]) -> None:
    """Every bound, just inside and outside, accepted exactly
    when the descriptor says so."""
    _, spec, accepts = case
    tried = 0
    for number in probes(spec):
        value = _with(spec, number)
        expected = descriptor_accepts(spec, number)
        assert accepts(value) == expected, (spec.name, value, descriptor(spec))
        tried += 1
    if spec.min_value is not None or spec.max_value is not None or spec.type.startswith(
            'double'):
        assert tried > 0


def test_generated_cases_cover_the_reported_open_bounds() -> None:
    """The specs that once advertised [0, inf] where the code needs > 0 are here, with
    an open bound the descriptor states."""
    names = {case[0].split(':', 1)[1] for case in CASES}
    for name in ('m_bar', 'ipid.k', 'ipid.t_i', 'effort_limit', 'lqr.r', 'lqr.b'):
        assert name in names
        spec = next(s for s in controller_specs() if s.name == name)
        text = descriptor(spec).additional_constraints
        if name in ('lqr.r', 'lqr.b', 'ipid.t_i'):   # a divisor or the Riccati solve: a floor
            assert spec.ge is not None and spec.ge > 0 and f'>= {spec.ge:g}' in text
        else:
            assert spec.gt == 0.0 and '> 0' in text


def test_law_lists_its_choices() -> None:
    """`law` lists its choices in the descriptor."""
    law = next(s for s in controller_specs() if s.name == 'law')
    assert descriptor(law).additional_constraints == (
        'one of: tdcim, ipid, tdc, filtered_tdc, lqr_integral')


def test_open_bound_is_said_in_the_descriptor() -> None:
    spec = ParamSpec('x', 1.0, 'double', 'X (s).', gt=0.0)
    desc = descriptor(spec)
    assert desc.floating_point_range[0].from_value == 0.0
    assert 'a number > 0 and finite' in desc.additional_constraints
    assert 'closed hull' in desc.additional_constraints


def test_every_node_spec_is_generated() -> None:
    names = {case[0].split(':', 1)[1] for case in CASES}
    for spec in CONTROLLER_NODE_SPECS:
        if spec.type in _NUMERIC and spec.name not in RANGE_PAIRS:          # (their own test)
            assert spec.name in names


def test_node_spec_choices_are_what_the_code_dispatches_on() -> None:
    """The ROS-free node specs state the choices; the code that acts on them agrees."""
    from tdc_control import interface
    from tdc_control.loop.config import loop_specs
    from tdc_plant_sim.drivers import DRIVERS
    from tdc_plant_sim.node_specs import PLANT_MODES
    assert set(PLANT_MODES) == set(DRIVERS)
    command_types = {s.choices for s in CONTROLLER_NODE_SPECS + PLANT_NODE_SPECS
                     if s.name == 'command_type'}
    assert command_types == {interface.COMMAND_TYPES}
    names = [s.name for s in controller_specs()]
    assert len(names) == len(set(names))
    assert set(names) >= {s.name for s in loop_specs()}
