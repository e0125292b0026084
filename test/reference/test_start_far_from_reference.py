"""A 7-joint arm left at its model's qpos0 while the reference oscillates about another pose
(Franka's ready pose, as in a Menagerie Panda run): `tdc sim` names every joint that starts
far from θ_d(0); ``reference.start_from_state`` starts θ_d at the plant and joins the
configured reference within ``reference.blend_time``."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from tdc_control import cli
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import simulate

READY = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]   # Franka's ready pose (rad)
FAR = ('joint2', 'joint4', 'joint6', 'joint7')
JOINTS = [f'joint{i + 1}' for i in range(7)]


def arm7(directory: Path) -> Path:
    """A 7-hinge chain (z y z y z y z axes), light links, qpos0 = 0, ranges ±2.9 rad."""
    body = ''
    for i in reversed(range(7)):
        axis = '0 0 1' if i % 2 == 0 else '0 1 0'
        body = (f'<body name="link{i + 1}" pos="0 0 0.1"><joint name="joint{i + 1}" '
                f'axis="{axis}" range="-2.9 2.9" armature="0.1" damping="0.5"/>'
                f'<inertial pos="0 0 0.05" mass="{1.0 - 0.1 * i:g}" '
                f'diaginertia="0.01 0.01 0.005"/>{body}</body>')
    model = directory / 'arm7.xml'
    model.write_text('<mujoco model="arm7"><compiler angle="radian" inertiafromgeom="false"/>'
                     '<option timestep="0.0005" gravity="0 0 -9.81"><flag contact="disable"/>'
                     '</option><default><joint type="hinge" limited="true"/></default>'
                     f'<worldbody>{body}</worldbody></mujoco>')
    return model


def configs(tmp_path: Path) -> tuple[Path, Path]:
    n = 7
    controller = tmp_path / 'controller.yaml'
    controller.write_text(
        '/**:\n  ros__parameters:\n    law: tdcim\n'
        f'    joints: {JOINTS}\n    sample_period: 0.001\n'
        f'    m_bar: {[0.05] * n}\n    k_d: {[20.0] * n}\n    k_p: {[100.0] * n}\n'
        f'    effort_limit: {[80.0] * n}\n'
        '    reference:\n      generator: sine\n'
        f'      amplitude: {[0.1] * n}\n      frequency: {[0.5] * n}\n'
        f'      offset: {READY}\n')
    plant = tmp_path / 'plant.yaml'
    plant.write_text('/**:\n  ros__parameters:\n    model: mujoco\n'
                     f'    mujoco.model: {arm7(tmp_path)}\n    sample_period: 0.001\n')
    return controller, plant


def test_tdc_sim_names_every_joint_that_starts_far_from_the_reference(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    controller, plant = configs(tmp_path)
    assert cli.main(['sim', '--controller', str(controller), '--plant', str(plant),
                     '--duration', '0.2', '--json']) == 0
    captured = capsys.readouterr()
    start_lines = [line for line in captured.err.splitlines() if line.startswith('start: ')]
    assert len(start_lines) == 1, captured.err
    line = start_lines[0]
    for joint, target in zip(JOINTS, READY):
        named = f'{joint} at 0 rad, θ_d(0) = {target:.4g} rad'
        assert (named in line) is (joint in FAR), (joint, line)
    summary = json.loads(captured.out)
    assert summary['warnings'][0] == line


def test_start_from_state_starts_at_the_plant_and_joins_the_reference_at_the_blend_time(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    controller, plant = configs(tmp_path)
    blend_s = 0.5
    c, p = load_configs(str(controller), str(plant),
                        ['reference.start_from_state=true', f'reference.blend_time={blend_s}'])
    plain_c, plain_p = load_configs(str(controller), str(plant))
    blended = simulate(c, p, 1.0)
    plain = simulate(plain_c, plain_p, 1.0)
    assert blended.meta['start_notes'] == [] and plain.meta['start_notes']
    np.testing.assert_array_equal(blended.reference[0], np.zeros(7))    # where the plant is
    after = blended.time_s >= blend_s
    np.testing.assert_array_equal(blended.reference[after], plain.reference[after])
    # smooth in between: no step larger than the configured motion's own plus the blend's
    # peak rate (15/8 · gap / T per second)
    steps = np.abs(np.diff(blended.reference, axis=0)).max(axis=0)
    gap = np.abs(np.array(READY))          # θ_d(0) − θ(0): the plant starts at 0
    bound = (1.875 * gap / blend_s + 2 * math.pi * 0.5 * 0.1) * 1e-3 * 1.01
    assert (steps <= bound + 1e-12).all(), (steps, bound)
    # and the start is tracked: no error near the gap, unlike the plain start
    far = [JOINTS.index(j) for j in FAR]
    assert np.abs(plain.position[0, far] - plain.reference[0, far]).min() > 0.7
    assert np.abs(blended.position - blended.reference)[:, far].max() < 0.1


def test_the_live_loop_warns_at_its_first_sample(tmp_path: Path) -> None:
    import logging

    from tdc_control.loop.config import loop_specs
    from tdc_control.loop.control_loop import ControlLoop
    from tdc_control.loop.envelope import Sample
    from tdc_control.params import apply_defaults
    from tdc_control.params_files import load_params_file
    controller, _ = configs(tmp_path)
    params = apply_defaults(load_params_file(controller, 'tdc_controller'), loop_specs())
    said: list[tuple[int, str]] = []
    loop = ControlLoop(params, 7, log=lambda level, text, key: said.append((level, text)),
                       joint_names=JOINTS)
    zeros = np.zeros(7)
    for k in range(3):
        loop.tick(Sample(k * 1_000_000, zeros, None, zeros))
    warnings = [text for level, text in said if level == logging.WARNING
                and 'far from the reference' in text]
    assert len(warnings) == 1, said                     # once, at the first sample
    for joint, target in zip(JOINTS, READY):
        assert (f'{joint} at 0 rad, θ_d(0) = {target:.4g} rad' in warnings[0]) is (
            joint in FAR), warnings[0]


@pytest.mark.slow        # a 7-joint linearised loop at each pose: a minute each
@pytest.mark.parametrize('command', ['analyze', 'tune'])
def test_region_reference_says_the_start_lies_outside_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str) -> None:
    controller, plant = configs(tmp_path)
    code = cli.main([command, '--controller', str(controller), '--plant', str(plant),
                     '--region', 'reference', '--duration', '0.5', '--samples', '2', '--json'])
    err = capsys.readouterr().err
    assert code == 0, err
    lines = [line for line in err.splitlines() if line.startswith('start: ')]
    assert len(lines) == 1 and '--region reference leaves out' in lines[0], err
    assert all(f'{joint} at 0 rad' in lines[0] for joint in FAR), lines[0]


def test_the_live_loop_blends_from_its_first_sample(tmp_path: Path) -> None:
    from tdc_control.loop.config import loop_specs
    from tdc_control.loop.control_loop import ControlLoop
    from tdc_control.loop.envelope import Sample
    from tdc_control.params import apply_defaults
    from tdc_control.params_files import load_params_file
    from tdc_control.reference.generators import Reference
    controller, _ = configs(tmp_path)
    params = apply_defaults(load_params_file(controller, 'tdc_controller'), loop_specs())
    params.update({'reference.start_from_state': True, 'reference.blend_time': 0.01})
    said: list[str] = []
    loop = ControlLoop(params, 7, log=lambda level, text, key: said.append(text),
                       joint_names=JOINTS)
    start = np.linspace(-0.3, 0.3, 7)
    generator = Reference.from_params(params, 7)
    seen = []
    for k in range(15):
        loop.tick(Sample(k * 1_000_000, start, None, np.zeros(7)))
        assert loop.reference.last is not None
        seen.append(loop.reference.last.position.copy())
    np.testing.assert_allclose(seen[0], start, rtol=0, atol=1e-15)  # where the plant is
    for k in range(10, 15):                                       # joined at 10 ms
        np.testing.assert_allclose(seen[k], generator.sample(k * 1e-3).position, atol=1e-15)
    assert not any('far from the reference' in text for text in said), said
