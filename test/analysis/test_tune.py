"""``tdc tune``: M̄ from the model, stable over the workspace; 20 % above its bound is not."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from tdc_control import cli
from tdc_control.analysis.stability import (
    critical_inertia_ratio,
    inertia_closed_loop_poles,
    lowest_stable_ratio,
)
from tdc_control.analysis.tune import workspace_samples
from tdc_control.params_files import dump_params_yaml, load_params_file
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import simulate

CONFIG = Path(__file__).resolve().parents[2] / 'config'
FRICTIONLESS = {'viscous_friction': [0.0, 0.0], 'coulomb_friction': [0.0, 0.0]}
K_D, K_P = 10.0, 25.0             # the gains of config/tdcim_arm_2link.yaml


def probe_controller(m_bar: np.ndarray, offset: np.ndarray, n: int) -> dict:
    """A small sine about ``offset``: excites every mode at that configuration."""
    return {'law': 'tdcim', 'joints': [f'joint{j + 1}' for j in range(n)],
            'sample_period': 0.001, 'm_bar': list(m_bar), 'k_d': [K_D], 'k_p': [K_P],
            'effort_limit': [1e6], 'reference.generator': 'sine',
            'reference.amplitude': [0.05], 'reference.frequency': [0.5],
            'reference.offset': list(offset)}


def late_error(controller: dict, plant: dict, duration: float = 2.0) -> float:
    # tdc sim starts the plant at its initial_position: put it where the probe starts
    plant = {**plant, 'initial_position': list(controller['reference.offset'])}
    result = simulate(controller, plant, duration)
    if result.diverged:
        return np.inf
    error = result.error
    return float(np.abs(error[len(error) // 2:]).max())


@pytest.fixture
def arm_2link() -> dict:
    return load_params_file(CONFIG / 'arm_2link.yaml')


def test_workspace_samples_are_deterministic_and_inside() -> None:
    lower, upper = np.array([-1.0, 0.0, -3.0]), np.array([1.0, 2.0, 3.0])
    a = workspace_samples(lower, upper, 64)
    assert a.shape == (64, 3)
    assert np.array_equal(a, workspace_samples(lower, upper, 64))
    assert (a >= lower).all() and (a <= upper).all()
    assert np.allclose(a[-1], (lower + upper) / 2)
    assert (a.max(axis=0) - a.min(axis=0) > 0.9 * (upper - lower)).all()   # spread out
    with pytest.raises(ValueError, match='lower'):
        workspace_samples(upper, lower, 8)


def test_lower_edge_of_the_stable_window() -> None:
    """TDCIM is unstable for too small M̄/M as well as too large: the window's edges."""
    top = critical_inertia_ratio('tdcim', K_D, K_P, 0.001)
    low = lowest_stable_ratio('tdcim', K_D, K_P, 0.001)
    assert 0.0 < low < top
    for ratio, stable in ((0.97 * low, False), (1.03 * low, True), (0.97 * top, True),
                          (1.03 * top, False)):
        poles = inertia_closed_loop_poles('tdcim', ratio, 1.0, K_D, K_P, 0.001)
        assert (np.abs(poles).max() < 1.0) == stable


def test_twenty_percent_above_the_bound_is_unstable(arm_2link, tmp_path,
                                                    capsys) -> None:
    """`tdc tune` reports the bound; M̄ = 1.2 × bound diverges in a `tdc sim` run at the
    configuration it names, while M̄ = bound itself (and the tuned M̄) still track there."""
    plant_file = CONFIG / 'arm_2link.yaml'
    assert cli.main(['tune', '--plant', str(plant_file), '--k-d', str(K_D), '--k-p', str(K_P),
                     '--workspace', '128', '--set', 'viscous_friction=[0.0, 0.0]',
                     '--set', 'coulomb_friction=[0.0, 0.0]', '--json']) == 0
    report = json.loads(capsys.readouterr().out)
    bound = np.array(report['bound'])
    worst = report['worst_configuration']
    controller_file = tmp_path / 'tuned.yaml'
    controller_file.write_text(dump_params_yaml(report['params']))

    def tdc_sim(m_bar: np.ndarray, duration: float = 3.0) -> dict:
        args = ['sim', '--controller', str(controller_file), '--plant', str(plant_file),
                '--duration', str(duration), '--json',
                '--set', 'viscous_friction=[0.0, 0.0]', '--set', 'coulomb_friction=[0.0, 0.0]',
                '--set', f'm_bar={m_bar.tolist()}', '--set', 'reference.generator=sine',
                '--set', 'reference.amplitude=[0.05]', '--set', 'reference.frequency=[0.5]',
                '--set', f'reference.offset={list(worst)}', '--set', 'effort_limit=[1e6]',
                '--set', f'initial_position={list(worst)}']
        assert cli.main(args) == 0
        return json.loads(capsys.readouterr().out)

    tuned = tdc_sim(np.array(report['m_bar']))
    at_bound = tdc_sim(0.95 * bound)
    above = [tdc_sim(1.2 * bound, duration) for duration in (2.0, 4.0)]
    assert not tuned['diverged'] and max(tuned['max_error_rad']) < 0.005
    assert not at_bound['diverged'] and max(at_bound['max_error_rad']) < 0.005
    # Exponential growth: ×10 and more from 2 s to 4 s, far beyond the stable runs.
    short, long = (max(run['max_error_rad']) for run in above)
    assert long > 10 * short and long > 20 * max(at_bound['max_error_rad'])
    # The coupled-loop tune's worst pose is the outstretched arm (θ = 0), which holds ~40 N·m
    # of gravity even when stable, so the effort criterion is ×10 (it was ×50 at the old,
    # pure-inertia worst pose).
    assert max(above[1]['max_abs_effort']) > 10 * max(at_bound['max_abs_effort'])


