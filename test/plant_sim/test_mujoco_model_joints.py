"""Which joints the ``mujoco`` plant controls in models with closed kinematic loops (a
gripper's four-bar linkage closed by ``<connect>``, a chain welded to the world) and with
free or ball joints (a floating base, a loose object), on small MJCF models written here."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mujoco
import numpy as np
import pytest
from support.mujoco_models import ZOO_CONTROLLER
from support.mujoco_models import urdf_plant as load  # any model file, MJCF too

import tdc_control.sim.simulate
from tdc_control.params import ConfigError
from tdc_control.sim.simulate import simulate
from tdc_plant_sim.mujoco_model import LoadOptions
from tdc_plant_sim.mujoco_plant import MujocoPlant

# A 3-joint arm whose hand carries a parallelogram (four-bar) gripper: crank and rocker
# hinge on the palm, the coupler hinges on the crank and is pinned to the rocker's tip by a
# connect equality. Its three joints move together or not at all.
LINKAGE_ARM = """<mujoco model="linkage_arm">
<option timestep="0.001"/>
<worldbody><body name="base" pos="0 0 0.5">
 <body name="l1"><joint name="j1" axis="0 0 1" damping="0.5"/>
  <inertial pos="0 0 0.05" mass="1" diaginertia="0.01 0.01 0.01"/>
  <body name="l2" pos="0 0 0.1"><joint name="j2" axis="0 1 0" damping="0.5"/>
   <inertial pos="0.15 0 0" mass="1" diaginertia="0.005 0.01 0.01"/>
   <body name="l3" pos="0.3 0 0"><joint name="j3" axis="0 1 0" damping="0.3"/>
    <inertial pos="0.1 0 0" mass="0.5" diaginertia="0.002 0.005 0.005"/>
    <body name="palm" pos="0.2 0 0">
     <inertial pos="0 0 0" mass="0.2" diaginertia="1e-4 1e-4 1e-4"/>
     <body name="crank"><joint name="crank_joint" axis="0 1 0" damping="0.01"/>
      <inertial pos="0 0 -0.02" mass="0.02" diaginertia="1e-6 1e-6 1e-6"/>
      <body name="coupler" pos="0 0 -0.04"><joint name="coupler_joint" axis="0 1 0"/>
       <inertial pos="0.015 0 0" mass="0.02" diaginertia="1e-6 1e-6 1e-6"/>
      </body>
     </body>
     <body name="rocker" pos="0.03 0 0"><joint name="rocker_joint" axis="0 1 0"/>
      <inertial pos="0 0 -0.02" mass="0.02" diaginertia="1e-6 1e-6 1e-6"/>
     </body>
    </body>
   </body>
  </body>
 </body>
</body></worldbody>
<equality><connect body1="coupler" body2="rocker" anchor="0.03 0 0"/></equality>
</mujoco>"""

# A 2-joint arm beside two passive chains closed to the world: one welded (body to the
# world), one pinned by a connect between a site on it and a site on the world.
WELDED = """<mujoco model="welded">
<option timestep="0.001"/>
<worldbody><site name="anchor" pos="0.5 0 0.2"/>
 <body name="l1" pos="0 0 0.5"><joint name="j1" axis="0 1 0"/>
  <inertial pos="0.2 0 0" mass="1" diaginertia="0.01 0.01 0.01"/>
  <body name="l2" pos="0.4 0 0"><joint name="j2" axis="0 1 0"/>
   <inertial pos="0.1 0 0" mass="0.5" diaginertia="0.005 0.005 0.005"/></body></body>
 <body name="s1" pos="1 0 0"><joint name="p1" axis="0 1 0"/>
  <inertial pos="0 0 0.1" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/>
  <body name="s2" pos="0 0 0.2"><joint name="p2" axis="0 1 0"/>
   <inertial pos="0 0 0.1" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/></body></body>
 <body name="q1" pos="0.5 0 0"><joint name="q" type="slide" axis="0 0 1"/>
  <inertial pos="0 0 0" mass="0.1" diaginertia="1e-4 1e-4 1e-4"/>
  <site name="qtip" pos="0 0 0.2"/></body>
