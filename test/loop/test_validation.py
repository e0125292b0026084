"""Whole-set validation of the controller parameters (types, one-line errors),
ROS-free part: the pure validation and the ``tdc`` command line (in-process).

The node side (start-up exit 2, SetParameters reasons) is in
test/ros/test_node_parameter_errors.py.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

from tdc_control.cli import main
from tdc_control.loop.validation import validate_params
from tdc_control.params import MAX_PERIODS, ConfigError, ParamSpec
from tdc_control.params_files import parse_override
from tdc_control.sim.configs import load_configs, load_controller, load_plant

CONTROLLER = 'config/tdcim.yaml'
PLANT = 'config/arm_1dof.yaml'


def tdc(capsys: Any, *args: str) -> tuple[int, str]:
    """Run ``tdc`` in-process: (exit code, stderr)."""
    try:
        code = main(list(args))
    except SystemExit as exc:          # argparse
        code = int(exc.code or 0)
    return code, capsys.readouterr().err


def one_line_error(capsys: Any, *args: str) -> str:
    code, err = tdc(capsys, *args)
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


INACTIVE_LAW_CHANGES = [({'b_hat': [math.nan]}, 'b_hat'), ({'lqr.r': [-1.0]}, 'lqr.r'),
         ({'lqr.q': [1.0, 2.0]}, 'lqr.q'), ({'omega_c': [-5.0]}, 'omega_c'),
         ({'filter_placement': 'bogus'}, 'filter_placement'),
         ({'ipid.t_d': [math.nan]}, 'ipid.t_d'), ({'lqr.b': [0.0]}, 'lqr.b'),
         ({'ipid.t_i': [-1.0]}, 'ipid.t_i'), ({'reference.frequency': [-1.0]},
                                              'reference.frequency')]


@pytest.mark.parametrize('change,field', INACTIVE_LAW_CHANGES)
def test_parameters_of_laws_not_in_use_are_checked(change: dict[str, Any],
                                                         field: str) -> None:
    """Refused while tdcim runs, naming the field, on one line."""
    with pytest.raises(ConfigError) as info:
        validate_params({'law': 'tdcim', **change}, 1)
    message = str(info.value)
    assert message.startswith(f'{field}: ') and '\n' not in message


def test_a_valid_set_for_every_law_passes_and_a_later_switch_works() -> None:
    base = validate_params({'law': 'tdcim'}, 2)
    for law in ('ipid', 'tdc', 'filtered_tdc', 'lqr_integral'):
        assert validate_params({**base, 'law': law}, 2)['law'] == law


def test_cross_field_rules_of_a_law_are_checked_when_it_is_chosen() -> None:
    """iPID's three gains can be set one at a time while tdcim runs; the switch to ipid
    with an incomplete triple is refused, naming the fields."""
    partial = validate_params({'law': 'tdcim', 'ipid.k': [1.0e7]}, 1)
    with pytest.raises(ConfigError, match='ipid.k, ipid.t_d, ipid.t_i: give all three'):
        validate_params({**partial, 'law': 'ipid'}, 1)


def test_tdc_sim_set_nan_b_hat_exits_2(capsys: Any) -> None:
    line = one_line_error(capsys, 'sim', '--controller', CONTROLLER, '--plant', PLANT,
                          '--set', 'b_hat=[.nan]')
    assert line.startswith('tdc sim: error: b_hat: [nan] must be finite')


def test_unknown_names_in_files_and_set_are_refused(tmp_path: Path,
                                                           capsys: Any) -> None:
    typo = tmp_path / 'typo.yaml'
    # in the node's own section: a typo there is refused (under /** it is a warning)
    typo.write_text(Path(CONTROLLER).read_text().replace('m_bar:', 'm_barr:')
                    .replace('/**:', 'tdc_controller:'))
    with pytest.raises(ConfigError, match=r"unknown parameter 'm_barr' \(did you mean 'm_bar'"):
        load_configs(str(typo), PLANT)
    with pytest.raises(ConfigError, match="unknown parameter 'm_barr'"):
        load_controller(str(typo))
    plant_typo = tmp_path / 'plant.yaml'
    plant_typo.write_text(Path(PLANT).read_text().replace('mass:', 'masss:')
                          .replace('/**:', 'tdc_plant_sim:'))
    with pytest.raises(ConfigError, match="unknown parameter 'masss'"):
        load_plant(str(plant_typo))
    line = one_line_error(capsys, 'sim', '--controller', str(typo), '--plant', PLANT)
    assert 'm_barr' in line
    line = one_line_error(capsys, 'rerun', 'bags/tdcim', '--params-file', str(typo))
    assert line.startswith('tdc rerun: error: ') and 'm_barr' in line
    line = one_line_error(capsys, 'rerun', 'bags/tdcim', '--params-file', CONTROLLER,
                          '--set', 'm_barr=[1.0]')
    assert 'm_barr' in line
    line = one_line_error(capsys, 'tune', '--plant', str(plant_typo))
    assert 'masss' in line
    line = one_line_error(capsys, 'analyze', '--controller', CONTROLLER, '--plant', PLANT,
                          '--set', 'm_barr=1', '--law', 'tdcim')
    assert '--set m_barr: no such parameter' in line and "did you mean 'm_bar'" in line


def test_a_parameter_named_empty_is_refused(capsys: Any) -> None:
    with pytest.raises(ConfigError, match='expected NAME=VALUE'):
        parse_override('=1')
    with pytest.raises(ConfigError, match="unknown parameter ''"):
        validate_params({'': 1.0}, 1)


@pytest.mark.parametrize('override,message', [
    ('m_bar=true', 'm_bar: True is not a list'),
    ('m_bar=[[1]]', 'm_bar: [[1]] is not a number'),
    ('m_bar=[true]', 'm_bar: [True] is not a number'),
    ('law=3', 'law: 3 is not a string'),
    ('use_measured_effort=1', 'use_measured_effort: 1 is not a bool'),
])
def test_types_are_not_coerced(override: str, message: str, capsys: Any) -> None:
    line = one_line_error(capsys, 'sim', '--controller', CONTROLLER, '--plant', PLANT,
                          '--set', override)
    assert f'tdc sim: error: {message}' in line


def test_integers_for_doubles_stay_accepted(tmp_path: Path) -> None:
    """As rcl reads a params file: ``1`` for a double is 1.0, ``[35]`` for an array [35.0]."""
    path = tmp_path / 'ints.yaml'
    path.write_text('/**:\n  ros__parameters:\n    law: tdcim\n    k_d: [35]\n'
                    '    reference:\n      start_time: 1\n')
    params = load_controller(str(path))
    assert params['k_d'] == [35.0] and isinstance(params['k_d'][0], float)
    assert params['reference.start_time'] == 1.0
    assert isinstance(params['reference.start_time'], float)


def test_spec_check_rules() -> None:
    spec = ParamSpec('g', [1.0], 'double_array', 'G.', gt=0.0, per_joint=1)
    assert spec.check([2, 3.5], 2) == [2.0, 3.5]
    for bad, what in (([0.0], 'must be > 0'), ([1.0, 2.0, 3.0], 'has 3 values'),
                      ([math.inf], 'must be finite'), ('x', 'is not a list'),
                      ([False], 'is not a number')):
        with pytest.raises(ConfigError, match=what):
            spec.check(bad, 2)


@pytest.mark.parametrize('args,message', [
    (['--set', 'sample_period=[0.001]'], 'sample_period: [0.001] is not a number'),
    (['--set', 'joints=5'], 'joints: 5 is not a list'),
    (['--set', 'sample_period=1e9'], 'sample_period: 1000000000.0 must be >= 1e-06 and <= 1'),
    (['--duration', '1e-9'], 'duration: 1e-09 s is less than one sample period'),
    (['--duration', '1e12'], f'expected at most {MAX_PERIODS:.0e} periods'),
    (['--duration', 'nan'], 'duration: nan must be finite'),
])
def test_tdc_sim_bad_values_are_one_line(args: list[str], message: str,
                                                capsys: Any) -> None:
    line = one_line_error(capsys, 'sim', '--controller', CONTROLLER, '--plant', PLANT, *args)
    assert line.startswith('tdc sim: error: ') and message in line


def test_tdc_demo_negative_duration_is_refused_before_anything_starts(
        capsys: Any, tmp_path: Path) -> None:
    bag = tmp_path / 'never'
    line = one_line_error(capsys, 'demo', '--duration', '-1', '--bag', str(bag))
    assert line == ('tdc demo: error: --duration: -1.0 s is less than one sample period '
                    '(0.001 s); expected at least one period')
    assert not bag.exists() and not bag.parent.joinpath('never').exists()


def test_yaml_syntax_errors_are_one_line(tmp_path: Path, capsys: Any) -> None:
    bad = tmp_path / 'bad.yaml'
    bad.write_text('/**:\n  ros__parameters:\n    m_bar: [1, \n')
    line = one_line_error(capsys, 'sim', '--controller', str(bad), '--plant', PLANT)
    assert line.startswith(f'tdc sim: error: {bad}: not valid YAML (') and 'line 4' in line
    line = one_line_error(capsys, 'sim', '--controller', CONTROLLER, '--plant', PLANT,
                          '--set', 'm_bar=[1,')
    assert line.startswith("tdc sim: error: --set 'm_bar=[1,': value is not valid YAML")


@pytest.mark.parametrize('args', [
    ['sim', '--controller', CONTROLLER],                     # --plant missing
    ['sim', '--controller', CONTROLLER, '--plant', PLANT, '--duration', 'fast'],
    ['no_such_command'],
    ['sim', '--bogus'],
])
def test_argparse_errors_are_one_line(args: list[str], capsys: Any) -> None:
    line = one_line_error(capsys, *args)
    assert line.startswith('tdc') and 'error:' in line


def test_a_string_for_a_number_names_the_field(capsys: Any) -> None:
    for override, field in (('sample_period=fast', 'sample_period'), ('mass=fast', 'mass'),
                            ('k_d=[fast]', 'k_d')):
        line = one_line_error(capsys, 'sim', '--controller', CONTROLLER, '--plant', PLANT,
                              '--set', override)
        assert f'error: {field}: ' in line and 'could not convert' not in line


def test_a_plant_value_that_overflows_the_model_is_one_line(capsys: Any) -> None:
    """A finite value the rule accepts but the model cannot take (r = 1e308: m·r² = inf):
    one line naming it, not an OverflowError traceback."""
    line = one_line_error(capsys, 'sim', '--controller', 'config/filtered_tdc.yaml',
                          '--plant', 'config/azimuth_stage.yaml', '--set', 'arm_radius=1e308')
    assert line.startswith('tdc sim: error: arm_radius: 1e+308: the azimuth_stage model '
                           'overflows double precision')
