"""Models as manufacturers ship them, written for these tests: a model-zoo MJCF
arm (test/models/zoo_arm.xml: position servos, 2 ms timestep, a mimic gripper, explicit
inertials, no meshes) and URDF description packages with ``package://`` meshes (built under
``tmp_path`` in the ament index layout, with a small STL written here)."""

from __future__ import annotations

import struct
from pathlib import Path

import mujoco
import numpy as np
import pytest
from support.mujoco_models import ZOO_CONTROLLER, urdf_plant

from tdc_control.laws import build_law
from tdc_control.reference.generators import Reference
from tdc_control.sim.simulate import run_closed_loop, simulate
from tdc_plant_sim import build_plant
from tdc_plant_sim.mujoco_plant import MujocoPlant

MODELS = Path(__file__).resolve().parents[1] / 'models'
ZOO = {'model': 'mujoco', 'mujoco.model': str(MODELS / 'zoo_arm.xml'),
       'sample_period': 0.001}


def zoo(**params: object) -> MujocoPlant:
    plant = build_plant({**ZOO, **params})
    assert isinstance(plant, MujocoPlant)
    return plant


# ------------------------------------------------------------------ the zoo MJCF arm
def test_zoo_arm_loads_servos_disabled_gripper_left_alone() -> None:
    plant = zoo()
    assert plant.joint_names == ('shoulder', 'elbow')      # not the mimic fingers
    notes = '\n'.join(plant.notes)
    assert 'finger_left (tied by a joint equality' in notes
    assert 'finger_right (tied by a joint equality' in notes
    assert "disabled 'shoulder_servo' (position servo on shoulder)" in notes
    assert "'elbow_servo' (position servo on elbow)" in notes
    # the 2 ms timestep does not divide L = 1 ms: 1 ms, said so
    assert plant.mj_model.opt.timestep == 0.001 and plant.substeps(0.001) == 1
    assert "timestep: 1 ms = L/1: the model's 2 ms" in notes
    # the servos' force ranges are the drive limits and the default effort_limit
    assert plant.effort_limit.tolist() == [60.0, 30.0]
    # only the gripper servo is left in the model
    assert plant.mj_model.nu == 1
    assert mujoco.mj_id2name(plant.mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, 0) == 'gripper'


def test_with_torque_the_servos_no_longer_act_while_the_controller_tracks() -> None:
    plant = zoo()
    controller = ZOO_CONTROLLER
    law = build_law({**controller, 'effort_limit': plant.effort_limit.tolist()}, 2)
    result = run_closed_loop(law, plant, Reference.from_params(controller, 2), 2.0,
                             start='plant')
    assert not result.diverged
    assert np.abs(result.error).max() < 0.01                       # it tracks
    assert np.ptp(result.reference, axis=0).min() > 0.5            # a real motion
    # The joint sees exactly the commanded torque: no servo force on top of it ...
    assert result.applied_effort is not None
    assert np.array_equal(result.applied_effort[1:], result.effort[:-1])
    arm_dofs = [plant.mj_model.jnt_dofadr[mujoco.mj_name2id(
        plant.mj_model, mujoco.mjtObj.mjOBJ_JOINT, name)] for name in plant.joint_names]
    assert not plant.data.qfrc_actuator[arm_dofs].any()
    # ... where the model as shipped would push back: the shoulder servo (kp = 300, target 0)
    # against the arm at its largest angle of the run.
    shipped = mujoco.MjModel.from_xml_path(str(MODELS / 'zoo_arm.xml'))
    data = mujoco.MjData(shipped)
    k = int(np.argmax(np.abs(result.position[:, 0])))
    data.qpos[arm_dofs], data.qvel[arm_dofs] = result.position[k], result.velocity[k]
    mujoco.mj_forward(shipped, data)
    assert abs(data.qfrc_actuator[arm_dofs[0]]) > 10.0
    # The gripper servo still works: it pulled the finger from its qpos0 (0.02 m) to its
    # target (ctrl = 0), the mimic finger following.
    finger = plant.mj_model.jnt_qposadr[mujoco.mj_name2id(
        plant.mj_model, mujoco.mjtObj.mjOBJ_JOINT, 'finger_left')]
    assert abs(plant.data.qpos[finger]) < 0.005
    assert plant.data.qpos[finger + 1] == pytest.approx(plant.data.qpos[finger], abs=1e-4)