</worldbody>
<equality><weld body1="s2"/><connect site1="qtip" site2="anchor"/></equality>
</mujoco>"""

# The zoo arm's two links (test/models/zoo_arm.xml, so ZOO_CONTROLLER's gains fit) on a base
# that floats (a free joint), beside a ball on a free joint of its own; a keyframe for all.
FLOATING = """<mujoco model="floating">
<option timestep="0.001" gravity="0 0 -9.81" integrator="implicitfast"/>
<worldbody>
 <body name="base" pos="0 0 0.5"><freejoint name="base_free"/>
  <inertial pos="0 0 0" mass="3" diaginertia="0.01 0.01 0.01"/>
  <body name="link1"><joint name="shoulder" axis="0 1 0" range="-3 3" damping="0.5"/>
   <inertial pos="0.2 0 0" mass="2" diaginertia="0.01 0.03 0.03"/>
   <body name="link2" pos="0.4 0 0"><joint name="elbow" axis="0 1 0" range="-2.5 2.5"
     damping="0.3"/>
    <inertial pos="0.15 0 0" mass="1" diaginertia="0.005 0.01 0.01"/></body></body></body>
 <body name="ball" pos="1 0 1"><freejoint name="ball_free"/>
  <geom type="sphere" size="0.05" mass="0.1"/></body>
