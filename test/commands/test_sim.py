"""The in-process closed loop and the `tdc sim` / `tdc gains` commands."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from tdc_control.laws import Tdcim
from tdc_control.params_files import load_params_file
from tdc_control.reference.generators import Reference
from tdc_control.sim.simulate import run_closed_loop, simulate
from tdc_plant_sim.arm_1dof import Arm1Dof

TDC = [sys.executable, '-m', 'tdc_control.cli']


def tdc(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(TDC + list(args), capture_output=True, text=True, timeout=120)


def test_a_run_starts_held_at_rest_and_stays_there_on_hold():
    law = Tdcim(1, 0.001, 0.5, 20.0, 100.0)
    result = run_closed_loop(law, Arm1Dof(), Reference('hold', 1, offset=0.4), 1.0)
    assert np.all(result.position == 0.4)
    assert result.effort == pytest.approx(9.80665 * math.cos(0.4), abs=1e-12)
    assert result.time_s[1] == pytest.approx(0.001) and len(result.time_s) == 1000


def test_runs_are_deterministic():
    controller = load_params_file('config/tdcim.yaml')
    plant = load_params_file('config/arm_1dof.yaml')
    a, b = simulate(controller, plant, 1.0), simulate(controller, plant, 1.0)
    assert np.array_equal(a.effort, b.effort) and np.array_equal(a.position, b.position)


def test_joint_and_period_mismatches_are_errors():
    controller = load_params_file('config/tdcim.yaml')
    plant = load_params_file('config/arm_1dof.yaml')
    with pytest.raises(ValueError, match=r"joints: controller config names \['shoulder'\]"):
        simulate(dict(controller, joints=['shoulder']), plant, 1.0)
    with pytest.raises(ValueError, match='sample_period: controller 0.002 s, plant 0.001 s'):
        simulate(dict(controller, sample_period=0.002), plant, 1.0)


def test_tdc_sim_json_reports_the_paper_run():
    out = tdc('sim', '--controller', 'config/tdcim.yaml', '--plant', 'config/arm_1dof.yaml',
              '--json')
    assert out.returncode == 0, out.stderr
    summary = json.loads(out.stdout)
    assert summary['law'] == 'tdcim' and summary['sample_period'] == 0.001
    assert summary['duration'] == pytest.approx(10.0)
    assert 0 < summary['max_error_rad'][0] < 1e-3
    assert 0 < summary['rms_error_rad'][0] < summary['max_error_rad'][0]
    assert 9 < summary['max_abs_effort'][0] < 30


def test_tdc_sim_set_overrides_and_text_output():
    ipid = tdc('sim', '--controller', 'config/tdcim.yaml', '--plant', 'config/arm_1dof.yaml',
               '--set', 'law=ipid', '--duration', '2', '--json')
    tdcim = tdc('sim', '--controller', 'config/tdcim.yaml', '--plant', 'config/arm_1dof.yaml',
                '--duration', '2', '--json')
    a, b = json.loads(ipid.stdout), json.loads(tdcim.stdout)
    assert a['law'] == 'ipid' and a['max_error_rad'] == pytest.approx(b['max_error_rad'])
    stiffer = json.loads(tdc('sim', '--controller', 'config/tdcim.yaml', '--plant',
                             'config/arm_1dof.yaml', '--set', 'k_d=[35.0]', '--set',
                             'k_p=[300.0]', '--duration', '2', '--json').stdout)
    assert stiffer['max_abs_effort'][0] != pytest.approx(b['max_abs_effort'][0], rel=1e-3)
    too_heavy = json.loads(tdc('sim', '--controller', 'config/tdcim.yaml', '--plant',
                               'config/arm_1dof.yaml', '--set', 'm_bar=[0.8]', '--set',
                               'effort_limit=[.inf]', '--duration', '2', '--json').stdout)
    assert too_heavy['diverged'] and not b['diverged']
    text = tdc('sim', '--controller', 'config/tdc.yaml', '--plant', 'config/arm_1dof.yaml',
               '--duration', '0.5')
    assert text.returncode == 0 and 'RMS tracking error' in text.stdout


@pytest.mark.parametrize('args,message', [
    (['--set', 'm_bar=[-1]'], 'tdc sim: error: m_bar: [-1] must be > 0'),
    (['--set', 'law=pid'], "tdc sim: error: law: 'pid' is not one of"),
    (['--set', 'bogus=1'], 'tdc sim: error: --set bogus: no such parameter'),
])
def test_tdc_sim_bad_input_is_one_line_and_exit_2(args, message):
    out = tdc('sim', '--controller', 'config/tdcim.yaml', '--plant', 'config/arm_1dof.yaml',
              '--duration', '0.1', *args)
    assert out.returncode == 2
    assert out.stderr.strip().startswith(message) and 'Traceback' not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


def test_tdc_sim_missing_config():
    out = tdc('sim', '--controller', 'config/nope.yaml', '--plant', 'config/arm_1dof.yaml')
    assert out.returncode == 2 and 'cannot read params file' in out.stderr


def test_tdc_gains_prints_a_usable_params_yaml(tmp_path):
    out = tdc('gains', '--m-bar', '0.5', '--k-d', '20', '--k-p', '100')
    assert out.returncode == 0, out.stderr
    path = tmp_path / 'ipid.yaml'
    path.write_text(out.stdout)
    params = load_params_file(path)
    assert params['law'] == 'ipid'
    assert params['ipid.k'] == pytest.approx([1e7]) and params['ipid.t_d'] == [0.05]
    assert params['ipid.t_i'] == pytest.approx([0.2])
    back = json.loads(tdc('gains', '--from-ipid', '--k', '1e7', '--t-d', '0.05', '--t-i',
                          '0.2', '--json').stdout)
    assert back['m_bar'] == pytest.approx([0.5]) and back['k_p'] == pytest.approx([100.0])
    bad = tdc('gains', '--m-bar', '0.5', '--k-d', '0', '--k-p', '100')
    assert bad.returncode == 2 and 'k_d: [0.0] must be > 0' in bad.stderr


def test_a_run_shorter_than_the_settling_window_says_n_a():
    """No tick after --settle: the 'after' line says so instead of printing NaN maxima."""
    short = tdc('sim', '--controller', 'config/tdcim.yaml', '--plant', 'config/arm_1dof.yaml',
                '--duration', '0.1')
    line = next(x for x in short.stdout.splitlines() if x.strip().startswith('after 0.2 s'))
    assert 'n/a' in line and 'nan' not in line
    longer = tdc('sim', '--controller', 'config/tdcim.yaml', '--plant', 'config/arm_1dof.yaml',
                 '--duration', '0.3')
    line = next(x for x in longer.stdout.splitlines() if x.strip().startswith('after 0.2 s'))
    assert 'max error' in line and 'nan' not in line
