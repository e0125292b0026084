"""ROS 2 params files as the one configuration format, and the files the user names read
and written with one error line."""

from __future__ import annotations

import os

import pytest
import yaml

from tdc_control.params import ConfigError
from tdc_control.params_files import (
    dump_params_yaml,
    flatten,
    load_params_file,
    parse_override,
    read_text_file,
    write_text_file,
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


@pytest.mark.parametrize('make, message', [
    (lambda path: path.mkdir(), 'params file is a directory, expected a file'),
    (lambda path: os.mkfifo(path), 'params file is not a regular file'),
    (lambda path: path.write_text(' \n'), 'params file is empty'),
    (lambda path: path.write_bytes(b'law: \xff\xfe'), 'params file is not UTF-8 text'),
])
def test_a_file_that_is_no_text_file_is_one_error_naming_it(tmp_path, make, message):
    path = tmp_path / 'odd'
    make(path)
    with pytest.raises(ConfigError) as error:
        read_text_file(path, 'params file')
    assert str(error.value).startswith(f'{path}: {message}'), error.value


def test_writing_refuses_a_directory_and_a_fifo_and_replaces_a_file(tmp_path):
    (tmp_path / 'dir').mkdir()
    os.mkfifo(tmp_path / 'fifo')
    for name, message in (('dir', 'is a directory'), ('fifo', 'is not a regular file')):
        with pytest.raises(ConfigError, match=f'{name}: layout {message}'):
            write_text_file(tmp_path / name, 'x', 'layout')
    write_text_file(tmp_path / 'file', 'first', 'layout')
    write_text_file(tmp_path / 'file', 'second', 'layout')
    assert read_text_file(tmp_path / 'file', 'layout') == 'second'