def test_tdc_sim_takes_the_drive_limits_as_effort_limit() -> None:
    result = simulate(ZOO_CONTROLLER, ZOO, 0.5)
    assert result.meta['effort_limit'] == [60.0, 30.0]
    result = simulate({**ZOO_CONTROLLER, 'effort_limit': [5.0]}, ZOO, 0.5)
    assert result.meta['effort_limit'] == [5.0, 5.0]       # the controller's own wins


def test_motor_and_error_refuse_naming_the_actuators() -> None:
    with pytest.raises(ValueError) as info:
        zoo(**{'mujoco.actuators': 'motor'})
    message = str(info.value)
    assert 'zoo_arm.xml' in message and "'shoulder_servo' (position servo on shoulder)" in message
    assert "'elbow_servo'" in message and 'mujoco.actuators: torque' in message
    assert "'gripper'" not in message                       # not on a controlled joint
    with pytest.raises(ValueError) as info:
        zoo(**{'mujoco.actuators': 'error'})
    assert "'shoulder_servo'" in str(info.value) and "'elbow_servo'" in str(info.value)
    with pytest.raises(ValueError, match="mujoco.actuators: 'servo' is not one of"):
        zoo(**{'mujoco.actuators': 'servo'})
    # excluding the servoed elbow leaves it to its servo: motor mode then only refuses one
    with pytest.raises(ValueError) as info:
        zoo(**{'mujoco.actuators': 'motor', 'mujoco.exclude_joints': ['elb*']})
    assert "'shoulder_servo'" in str(info.value) and "'elbow_servo'" not in str(info.value)


def test_motor_mode_drives_through_motor_actuators(tmp_path: Path) -> None:
    text = (MODELS / 'zoo_arm.xml').read_text().replace(
        '<position name="shoulder_servo" joint="shoulder" kp="300" kv="20" '
        'forcerange="-60 60"/>',
        '<motor name="shoulder_motor" joint="shoulder" gear="50" ctrlrange="-1 1"/>')
    path = tmp_path / 'motor_arm.xml'
    path.write_text(text)
    plant = build_plant({**ZOO, 'mujoco.model': str(path), 'mujoco.actuators': 'motor',
                         'joints': ['shoulder']})
    assert isinstance(plant, MujocoPlant)
    assert "'shoulder_motor' (motor on shoulder) carry the effort" in '\n'.join(plant.notes)
    assert plant.effort_limit.tolist() == [50.0]          # gear · ctrlrange
    hold = plant.holding_effort([0.0])
    plant.step(hold + 10.0, 0.001)
    assert plant.data.ctrl[0] == pytest.approx((hold[0] + 10.0) / 50.0, rel=1e-12)
    plant.step([200.0], 0.001)                           # beyond gear·ctrlrange = 50 N·m
    assert plant.measure().effort[0] == pytest.approx(50.0, rel=1e-12)
    torque = build_plant({**ZOO, 'mujoco.model': str(path), 'joints': ['shoulder']})
    assert isinstance(torque, MujocoPlant)
    assert torque.effort_limit.tolist() == [50.0]        # the motor's range, as joint torque


def test_joint_selection_patterns_and_explicit_lists() -> None:
    assert zoo(**{'mujoco.exclude_joints': ['elbow']}).joint_names == ('shoulder',)
    plant = zoo(joints=['elbow', 'finger_left'])          # named: taken as given
    assert plant.joint_names == ('elbow', 'finger_left')
    assert 'joints left alone: shoulder (not in joints), finger_right' in '\n'.join(plant.notes)
    with pytest.raises(ValueError, match=r'no joint to control.*mujoco.exclude_joints'):
        zoo(**{'mujoco.exclude_joints': ['*']})


