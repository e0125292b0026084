"""The MuJoCo-backed plant: loading, joint matching, effort routing, sub-steps, payload."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pytest

from tdc_control import cli
from tdc_control.params import ConfigError
from tdc_control.params_files import load_params_file
from tdc_control.sim.simulate import simulate
from tdc_plant_sim import build_plant
from tdc_plant_sim.arm_2link import Arm2LinkParams, gravity_vector, mass_matrix
from tdc_plant_sim.mujoco_params import package_config_dir
from tdc_plant_sim.mujoco_plant import MujocoPlant

TWIN = {'model': 'mujoco', 'mujoco.model': 'models/arm_2link.xml',
        'mujoco.payload_body': 'payload'}

NO_ACTUATORS = """<mujoco><option timestep="0.001"/>
<worldbody><body name="l1"><joint name="a" axis="0 1 0" damping="0.1"/>
<inertial pos="0.3 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
<body name="l2" pos="0.6 0 0"><joint name="b" axis="0 1 0"/>
<inertial pos="0.2 0 0" mass="0.5" diaginertia="0.01 0.01 0.01"/></body></body>
</worldbody></mujoco>"""

URDF = """<robot name="pend"><link name="base"/>
<link name="arm"><inertial><origin xyz="0.5 0 0"/><mass value="1"/>
<inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
<joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/>
<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint></robot>"""


def test_relative_model_path_resolves_against_the_package_config_dir(config_dir) -> None:
    # the source tree's config/, or the install share's copy of it (colcon test runs the
    # installed package)
    found = package_config_dir()
    model = Path('models') / 'arm_2link.xml'
    assert (found / model).read_bytes() == (config_dir / model).read_bytes()
    plant = build_plant(TWIN)
    assert isinstance(plant, MujocoPlant)
    assert plant.model_path == found / model
    assert plant.joint_names == ('joint1', 'joint2')          # all hinges, model order


def test_missing_and_broken_model_files_name_the_file(tmp_path: Path) -> None:
    missing = tmp_path / 'nope.xml'
    with pytest.raises(ValueError, match=r'mujoco\.model.*nope\.xml.*no such file'):
        build_plant({'model': 'mujoco', 'mujoco.model': str(missing)})
    broken = tmp_path / 'broken.xml'
    broken.write_text('<mujoco><worldbody><body><joint type="hinge"/></worldbody>')
    with pytest.raises(ValueError, match=r'broken\.xml.*does not load'):
        build_plant({'model': 'mujoco', 'mujoco.model': str(broken)})
    with pytest.raises(ValueError, match='mujoco.model'):
        build_plant({'model': 'mujoco'})


def test_unknown_joints_name_the_file_and_the_joints(config_dir, capsys) -> None:
    with pytest.raises(ValueError) as info:
        build_plant({**TWIN, 'joints': ['joint1', 'wrist', 'elbow']})
    message = str(info.value)
    assert 'arm_2link.xml' in message and "'wrist'" in message and "'elbow'" in message
    assert "'joint1', 'joint2'" in message                    # what the model does have
    # The same through `tdc sim`'s path: the plant file takes the controller's joint names.
    controller = load_params_file(config_dir / 'tdcim_arm6.yaml')
    controller['joints'] = ['j1', 'j2', 'j3', 'j4', 'j5', 'j6']
    plant = load_params_file(config_dir / 'arm6.yaml')
    plant['joints'] = controller['joints']
    with pytest.raises(ValueError, match=r"arm6\.xml.*'j1'.*'j6'"):
        simulate(controller, plant, 0.01)
    # ... and `tdc sim` says so in one line (exit 2), --set going to both files.
    assert cli.main(['sim', '--controller', str(config_dir / 'tdcim_arm6.yaml'), '--plant',
                     str(config_dir / 'arm6.yaml'), '--set',
                     'joints=[j1, j2, j3, j4, j5, j6]']) == 2
    err = capsys.readouterr().err
    assert 'arm6.xml' in err and "'j1'" in err and "'joint1'" in err


def test_bad_payload_body_and_period(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match="payload_body.*'tool'"):
        build_plant({**TWIN, 'mujoco.payload_body': 'tool'})
    # A period the model's 0.5 ms timestep does not divide: the nearest finer one that does
    # (this used to be refused), said in the plant's notes; an explicit count wins.
    plant = build_plant({**TWIN, 'sample_period': 0.0012})
    assert isinstance(plant, MujocoPlant) and plant.substeps(0.0012) == 3
    assert any('timestep: 0.4 ms = L/3' in line for line in plant.notes), plant.notes
    plant = build_plant({**TWIN, 'sample_period': 0.001, 'mujoco.substeps': 5})
    assert isinstance(plant, MujocoPlant) and plant.substeps(0.001) == 5
    with pytest.raises(ValueError, match='sample_period.*timesteps'):
        plant.substeps(0.00101)
    with pytest.raises(ValueError, match='mujoco.substeps'):
        build_plant({**TWIN, 'sample_period': 0.001, 'mujoco.substeps': -1})
    plant = build_plant({**TWIN, 'mujoco.payload_body': ''})
    for mass in (1.0, -1.0):
        with pytest.raises(ValueError, match='payload_body'):
            plant.set_runtime_params({'mujoco.payload_mass': mass})
    with pytest.raises(ValueError, match='not changeable'):
        plant.set_runtime_params({'mujoco.model': 'x.xml'})


def test_twin_matches_the_closed_form_with_payload_changes() -> None:
    plant = build_plant(TWIN)
    assert isinstance(plant, MujocoPlant)
    for payload in (0.0, 2.5, 0.5):
        plant.set_runtime_params({'mujoco.payload_mass': payload})
        params = Arm2LinkParams(payload_kg=payload)
        for q in ([0.3, 0.2], [-1.0, 2.0], [2.5, -0.4]):
            assert np.allclose(plant.holding_effort(q), gravity_vector(q, params),
                               rtol=1e-12, atol=1e-12)
            assert np.allclose(plant.mass_matrix(q), mass_matrix(q, params), rtol=1e-12,
                               atol=1e-14)


def test_held_at_rest_and_substeps_are_mujoco_timesteps(config_dir) -> None:
    # through the model's motors (mujoco.actuators: motor), compared with raw MuJoCo ctrl
    params = {**load_params_file(config_dir / 'arm6.yaml'), 'mujoco.actuators': 'motor'}
    plant = build_plant(params)
    assert isinstance(plant, MujocoPlant)
    q = np.array([0.3, 0.5, -0.4, 0.2, 0.7, -0.1])
    plant.reset(q)
    hold = plant.holding_effort(q)
    assert np.abs(hold[1]) > 10.0                             # the shoulder carries the arm
    for _ in range(200):
        plant.step(hold, 0.001)
    m = plant.measure()
    assert np.abs(m.position - q).max() < 1e-9              # gravity compensated exactly
    assert np.allclose(m.effort, hold, rtol=1e-12)
    # One control period is opt.timestep sub-steps of mj_step with ctrl = effort.
    assert plant.substeps(0.001) == 2
    model = mujoco.MjModel.from_xml_path(str(plant.model_path))
    body = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, 'payload')
    model.body_mass[body] = params['mujoco.payload_mass']
    data = mujoco.MjData(model)
    data.qpos[:] = q
    effort = hold + np.array([2.0, -3.0, 1.0, 0.5, -0.5, 0.2])
    plant.reset(q)
    data.ctrl[:] = hold
    mujoco.mj_forward(model, data)
    for _ in range(5):
        plant.step(effort, 0.001)
        data.ctrl[:] = effort
        mujoco.mj_step(model, data)
        mujoco.mj_step(model, data)
    assert np.array_equal(plant.measure().position, data.qpos)
    assert np.array_equal(plant.measure().velocity, data.qvel)


def test_deterministic_runs(config_dir) -> None:
    plant = build_plant(load_params_file(config_dir / 'arm6.yaml'))
    efforts = np.random.default_rng(3).normal(scale=5.0, size=(300, 6))
    runs = []
    for _ in range(2):
        plant.reset(np.zeros(6))
        hold = plant.holding_effort(np.zeros(6))
        trace = []
        for tau in efforts:
            plant.step(hold + tau, 0.001)
            trace.append(plant.measure().position)
        runs.append(np.array(trace))
    assert np.abs(runs[0]).max() > 1e-3                        # it moved
    assert np.array_equal(runs[0], runs[1])                    # bit for bit


def test_effort_without_actuators_goes_to_qfrc_applied(tmp_path: Path) -> None:
    path = tmp_path / 'bare.xml'
    path.write_text(NO_ACTUATORS)
    plant = build_plant({'model': 'mujoco', 'mujoco.model': str(path), 'joints': ['b', 'a']})
    assert plant.joint_names == ('b', 'a')
    plant.reset([0.0, 0.0])
    plant.step([0.5, 2.0], 0.001)
    assert plant.measure().effort.tolist() == [0.5, 2.0]
    assert plant.measure().velocity[1] > 0                     # joint a driven by +2 N·m
    with pytest.raises(ValueError, match='effort'):
        plant.step([np.inf, 0.0], 0.001)


def test_urdf_model_loads(tmp_path: Path) -> None:
    path = tmp_path / 'pend.urdf'
    path.write_text(URDF)
    plant = build_plant({'model': 'mujoco', 'mujoco.model': str(path)})
    assert plant.joint_names == ('hinge',)
    lower, upper = plant.joint_limits()
    assert lower.tolist() == [-1.0] and upper.tolist() == [1.0]
    # 1 kg at 0.5 m on a +y hinge: gravity (−z) turns it positively, −m·g·r holds it.
    g = -mujoco.MjModel.from_xml_path(str(path)).opt.gravity[2]
    assert plant.holding_effort([0.0])[0] == pytest.approx(-0.5 * g, rel=1e-12)


def test_without_the_mujoco_package(monkeypatch) -> None:
    """mujoco is optional: the other plants build, the mujoco one says what is missing."""
    import sys
    monkeypatch.setitem(sys.modules, 'mujoco', None)          # `import mujoco` fails
    assert build_plant({'model': 'arm_2link'}).n_joints == 2
    with pytest.raises(ValueError, match='needs the mujoco package'):
        build_plant(TWIN)


def test_run_time_events_on_a_mujoco_plant(config_dir) -> None:
    """``tdc sim --event`` tries each change on a copy of the plant first: a MuJoCo plant
    copies (its model and data, the module shared), the copy's payload change leaves the
    plant alone, and the run takes the gain and payload events at their ticks."""
    import copy
    plant = build_plant(load_params_file(config_dir / 'arm6.yaml'))
    assert isinstance(plant, MujocoPlant)
    twin = copy.deepcopy(plant)
    twin.set_runtime_params({'mujoco.payload_mass': 4.0})
    assert (twin.payload_mass, plant.payload_mass) == (4.0, 1.0)
    q = np.zeros(plant.n_joints)
    assert not np.allclose(twin.holding_effort(q), plant.holding_effort(q))
    controller = load_params_file(config_dir / 'tdcim_arm6.yaml')
    plant_params = load_params_file(config_dir / 'arm6.yaml')
    from tdc_control.sim.simulate import Event
    plain = simulate(controller, plant_params, 0.3)
    changed = simulate(controller, plant_params, 0.3,
                       events=[Event(0.1, 'mujoco.payload_mass', 3.0),
                               Event(0.2, 'k_d', [30.0])])
    np.testing.assert_array_equal(changed.effort[:100], plain.effort[:100])
    assert np.abs(changed.effort[101:] - plain.effort[101:]).max() > 0.1


def two_links(bodies: tuple[str, str], joints: tuple[str, str], attributes: tuple[str, str],
              inertials: tuple[str, str]) -> str:
    """A planar two-link MJCF (radians, 1 ms timestep): per link its body and joint name,
    extra joint attributes and the ``<inertial>`` attributes."""
    return (f'<mujoco><compiler angle="radian"/><option timestep="0.001"/><worldbody>'
            f'<body name="{bodies[0]}"><joint name="{joints[0]}" axis="0 1 0" {attributes[0]}/>'
            f'<inertial {inertials[0]}/><body name="{bodies[1]}" pos="0.6 0 0">'
            f'<joint name="{joints[1]}" axis="0 1 0" {attributes[1]}/>'
            f'<inertial {inertials[1]}/></body></body></worldbody></mujoco>')


ZOO_FLANGE = two_links(('link1', 'flange_link'), ('j1', 'j2'),
                       ('armature="0.1"', 'armature="0.05"'),
                       ('pos="0.3 0 0" mass="2" diaginertia="0.02 0.02 0.02"',
                        'pos="0.1 0 0" mass="0.5" diaginertia="0.004 0.005 0.006"'))


def test_a_payload_on_a_moving_link_is_added_to_it(tmp_path: Path) -> None:
    """Zoo models have no payload body: the flange link carries the payload on top of its
    own mass (its inertia kept), so payload 0 is the model as shipped and M(θ) stays
    regular; the plant says so in a note. Without a payload body the error names the last
    link to use, and ``tdc analyze --payload`` says which option failed."""
    model = tmp_path / 'zoo.xml'
    model.write_text(ZOO_FLANGE)
    base = {'model': 'mujoco', 'mujoco.model': str(model)}
    bare = build_plant(base)
    plant = build_plant({**base, 'mujoco.payload_body': 'flange_link',
                         'mujoco.payload_mass': 0.0})
    assert isinstance(plant, MujocoPlant) and isinstance(bare, MujocoPlant)
    assert any('moving link' in note for note in plant.notes), plant.notes
    q = np.array([0.4, -0.7])
    np.testing.assert_array_equal(plant.mass_matrix(q), bare.mass_matrix(q))
    assert plant.payload_mass == 0.0
    plant.set_runtime_params({'mujoco.payload_mass': 2.0})
    assert plant.payload_mass == 2.0
    # 2 kg at the flange link's centre of mass (0.1 m out): gravity at the horizontal grows
    # by 2·g·0.1 at j2 and by 2·g·0.7 at j1
    extra = plant.holding_effort(np.zeros(2)) - bare.holding_effort(np.zeros(2))
    np.testing.assert_allclose(np.abs(extra), [2 * 9.81 * 0.7, 2 * 9.81 * 0.1], rtol=1e-9)
    assert np.linalg.cond(plant.mass_matrix(q)) < 1e3
    plant.set_runtime_params({'mujoco.payload_mass': -1.0})     # as in the model
    assert plant.payload_mass == 0.0
    with pytest.raises(ConfigError, match="payload_body.*e.g. the last link 'flange_link'"):
        bare.set_runtime_params({'mujoco.payload_mass': 1.0})
    from tdc_control.analysis.linear_plant import set_payload
    with pytest.raises(ConfigError, match='^--payload 1: mujoco.payload_mass'):
        set_payload(bare, 1.0)


def test_a_controller_limit_above_the_drive_s_is_reported(tmp_path: Path) -> None:
    """The URDF's drive delivers 10 N·m: a controller effort_limit of 25 is run (the drive
    clamps) but said in the run's notes, naming the joint and both limits; 10 or the
    default (the drive's own) says nothing."""
    path = tmp_path / 'pend.urdf'
    path.write_text(URDF)
    plant = {'model': 'mujoco', 'mujoco.model': str(path)}
    controller = {'joints': ['hinge'], 'm_bar': [0.3]}
    notes = simulate({**controller, 'effort_limit': [25.0]}, plant, 0.05).meta['plant_notes']
    said = [note for note in notes if note.startswith('effort_limit:')]
    assert len(said) == 1 and 'hinge (25 > 10)' in said[0], notes
    for within in ({'effort_limit': [10.0]}, {}):
        notes = simulate({**controller, **within}, plant, 0.05).meta['plant_notes']
        assert not any(note.startswith('effort_limit:') for note in notes), notes


LIMITED = two_links(('l1', 'l2'), ('a', 'b'), ('range="-1 1"', 'range="-3 -0.1"'),
                    ('pos="0.3 0 0" mass="1" diaginertia="0.01 0.01 0.01"',
                     'pos="0.2 0 0" mass="0.5" diaginertia="0.01 0.01 0.01"'))


def test_a_start_outside_a_joint_range(tmp_path: Path) -> None:
    """qpos0 outside a limited joint's range (as some zoo models ship): a note naming the
    joint, its value and range; an initial_position outside is refused, a wrong count
    names initial_position."""
    path = tmp_path / 'limited.xml'
    path.write_text(LIMITED)
    base = {'model': 'mujoco', 'mujoco.model': str(path)}
    plant = build_plant(base)
    assert isinstance(plant, MujocoPlant)
    said = [note for note in plant.notes if note.startswith('initial position')]
    assert len(said) == 1 and 'b = 0 outside [-3, -0.1]' in said[0] and 'a =' not in said[0]
    inside = build_plant({**base, 'initial_position': [0.5, -1.0]})
    assert not any(note.startswith('initial position') for note in inside.notes)
    with pytest.raises(ConfigError, match=r'initial_position: \[0.5, 0.2\] has b = 0.2 '):
        build_plant({**base, 'initial_position': [0.5, 0.2]})
    with pytest.raises(ValueError, match=r'^initial_position: \[0.0, 0.0, 0.0\] must be 2'):
        build_plant({**base, 'initial_position': [0.0, 0.0, 0.0]})
