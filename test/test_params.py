"""ROS 2 params files as the one configuration format."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from tdc_control.params import (
    ConfigError,
    ParamSpec,
    dump_params_yaml,
    flatten,
    load_params_file,
    parse_override,
    positive_int,
)
from tdc_control.sim.configs import load_configs


def test_nested_maps_flatten_to_dotted_names(tmp_path):
    path = tmp_path / 'c.yaml'
    path.write_text('/**:\n  ros__parameters:\n    law: ipid\n    ipid:\n      k: [1.0e7]\n'
                    'tdc_controller:\n  ros__parameters:\n    law: tdcim\n')
    assert load_params_file(path) == {'law': 'ipid', 'ipid.k': [1e7]}
    # the node's own section wins over /**, as with --params-file
    assert load_params_file(path, 'tdc_controller') == {'law': 'tdcim', 'ipid.k': [1e7]}


def test_dump_is_the_inverse_of_load(tmp_path):
    params = {'law': 'ipid', 'ipid.k': [1e7], 'ipid.t_d': [0.05], 'reference.generator': 'eq33'}
    path = tmp_path / 'p.yaml'
    path.write_text(dump_params_yaml(params))
    assert load_params_file(path) == params
    assert flatten(yaml.safe_load(path.read_text())['/**']['ros__parameters']) == params


@pytest.mark.parametrize('text,message', [
    ('law: [unclosed', 'not valid YAML'),
    ('- a list', 'expected a map of node names'),
    ('other_node:\n  ros__parameters: {a: 1}', 'no section /** with ros__parameters'),
    ('/**:\n  params: {a: 1}', "section '/**' has no ros__parameters map"),
])
def test_bad_files_say_what_is_wrong(tmp_path, text, message):
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match='bad.yaml: ' + message.replace('*', r'\*')
                       .replace('[', r'\[')):
        load_params_file(path)


def test_missing_file(tmp_path):
    with pytest.raises(ConfigError, match='cannot read params file'):
        load_params_file(tmp_path / 'nope.yaml')


def test_overrides_parse_yaml_values_and_go_to_the_right_file():
    assert parse_override('k_d=[35.0]') == ('k_d', [35.0])
    assert parse_override('law=ipid') == ('law', 'ipid')
    with pytest.raises(ConfigError, match='expected NAME=VALUE'):
        parse_override('k_d')
    controller, plant = load_configs('config/tdcim.yaml', 'config/arm_1dof.yaml',
                                     ['law=ipid', 'coulomb_friction=2.0', 'sample_period=0.002',
                                      'ipid.k=[1.0]', 'ipid.t_d=[0.05]', 'ipid.t_i=[0.2]'])
    assert controller['law'] == 'ipid' and controller['ipid.k'] == [1.0]
    assert plant['coulomb_friction'] == 2.0 and 'coulomb_friction' not in controller
    assert controller['sample_period'] == plant['sample_period'] == 0.002
    with pytest.raises(ValueError, match='--set k_z: no such parameter'):
        load_configs('config/tdcim.yaml', 'config/arm_1dof.yaml', ['k_z=1'])


@pytest.mark.parametrize('value', [0.5, 2, np.float64(0.5), np.float32(0.5), np.int64(2),
                                   np.uint8(2)])
def test_python_and_numpy_numbers_are_doubles_to_a_spec(value) -> None:
    assert ParamSpec('x', 1.0, 'double', 'x.').check(value) == float(value)


@pytest.mark.parametrize('value', [True, np.bool_(True), '0.5', 1 + 0j, None])
def test_bools_strings_and_complex_numbers_are_not_doubles(value) -> None:
    with pytest.raises(ConfigError, match='is not a number'):
        ParamSpec('x', 1.0, 'double', 'x.').check(value)


def test_an_integer_spec_takes_python_and_numpy_integers_only() -> None:
    spec = ParamSpec('n', 1, 'integer', 'n.')
    assert spec.check(np.int64(3)) == 3 and spec.check(3) == 3
    for value in (np.float64(3.0), 3.0, True):
        with pytest.raises(ConfigError, match='is not (an integer|a number)'):
            spec.check(value)
    assert positive_int('n', np.int32(4)) == 4
    for value in (True, 4.0, 0):
        with pytest.raises(ConfigError, match='must be an integer >= 1'):
            positive_int('n', value)