def test_timestep_choices() -> None:
    assert zoo(sample_period=0.004).substeps(0.004) == 2    # 2 ms divides 4 ms: kept
    assert zoo(sample_period=0.004).mj_model.opt.timestep == 0.002
    plant = zoo(sample_period=0.003)                          # 2 ms does not divide 3 ms
    assert plant.mj_model.opt.timestep == 0.0015 and plant.substeps(0.003) == 2
    plant = zoo(**{'mujoco.substeps': 4})
    assert plant.mj_model.opt.timestep == 0.00025
    assert 'timestep: 0.25 ms = L/4 (mujoco.substeps)' in plant.notes


# ------------------------------------------------------------------ URDF packages
def write_stl(path: Path, size: float = 0.05) -> None:
    """A binary STL tetrahedron (outward normals) of edge ``size`` (m)."""
    v = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]], dtype=float) * size
    faces = [(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)]
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open('wb') as f:
        f.write(b'tdc_control test mesh'.ljust(80, b' '))
        f.write(struct.pack('<I', len(faces)))
        for a, b, c in faces:
            normal = np.cross(v[b] - v[a], v[c] - v[a])
            normal /= np.linalg.norm(normal)
            f.write(struct.pack('<12fH', *normal, *v[a], *v[b], *v[c], 0))


INERTIAL = ('<inertial><origin xyz="{x} 0 0"/><mass value="{m}"/><inertia ixx="{i}" '
            'iyy="{i}" izz="{i}" ixy="0" ixz="0" iyz="0"/></inertial>')


def urdf(mesh: str, link2_inertial: bool = True) -> str:
    """Two links with collision meshes at ``mesh`` (and visual ones, which MuJoCo drops) and a
    gripper whose second finger mimics the first."""
    inertial2 = INERTIAL.format(x=0.15, m=1.0, i=0.01) if link2_inertial else ''
    geometry = f'<geometry><mesh filename="{mesh}"/></geometry>'
    finger = INERTIAL.format(x=0.0, m=0.05, i=1e-5)
    return f"""<robot name="zoo">
<link name="base_link"/>
<link name="link1">{INERTIAL.format(x=0.2, m=2.0, i=0.03)}
  <visual>{geometry.replace('.stl', '_visual.stl')}</visual>
  <collision>{geometry}</collision></link>
<link name="link2">{inertial2}<collision>{geometry}</collision></link>
<link name="finger_a">{finger}</link><link name="finger_b">{finger}</link>
<joint name="joint1" type="revolute"><parent link="base_link"/><child link="link1"/>
  <axis xyz="0 1 0"/><limit lower="-3" upper="3" effort="80" velocity="2"/></joint>
<joint name="joint2" type="revolute"><parent link="link1"/><child link="link2"/>
  <origin xyz="0.4 0 0"/><axis xyz="0 1 0"/><limit lower="-2" upper="2" effort="40" velocity="2"/>
</joint>
<joint name="finger_a_joint" type="prismatic"><parent link="link2"/><child link="finger_a"/>
  <origin xyz="0.3 0 0"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="5" velocity="1"/>
</joint>
<joint name="finger_b_joint" type="prismatic"><parent link="link2"/><child link="finger_b"/>
  <origin xyz="0.3 0 0"/><axis xyz="0 -1 0"/>
  <limit lower="0" upper="0.04" effort="5" velocity="1"/>
  <mimic joint="finger_a_joint"/></joint>
</robot>"""