def test_tune_prints_a_loadable_params_yaml(tmp_path, capsys) -> None:
    # Over arm6's whole joint range no diagonal M̄ keeps the coupled loop stable with the
    # default margin (the coupled-loop tune says so, exit 1, and names remedies with numbers);
    # about the working pose of config/tdcim_arm6.yaml one does.
    gains = ['--k-d', '[30,30,30,40,40,40]', '--k-p', '[225,225,225,400,400,400]']
    assert cli.main(['tune', '--plant', str(CONFIG / 'arm6.yaml'), '--workspace', '32',
                     *gains]) == 1
    err = capsys.readouterr().err
    assert 'NO diagonal M̄' in err and 'K_P × ' in err
    assert cli.main(['tune', '--plant', str(CONFIG / 'arm6.yaml'), '--workspace', '8',
                     '--region', '[0,0.2,0.3,0,-0.8,0]±[0.1]', *gains]) == 0
    out = capsys.readouterr().out
    assert '# min diag M(θ)' in out and '# coupling κ' in out
    path = tmp_path / 'out.yaml'
    path.write_text(out)
    params = load_params_file(path)
    assert params['joints'] == [f'joint{j}' for j in range(1, 7)]
    m_bar, k_d = np.array(params['m_bar']), np.array(params['k_d'])
    assert np.allclose(params['ipid.k'], m_bar * k_d / 0.001**2, rtol=1e-12)  # Table 1
    assert np.allclose(params['ipid.t_d'], 1.0 / k_d, rtol=1e-12)
    other = tmp_path / 'stage.yaml'
    other.write_text('/**:\n  ros__parameters:\n    model: azimuth_stage\n')
    assert cli.main(['tune', '--plant', str(other)]) == 2
    assert 'no mass matrix' in capsys.readouterr().err


TWO_LINKS_NO_ARMATURE = """<mujoco><option timestep="0.001"/>
<worldbody><body name="link1"><joint name="j1" axis="0 1 0" range="-1 1"/>
<inertial pos="0.3 0 0" mass="2" diaginertia="0.02 0.02 0.02"/>
<body name="link2" pos="0.6 0 0"><joint name="j2" axis="0 1 0" range="-1 1" armature="0.01"/>
<inertial pos="0.02 0 0" mass="0.3" diaginertia="0.0004 0.0005 0.0006"/></body></body>
</worldbody></mujoco>"""


def test_no_diagonal_m_bar_on_a_model_without_armature_says_so(tmp_path: Path,
                                                                capsys) -> None:
    """A zoo model that leaves the drives' rotor inertia out: when no M̄ is found, tdc tune
    names the joints without armature (j1 here, not j2) besides the remedies."""
    model = tmp_path / 'zoo.xml'
    model.write_text(TWO_LINKS_NO_ARMATURE)
    plant_file = tmp_path / 'plant.yaml'
    plant_file.write_text(f'/**:\n  ros__parameters:\n    model: mujoco\n'
                          f'    mujoco.model: {model}\n')
    assert cli.main(['tune', '--plant', str(plant_file), '--margin', '4']) == 1
    err = capsys.readouterr().err
    assert '# NO diagonal M̄' in err
    note = next(line for line in err.splitlines() if line.startswith('# note:'))
    assert 'joints j1 have no armature' in note and 'j2' not in note


def test_the_tuned_file_is_the_controller_config_with_the_tuned_values(tmp_path,
                                                                       capsys) -> None:
    """``tdc tune --controller YOUR.yaml > tuned.yaml``: every setting of YOUR.yaml (the
    reference, the effort limit, ...) is kept, the law, M̄, gains and iPID gains are the
    tuned ones; ``tdc sim --controller tuned.yaml`` runs the reference of YOUR.yaml, with
    the tuned M̄ (a file without the reference would run the default one, unannounced)."""
    controller_file = CONFIG / 'tdcim_arm_2link.yaml'
    args = ['tune', '--plant', str(CONFIG / 'arm_2link.yaml'), '--controller',
            str(controller_file), '--region', 'reference', '--samples', '8']
    assert cli.main(args) == 0
    printed = capsys.readouterr().out
    assert f'# every other parameter : as in {controller_file}' in printed
    tuned_file = tmp_path / 'tuned.yaml'
    tuned_file.write_text(printed)
    tuned = load_params_file(str(tuned_file))
    theirs = load_params_file(str(controller_file))
    assert cli.main([*args, '--json']) == 0
    report = json.loads(capsys.readouterr().out)
    assert tuned == report['params']
    for name, value in theirs.items():
        if name not in ('law', 'joints', 'sample_period', 'm_bar', 'k_d', 'k_p',
                        'use_measured_effort') and not name.startswith('ipid.'):
            assert tuned[name] == value, name
    assert any(name.startswith('reference.') for name in theirs) and 'effort_limit' in theirs
    assert tuned['m_bar'] == pytest.approx(report['m_bar'])
    runs = {name: simulate(*load_configs(str(path), str(CONFIG / 'arm_2link.yaml')), 0.5)
            for name, path in (('theirs', controller_file), ('tuned', tuned_file))}
    assert np.array_equal(runs['tuned'].reference, runs['theirs'].reference)
    assert np.abs(runs['theirs'].reference).max() > 0.3
    assert runs['tuned'].meta['effort_limit'] == theirs['effort_limit']