</worldbody>
<keyframe><key name="home" qpos="0 0 0.5 1 0 0 0  0.3 -0.2  1 0 1 1 0 0 0"/></keyframe>
</mujoco>"""


def write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def notes(plant: MujocoPlant) -> str:
    return '\n'.join(plant.notes)


def body_of(plant: MujocoPlant, name: str) -> int:
    return int(mujoco.mj_name2id(plant.mj_model, mujoco.mjtObj.mjOBJ_BODY, name))


# ------------------------------------------------------------------ closed linkages
def test_a_linkage_gripper_is_left_alone_saying_why(tmp_path: Path) -> None:
    plant = load(write(tmp_path, 'linkage.xml', LINKAGE_ARM))
    assert plant.joint_names == ('j1', 'j2', 'j3')
    text = notes(plant)
    why = 'in a closed linkage (equality connect coupler–rocker)'
    # the coupler, the crank it hangs from, the rocker: the path between the two bodies
    for joint in ('crank_joint', 'coupler_joint', 'rocker_joint'):
        assert f'{joint} ({why})' in text
    # the arm joints above the common ancestor (the palm) are not in the loop
    assert 'j3 (' not in text
    # it runs: the held arm stays put, the linkage stays closed
    plant.reset([0.0, 0.3, -0.2])
    for _ in range(200):
        plant.step(plant.holding_effort([0.0, 0.3, -0.2]), 0.001)
    assert np.allclose(plant.measure().position, [0.0, 0.3, -0.2], atol=0.02)
    d, m = plant.data, plant.mj_model
    tip = d.xpos[body_of(plant, 'coupler')] + d.xmat[body_of(plant, 'coupler')].reshape(
        3, 3) @ np.array([0.03, 0.0, 0.0])
    rocker = body_of(plant, 'rocker')
    rocker_tip = d.xpos[rocker] + d.xmat[rocker].reshape(3, 3) @ np.array([0.0, 0.0, -0.04])
    assert np.linalg.norm(tip - rocker_tip) < 1e-3
    assert m.neq == 1


def test_linkage_joints_named_in_joints_are_taken(tmp_path: Path) -> None:
    # as for a mimic: joints listed by the user are taken as given
    path = write(tmp_path, 'linkage.xml', LINKAGE_ARM)
    plant = load(path, joints=['j1', 'j2', 'j3', 'crank_joint'])
    assert plant.joint_names == ('j1', 'j2', 'j3', 'crank_joint')
    assert 'joints left alone: coupler_joint (not in joints), rocker_joint (not in joints)' in (
        notes(plant))
    # exclude_joints adds its reason to the loop's
    plant = load(path, **{'mujoco.exclude_joints': ['crank*']})
    assert ('crank_joint (in a closed linkage (equality connect coupler–rocker); '
            'mujoco.exclude_joints)') in notes(plant)


def test_an_inactive_equality_closes_no_loop(tmp_path: Path) -> None:
    text = LINKAGE_ARM.replace('anchor="0.03 0 0"/>', 'anchor="0.03 0 0" active="false"/>')
    plant = load(write(tmp_path, 'open.xml', text))
    assert plant.joint_names == ('j1', 'j2', 'j3', 'crank_joint', 'coupler_joint',
                                 'rocker_joint')


def test_chains_welded_or_connected_to_the_world_are_left_alone(tmp_path: Path) -> None:
    plant = load(write(tmp_path, 'welded.xml', WELDED))
    assert plant.joint_names == ('j1', 'j2')
    text = notes(plant)
    # a weld to the world: every joint from the body up to the world
    assert 'p1 (in a closed linkage (equality weld s2–world))' in text
    assert 'p2 (in a closed linkage (equality weld s2–world))' in text
    # a connect between sites: the sites' bodies
    assert 'q (in a closed linkage (equality connect qtip–anchor))' in text
    # the arm's own tip welded to the world leaves nothing to control, said so
    arm_welded = WELDED.replace('<weld body1="s2"/>', '<weld body1="s2"/><weld body1="l2"/>')
    with pytest.raises(ConfigError) as info:
        load(write(tmp_path, 'arm_welded.xml', arm_welded))
    message = str(info.value)
    assert 'no joint to control' in message and 'name them in joints' in message
    assert 'j1: in a closed linkage (equality weld l2–world)' in message


# ------------------------------------------------------------------ free and ball joints
def test_a_floating_base_is_refused_naming_joint_and_body(tmp_path: Path) -> None:
    path = write(tmp_path, 'floating.xml', FLOATING)
    for params in ({}, {'joints': ['elbow']}):              # named joints too
        with pytest.raises(ConfigError) as info:
            load(path, **params)
        message = str(info.value)
        assert "mujoco.free_joints: 'error'" in message and 'floating.xml' in message
        assert "free joint 'base_free' on body 'base'" in message
        assert 'mujoco.free_joints: fix' in message
        assert 'ball_free' not in message                  # the loose ball is no problem
    # a ball joint carrying the arm: the same
    ball = FLOATING.replace('<freejoint name="base_free"/>', '<joint name="base_ball" '
                            'type="ball"/>').replace('0 0 0.5 1 0 0 0  ', '1 0 0 0  ')
    with pytest.raises(ConfigError, match="ball joint 'base_ball' on body 'base'"):
        load(write(tmp_path, 'ball.xml', ball))
    with pytest.raises(ValueError, match="mujoco.free_joints: 'weld' must be one of error, fix"):
        MujocoPlant(path, options=LoadOptions(free_joints='weld'))


def test_fix_welds_the_base_and_the_held_arm_runs(tmp_path: Path,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    path = write(tmp_path, 'floating.xml', FLOATING)
    plant = MujocoPlant(path, options=LoadOptions(free_joints='fix', sample_period=0.001))
    assert plant.joint_names == ('shoulder', 'elbow')
    text = notes(plant)
    assert "free joints (fix): removed free joint 'base_free' on body 'base'" in text
    assert "free joint 'ball_free' on body 'ball'" in text.split('left as they are: ')[1]
    m = plant.mj_model
    assert m.njnt == 3 and m.nq == 2 + 7                     # the ball's free joint is kept
    assert m.key_qpos[0].tolist() == [0.3, -0.2, 1, 0, 1, 1, 0, 0, 0]   # keyframe follows
    base = body_of(plant, 'base')
    before = plant.data.xpos[base].copy()
    assert before.tolist() == [0.0, 0.0, 0.5]

    def built(params: Any) -> MujocoPlant:       # this plant, to look at its base after
        return plant
    monkeypatch.setattr(tdc_control.sim.simulate, 'build_plant', built)
    hold = {**ZOO_CONTROLLER, 'reference.generator': 'hold', 'reference.offset': [0.0]}
    result = simulate(hold, {'model': 'mujoco', 'sample_period': 0.001}, 0.3)
    assert not result.diverged
    assert np.abs(result.error).max() < 0.01                 # the arm is held
    assert np.array_equal(plant.data.xpos[base], before)     # the base stays put
    assert plant.data.xpos[body_of(plant, 'ball')][2] < 0.9  # the ball still falls
    # as shipped, the same torques would have let the base fall
    shipped = mujoco.MjModel.from_xml_string(FLOATING)
    data = mujoco.MjData(shipped)
    mujoco.mj_step(shipped, data, nstep=300)
    assert data.xpos[1][2] < 0.3


def test_fix_removes_what_acted_on_or_measured_the_removed_joint(tmp_path: Path) -> None:
    """A motor on the base's free joint and a sensor of its velocity would not compile
    without the joint: ``fix`` removes them with it and says so; the arm's own motor and
    sensors stay (the motor disabled as ever with actuators: torque)."""
    model = FLOATING.replace('</worldbody>', """</worldbody>