def description_package(root: Path, name: str = 'zoo_description',
                        mesh: bool = True) -> Path:
    """A package directory ``root/name`` with package.xml, urdf/zoo.urdf and a mesh."""
    package = root / name
    (package / 'urdf').mkdir(parents=True)
    (package / 'package.xml').write_text(f'<package format="3"><name>{name}</name></package>')
    if mesh:
        write_stl(package / 'meshes' / 'link.stl')
    (package / 'urdf' / 'zoo.urdf').write_text(urdf(f'package://{name}/meshes/link.stl'))
    return package


def ament_prefix(tmp_path: Path) -> tuple[Path, Path]:
    """An install prefix in the ament index layout holding the description package."""
    prefix = tmp_path / 'install'
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    index.mkdir(parents=True)
    (index / 'zoo_description').write_text('')
    return prefix, description_package(prefix / 'share')


def mesh_geoms(plant: MujocoPlant) -> int:
    return int(np.sum(plant.mj_model.geom_type == int(mujoco.mjtGeom.mjGEOM_MESH)))


def test_package_meshes_through_the_ament_index(tmp_path: Path, monkeypatch) -> None:
    prefix, package = ament_prefix(tmp_path)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(prefix))
    monkeypatch.delenv('ROS_PACKAGE_PATH', raising=False)
    plant = urdf_plant(package / 'urdf' / 'zoo.urdf')
    assert mesh_geoms(plant) == 2                     # the collision meshes of both links
    assert plant.joint_names == ('joint1', 'joint2')  # the mimic gripper left alone
    assert plant.effort_limit.tolist() == [80.0, 40.0]  # URDF <limit effort>
    # MuJoCo's URDF default timestep (2 ms) at L = 1 ms
    assert plant.mj_model.opt.timestep == 0.001
    notes = '\n'.join(plant.notes)
    assert 'meshes (all): 1 loaded' in notes
    assert 'finger_a_joint (tied by a joint equality' in notes
    assert 'finger_b_joint (tied by a joint equality' in notes


def test_package_meshes_through_ros_package_path_and_the_parameter(tmp_path: Path,
                                                                  monkeypatch) -> None:
    monkeypatch.delenv('AMENT_PREFIX_PATH', raising=False)
    package = description_package(tmp_path / 'src')
    monkeypatch.setenv('ROS_PACKAGE_PATH', str(tmp_path / 'src'))
    assert mesh_geoms(urdf_plant(package / 'urdf' / 'zoo.urdf')) == 2
    monkeypatch.delenv('ROS_PACKAGE_PATH')
    with pytest.raises(ValueError) as info:
        urdf_plant(package / 'urdf' / 'zoo.urdf')
    message = str(info.value)
    assert "package 'zoo_description'" in message and 'mujoco.package_paths' in message
    assert 'package://zoo_description/meshes/link.stl' in message
    elsewhere = tmp_path / 'vendor' / 'zoo'             # the parameter: any directory name
    elsewhere.parent.mkdir()
    package.rename(elsewhere)
    plant = urdf_plant(elsewhere / 'urdf' / 'zoo.urdf',
                       **{'mujoco.package_paths': [f'zoo_description={elsewhere}']})
    assert mesh_geoms(plant) == 2
    with pytest.raises(ValueError, match="mujoco.package_paths: 'zoo_description' must be"):
        urdf_plant(elsewhere / 'urdf' / 'zoo.urdf',
                   **{'mujoco.package_paths': ['zoo_description']})


def test_relative_mesh_paths_are_relative_to_the_model_file(tmp_path: Path,
                                                           monkeypatch) -> None:
    robot = tmp_path / 'robot'
    write_stl(robot / 'meshes' / 'link.stl')
    (robot / 'zoo.urdf').write_text(urdf('meshes/link.stl'))
    monkeypatch.chdir(tmp_path)                         # not the model's directory
    assert mesh_geoms(urdf_plant(robot / 'zoo.urdf')) == 2


