"""The MuJoCo plant's parameters: the load options they give, the start position check."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from tdc_control.params import ConfigError
from tdc_plant_sim.mujoco_model import LoadOptions
from tdc_plant_sim.mujoco_params import check_start, load_options

LIMITED = """<mujoco><compiler angle="radian"/><worldbody>
<body name="l1"><joint name="a" axis="0 1 0" range="-1 1" limited="true"/>
<geom size="0.1" mass="1"/>
<body name="l2" pos="0.5 0 0"><joint name="b" axis="0 1 0"/><geom size="0.1" mass="1"/>
</body></body></worldbody></mujoco>"""


def test_load_options_defaults_and_values() -> None:
    assert load_options({}) == LoadOptions()
    options = load_options({'mujoco.exclude_joints': ['finger_*'], 'mujoco.actuators': 'motor',
                            'mujoco.meshes': 'skip', 'mujoco.free_joints': 'fix',
                            'mujoco.package_paths': ['robot=/opt/robot'],
                            'sample_period': 0.001, 'mujoco.substeps': 2})
    assert options == LoadOptions(exclude_joints=('finger_*',), actuators='motor',
                                  meshes='skip', free_joints='fix',
                                  package_paths={'robot': '/opt/robot'}, sample_period=0.001,
                                  substeps=2)


@pytest.mark.parametrize('params, message', [
    ({'mujoco.substeps': True}, r'mujoco.substeps: True must be an integer >= 0'),
    ({'mujoco.exclude_joints': 'finger_*'}, r'mujoco.exclude_joints: .* list of patterns'),
    ({'mujoco.actuators': 'servo'}, r"mujoco.actuators: 'servo' is not one of torque, motor"),
    ({'mujoco.package_paths': ['robot']}, r"mujoco.package_paths: 'robot' must be NAME=DIR"),
    ({'sample_period': float('inf')}, r'sample_period: inf must be finite'),
])
def test_load_options_refuse_bad_values_by_name(params: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        load_options(params)


def test_a_start_outside_a_limited_range_is_refused_when_given_noted_when_qpos0() -> None:
    m = mujoco.MjModel.from_xml_string(LIMITED)
    ids, names = np.array([0, 1]), ('a', 'b')
    assert check_start(m, ids, names, np.array([0.5, 5.0]), True) == ()   # b: unlimited
    with pytest.raises(ConfigError, match=r'initial_position: \[2.0, 0.0\] has a = 2 outside '
                       r"\[-1, 1\]; expected within each joint's range"):
        check_start(m, ids, names, np.array([2.0, 0.0]), True)
    assert check_start(m, ids, names, np.array([2.0, 0.0]), False) == (
        "initial position: the model's qpos0 has a = 2 outside [-1, 1] (its range): the "
        'joint limit pushes it in at the start; set initial_position',)