<actuator><motor name="lift" joint="base_free" gear="0 0 1 0 0 0"/>
 <motor name="shoulder_motor" joint="shoulder"/></actuator>
<sensor><jointvel name="shoulder_speed" joint="shoulder"/>
 <framepos name="base_pos" objtype="body" objname="base"/></sensor>""")
    mujoco.MjModel.from_xml_string(model)                   # a valid model as written
    path = write(tmp_path, 'floating_driven.xml', model)
    plant = MujocoPlant(path, options=LoadOptions(free_joints='fix', actuators='torque',
                                                  sample_period=0.001))
    text = notes(plant)
    assert "with them actuator 'lift', which acted on or measured them" in text
    assert "disabled 'shoulder_motor' (motor on shoulder)" in text
    m = plant.mj_model
    assert m.nu == 0 and m.nsensor == 2
    assert plant.joint_names == ('shoulder', 'elbow')
    # a ball joint's sensor, likewise
    ball = FLOATING.replace('<freejoint name="base_free"/>',
                            '<joint name="base_ball" type="ball"/>').replace(
        '0 0 0.5 1 0 0 0  0.3', '1 0 0 0  0.3').replace('</worldbody>', """</worldbody>
<sensor><ballangvel name="tilt_rate" joint="base_ball"/></sensor>""")
    mujoco.MjModel.from_xml_string(ball)
    plant = MujocoPlant(write(tmp_path, 'ball_sensed.xml', ball),
                        options=LoadOptions(free_joints='fix', sample_period=0.001))
    assert "with them sensor 'tilt_rate'" in notes(plant) and plant.mj_model.nsensor == 0


def test_free_joints_is_a_plant_parameter(tmp_path: Path) -> None:
    path = write(tmp_path, 'floating.xml', FLOATING)
    plant = load(path, **{'mujoco.free_joints': 'fix'})
    assert plant.joint_names == ('shoulder', 'elbow') and plant.mj_model.nq == 9
    with pytest.raises(ConfigError, match="mujoco.free_joints: 'weld' is not one of error, fix"):
        load(path, **{'mujoco.free_joints': 'weld'})


def test_a_free_object_in_the_scene_is_left_as_it_is(tmp_path: Path) -> None:
    fixed = FLOATING.replace('<freejoint name="base_free"/>', '').replace(
        '0 0 0.5 1 0 0 0  ', '')
    plant = load(write(tmp_path, 'scene.xml', fixed))
    assert plant.joint_names == ('shoulder', 'elbow')
    assert ("free/ball joints left as they are: free joint 'ball_free' on body 'ball' "
            '(they carry no controlled joint, e.g. loose objects)') in notes(plant)
    assert plant.mj_model.nq == 2 + 7
    ball = body_of(plant, 'ball')
    plant.reset([0.0, 0.0])
    for _ in range(200):
        plant.step(plant.holding_effort([0.0, 0.0]), 0.001)
    assert plant.data.xpos[ball][2] < 0.9                    # it falls, as in the model