def test_a_missing_mesh_is_named_and_meshes_skip_loads_the_dynamics(tmp_path: Path,
                                                                   monkeypatch) -> None:
    prefix, package = ament_prefix(tmp_path)
    monkeypatch.setenv('AMENT_PREFIX_PATH', str(prefix))
    model = package / 'urdf' / 'zoo.urdf'
    full = urdf_plant(model)
    (package / 'meshes' / 'link.stl').unlink()
    with pytest.raises(ValueError) as info:
        urdf_plant(model)
    message = str(info.value)
    assert 'zoo.urdf' in message and 'mesh file not found' in message
    assert 'package://zoo_description/meshes/link.stl' in message
    assert 'mujoco.meshes: collision_only|skip' in message
    bare = urdf_plant(model, **{'mujoco.meshes': 'skip'})
    assert mesh_geoms(bare) == 0
    assert 'meshes (skip): 2 mesh geoms and all meshes dropped' in '\n'.join(bare.notes)
    for q in ([0.3, -0.5], [1.2, 0.7]):                 # the same dynamics from <inertial>
        assert np.allclose(bare.mass_matrix(q), full.mass_matrix(q), rtol=1e-12, atol=0)
        assert np.allclose(bare.holding_effort(q), full.holding_effort(q), rtol=1e-12,
                           atol=1e-12)
    # a body whose mass would have come from the dropped mesh is refused, by name
    model.write_text(urdf('package://zoo_description/meshes/link.stl', link2_inertial=False))
    with pytest.raises(ValueError, match=r"body 'link2' has no <inertial>"):
        urdf_plant(model, **{'mujoco.meshes': 'skip'})


def test_collision_only_drops_visual_meshes_of_an_mjcf(tmp_path: Path) -> None:
    write_stl(tmp_path / 'assets' / 'link.stl')
    text = (MODELS / 'zoo_arm.xml').read_text()
    text = text.replace('<worldbody>', '<asset><mesh name="link_visual" file="missing.stl"/>'
                        '<mesh name="link" file="link.stl"/></asset><worldbody>')
    text = text.replace('<compiler ', '<compiler meshdir="assets" ')
    text = text.replace(
        '<geom type="capsule" fromto="0 0 0 0.4 0 0" size="0.03" contype="0" '
        'conaffinity="0"/>',
        '<geom type="mesh" mesh="link_visual" contype="0" conaffinity="0"/>'
        '<geom type="mesh" mesh="link"/>')
    path = tmp_path / 'meshes_arm.xml'
    path.write_text(text)
    with pytest.raises(ValueError, match=r"mesh file not found: 'link_visual'.*missing\.stl"):
        zoo(**{'mujoco.model': str(path)})
    plant = zoo(**{'mujoco.model': str(path), 'mujoco.meshes': 'collision_only'})
    assert mesh_geoms(plant) == 1
    assert plant.joint_names == ('shoulder', 'elbow')


def test_partial_periods_step_a_shorter_last_timestep() -> None:
    """A realtime plant steps parts of a period (each command from its arrival): whole
    timesteps, then one shorter step; the same as MuJoCo stepped so by hand."""
    plant = zoo(**{'mujoco.substeps': 4})                      # 0.25 ms
    model = plant.mj_model
    hold = plant.holding_effort([0.2, -0.3])
    plant.reset([0.2, -0.3])
    data = mujoco.MjData(model)
    data.qpos[:] = plant.data.qpos
    mujoco.mj_forward(model, data)
    effort = hold + [1.0, -0.5]
    plant.step(effort, 0.0006)                                  # 2 × 0.25 ms + 0.1 ms
    data.qfrc_applied[:2] = effort
    mujoco.mj_step(model, data, nstep=2)
    model.opt.timestep = 0.0006 - 2 * 0.00025
    mujoco.mj_step(model, data)
    model.opt.timestep = 0.00025
    assert np.array_equal(plant.data.qpos, data.qpos)
    assert plant.mj_model.opt.timestep == 0.00025              # restored
    with pytest.raises(ValueError, match='timesteps'):
        plant.substeps(0.0006)
