"""Parameter errors on the nodes (DDS): on a live controller
through the standard parameter services, at start-up (one line, exit 2).

The one DDS test of the descriptor rule: DescribeParameters on a live node
returns the spec's descriptor, and SetParameters accepts a sample of values just inside and
refuses them just outside each stated bound.
"""

from __future__ import annotations

import math
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import rclpy
from rcl_interfaces.srv import DescribeParameters
from support.ros import CONFIG, Client, Processes, module_ros_env  # noqa: F401

from tdc_control.loop.validation import controller_specs
from tdc_control.ros.params import descriptor

pytestmark = pytest.mark.ros

PYTHON = sys.executable


def start_up(env: dict[str, str], module: str, *ros_args: str) -> tuple[int, list[str]]:
    proc = subprocess.run([PYTHON, '-m', module, '--ros-args', *ros_args], env=env,
                          capture_output=True, text=True, timeout=60)
    return proc.returncode, proc.stderr.strip().splitlines()


@pytest.fixture
def bad_files(tmp_path: Path) -> dict[str, Path]:
    typo = tmp_path / 'typo.yaml'
    typo.write_text((CONFIG / 'tdcim.yaml').read_text().replace('m_bar:', 'm_barr:')
                    .replace('/**:', 'tdc_controller:'))  # own section: refused
    broken = tmp_path / 'broken.yaml'
    broken.write_text('/**:\n  ros__parameters:\n    m_bar: [1, \n')
    return {'typo': typo, 'broken': broken, 'missing': tmp_path / 'missing.yaml'}


STARTUP = [
    # (item, module, arguments, text the one line must contain)
    (11, 'tdc_control.ros.controller_node', ['-p', 'm_barr:=[0.4]'], "'m_barr'"),
    (11, 'tdc_control.ros.controller_node', ['--params-file', '{typo}'], "'m_barr'"),
    (11, 'tdc_plant_sim.plant_node', ['-p', 'masss:=2.0'], "'masss'"),
    (13, 'tdc_control.ros.controller_node', ['-p', 'sample_period:=-1.0'], 'sample_period: -1.0'),
    (13, 'tdc_control.ros.controller_node', ['-p', 'state_timeout:=0.0'], 'state_timeout: 0.0'),
    (13, 'tdc_plant_sim.plant_node', ['-p', 'command_timeout:=0.0'], 'command_timeout: 0.0'),
    (13, 'tdc_control.ros.controller_node', ['--params-file', '{missing}'], 'missing.yaml'),
    (13, 'tdc_control.ros.controller_node', ['--params-file', '{broken}'], 'broken.yaml'),
    (12, 'tdc_control.ros.controller_node', ['-p', 'm_bar:=true'], 'm_bar: True is not a list'),
]


def test_items_11_12_13_start_up_errors_are_one_line_exit_2(ros_env: dict[str, str],
                                                            bad_files: dict[str, Path]) -> None:
    """Unknown names, bad values, missing or malformed params files."""
    procs = []
    for item, module, args, expected in STARTUP:
        argv = [a.format(**bad_files) for a in args]
        procs.append((item, expected, argv, subprocess.Popen(
            [PYTHON, '-m', module, '--ros-args', *argv], env=ros_env,
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)))
    for item, expected, argv, proc in procs:
        try:
            _, err = proc.communicate(timeout=90)
        except subprocess.TimeoutExpired:
            # (seen once in a full run, never alone: say where it stood)
            proc.kill()
            _, err = proc.communicate()
            pytest.fail(f'{item}: {argv} did not exit within 90 s; stderr so far: {err!r}')
        finally:
            proc.kill()
        lines = err.strip().splitlines()
        assert proc.returncode == 2, (item, argv, err)
        assert len(lines) == 1 and 'error: ' in lines[0] and expected in lines[0], (
            item, argv, err)


def test_integer_in_a_params_file_is_still_a_double(ros_env: dict[str, str],
                                                          tmp_path: Path) -> None:
    """rcl reads ``1`` as an integer; a double parameter keeps accepting it as 1.0 (the
    node starts: it is killed after its start-up log line)."""
    path = tmp_path / 'ints.yaml'
    path.write_text('/**:\n  ros__parameters:\n    k_d: [35]\n    state_timeout: 2\n')
    proc = subprocess.Popen([PYTHON, '-m', 'tdc_control.ros.controller_node', '--ros-args',
                             '--params-file', str(path)], env=ros_env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert 'law tdcim' in line, line
    finally:
        proc.kill()
        proc.wait(10)


@pytest.fixture(scope='module')
def controller(module_ros_env: dict[str, str], tmp_path_factory: Any  # noqa: F811
               ) -> Iterator[Client]:
    procs = Processes(module_ros_env, tmp_path_factory.mktemp('logs'))
    client = None
    try:
        procs.start('controller', 'tdc_controller', [CONFIG / 'tdcim.yaml'])
        client = Client(module_ros_env, record=())
        yield client
    finally:
        if client is not None:
            client.close()
        procs.kill_all()


def describe(client: Client, names: list[str]) -> list[Any]:
    service = client.node.create_client(DescribeParameters,
                                        '/tdc_controller/describe_parameters')
    return list(client.call(service, DescribeParameters.Request(names=names), 30.0)
                .descriptors)


SAMPLE = ['m_bar', 'effort_limit', 'ipid.t_i', 'lqr.r', 'omega_c', 'zeta_r', 'state_timeout',
          'reference.frequency']


def test_describe_and_set_agree_on_a_live_node(controller: Client) -> None:
    """DescribeParameters gives the spec's descriptor (law lists its
    choices); SetParameters accepts just inside and refuses just outside each bound."""
    specs = {spec.name: spec for spec in controller_specs()}
    described = describe(controller, SAMPLE + ['law'])
    for name, desc in zip(SAMPLE + ['law'], described):
        expected = descriptor(specs[name])
        assert desc.additional_constraints == expected.additional_constraints, name
        assert list(desc.floating_point_range) == list(expected.floating_point_range), name
    assert described[-1].additional_constraints.startswith('one of: tdcim, ipid')
    for name in SAMPLE:
        spec = specs[name]
        bound = spec.min_value
        assert bound is not None
        inside = bound if spec.gt is None else math.nextafter(bound, math.inf)
        inside = max(inside, 1e-3) if name == 'state_timeout' else inside
        outside = math.nextafter(bound, -math.inf) if spec.gt is None else bound
        wrap = (lambda v: [v]) if spec.type.endswith('_array') else (lambda v: v)
        if name.startswith('ipid.'):
            base = {'ipid.k': [1.0e7], 'ipid.t_d': [0.05], 'ipid.t_i': [0.2]}
            assert all(r.successful for r in controller.set_parameters(base))
        refused = controller.set_parameters({name: wrap(outside)})[0]
        assert not refused.successful and refused.reason.startswith(f'{name}: '), (
            name, refused.reason)
        accepted = controller.set_parameters({name: wrap(inside)})[0]
        assert accepted.successful, (name, inside, accepted.reason)
        assert controller.set_parameters({name: spec.default})[0].successful


@pytest.mark.parametrize('name,value', [
    ('b_hat', [math.nan]), ('lqr.r', [-1.0]), ('lqr.q', [1.0, 2.0]), ('omega_c', [-5.0]),
    ('filter_placement', 'bogus'), ('ipid.t_d', [math.nan])])
def test_inactive_law_parameters_refused_while_tdcim_runs(controller: Client, name: str,
                                                               value: Any) -> None:
    result = controller.set_parameters({name: value})[0]
    assert not result.successful and result.reason.startswith(f'{name}: '), result.reason


def test_sample_period_is_read_only_at_run_time(controller: Client) -> None:
    result = controller.set_parameters({'sample_period': 1e-6})[0]
    assert not result.successful and 'sample_period' in result.reason
    assert 'read-only' in result.reason


@pytest.mark.parametrize('name,value,text', [
    ('m_bar', 'fast', "m_bar: 'fast' is of type string; expected double_array"),
    ('k_d', 20.0, 'k_d: 20.0 is of type double; expected double_array'),
    ('m_barr', [0.4], "unknown parameter 'm_barr' (did you mean 'm_bar'?)"),
    ('', 1.0, "unknown parameter ''"),
])
def test_reasons_name_the_field(controller: Client, name: str, value: Any,
                                       text: str) -> None:
    result = controller.set_parameters({name: value})[0]
    assert not result.successful and text in result.reason, result.reason


def test_empty_name_is_not_created(controller: Client) -> None:
    controller.set_parameters({'': 1.0})
    from rcl_interfaces.srv import ListParameters
    service = controller.node.create_client(ListParameters, '/tdc_controller/list_parameters')
    names = list(controller.call(service, ListParameters.Request(), 30.0).result.names)
    assert 'm_bar' in names and '' not in names
    assert rclpy.ok(context=controller.context)


def test_plant_reasons_name_the_field(ros_env: dict[str, str], tmp_path: Path) -> None:
    """The plant node answers SetParameters the same way (one mixin for both nodes)."""
    procs = Processes(ros_env, tmp_path)
    client = None
    try:
        procs.start('plant', 'tdc_plant_sim', [CONFIG / 'arm_1dof.yaml'])
        client = Client(ros_env, name='plant_client', controller='/tdc_plant_sim', record=())
        cases = [({'masss': 2.0}, "unknown parameter 'masss' (did you mean 'mass'?)"),
                 ({'mass': 'heavy'}, "mass: 'heavy' is of type string; expected double"),
                 ({'mass': -1.0}, 'mass: -1.0 must be > 0'),
                 ({'sample_period': 0.002}, 'read-only')]
        for change, text in cases:
            result = client.set_parameters(change, timeout=30.0)[0]
            assert not result.successful and text in result.reason, (change, result.reason)
        assert client.set_parameters({'mass': 2.0})[0].successful
    finally:
        if client is not None:
            client.close()
        procs.kill_all()
