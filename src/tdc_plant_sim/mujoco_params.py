"""The parameters of the ``mujoco`` plant: their specs, the model file they name and the
load options they give (what :meth:`MujocoPlant.from_params
<tdc_plant_sim.mujoco_plant.MujocoPlant.from_params>` reads), and the check of the start
position against the model's joint ranges.
"""

from __future__ import annotations

import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from tdc_control.params import ConfigError, ParamSpec, check_choice, finite_float
from tdc_plant_sim.mujoco_model import (
    ACTUATOR_MODES,
    FREE_JOINT_MODES,
    MESH_MODES,
    LoadOptions,
    parse_package_paths,
)

Array = np.ndarray

PACKAGE = 'tdc_control'

MUJOCO_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('mujoco.model', '', 'string',
              'MJCF or URDF model file; a relative path is resolved against the '
              'package config/ directory (e.g. models/arm6.xml).', read_only=True),
    ParamSpec('joints', [], 'string_array',
              "Controlled joints by name, in the controller's order; empty: every hinge "
              'and slide joint not tied by an equality (mimic) nor excluded.',
              read_only=True),
    ParamSpec('mujoco.exclude_joints', [], 'string_array',
              'With joints empty: joint name patterns (fnmatch) left to the model, e.g. '
              'finger_*.', read_only=True),
    ParamSpec('mujoco.actuators', 'torque', 'string',
              "The model's actuators on controlled joints: torque (disable them; effort "
              'as joint torque within their force range), motor (drive through motor '
              'actuators; refuse servos) or error (refuse any).', read_only=True,
              choices=ACTUATOR_MODES),
    ParamSpec('mujoco.substeps', 0, 'integer',
              "MuJoCo steps per control period; 0: the model's timestep if it divides "
              'sample_period, else the nearest finer one that does.', min_value=0,
              read_only=True),
    ParamSpec('mujoco.meshes', 'all', 'string',
              'all (a missing mesh is an error), collision_only (drop visual meshes) or '
              "skip (dynamics only, from each body's <inertial>).", read_only=True,
              choices=MESH_MODES),
    ParamSpec('mujoco.free_joints', 'error', 'string',
              'Free and ball joints on a body that carries controlled joints (a floating '
              'base): error (refuse them) or fix (weld the body to its parent at its '
              'initial pose); the others (loose objects) are left as they are.',
              read_only=True, choices=FREE_JOINT_MODES),
    ParamSpec('mujoco.package_paths', [], 'string_array',
              'NAME=DIR entries for package://NAME/ (before the ament index and '
              'ROS_PACKAGE_PATH).', read_only=True),
    ParamSpec('mujoco.payload_body', '', 'string',
              'Body whose mass is the payload (empty: none); a moving link (a body with '
              'a joint, e.g. the flange link of a zoo model) carries it instead.',
              read_only=True),
    ParamSpec('mujoco.payload_mass', -1.0, 'double',
              "Mass of the payload body (kg; the body's inertia scales with it), or on a "
              "moving link the payload added to the link's own mass at its centre of "
              'mass; negative: as in the model. Changeable at run time.'),
    ParamSpec('initial_position', [], 'double_array',
              "θ(0) per controlled joint (rad); empty: the model's qpos0."),
)


def package_config_dir() -> Path:
    """The package's ``config/`` directory (source tree first, then the install share)."""
    source = Path(__file__).resolve().parents[2] / 'config'
    if (source / 'models').is_dir():
        return source
    try:
        from ament_index_python.packages import get_package_share_directory
        return Path(get_package_share_directory(PACKAGE)) / 'config'
    except Exception:      # no ament index (pip install): the data_files prefix
        return Path(sys.prefix) / 'share' / PACKAGE / 'config'


def resolve_model_path(value: Any) -> Path:
    """``mujoco.model`` as a path: absolute as given, relative against the config dir."""
    if not isinstance(value, str) or not value:
        raise ValueError(f'mujoco.model: {value!r} must name an MJCF or URDF file')
    path = Path(value).expanduser()
    return path if path.is_absolute() else package_config_dir() / path


def load_options(params: Mapping[str, Any]) -> LoadOptions:
    """The load options of flat parameters ``params`` (``mujoco.*`` and ``sample_period``;
    ``joints`` is the plant's); missing ones take defaults."""
    period = params.get('sample_period')
    substeps = params.get('mujoco.substeps', 0)
    if isinstance(substeps, bool) or not isinstance(substeps, int):
        raise ValueError(f'mujoco.substeps: {substeps!r} must be an integer >= 0')
    exclude = params.get('mujoco.exclude_joints', []) or []
    if isinstance(exclude, str) or not all(isinstance(p, str) for p in exclude):
        raise ValueError(f'mujoco.exclude_joints: {exclude!r} must be a list of patterns')
    return LoadOptions(
        exclude_joints=tuple(exclude),
        actuators=check_choice('mujoco.actuators', params.get('mujoco.actuators', 'torque'),
                               ACTUATOR_MODES),
        meshes=check_choice('mujoco.meshes', params.get('mujoco.meshes', 'all'), MESH_MODES),
        free_joints=check_choice('mujoco.free_joints',
                                 params.get('mujoco.free_joints', 'error'), FREE_JOINT_MODES),
        package_paths=parse_package_paths(params.get('mujoco.package_paths', []) or []),
        sample_period=None if period is None else finite_float('sample_period', period),
        substeps=substeps)


def check_start(model: Any, joint_ids: Array, joint_names: tuple[str, ...], start: Array,
                given: bool) -> tuple[str, ...]:
    """A start outside a limited joint's range: refused when given (``initial_position``),
    a note (returned) when it is the model's qpos0 (zoo models ship some: the limit then
    pushes the joint in); no note when every joint starts within its range."""
    lower, upper = model.jnt_range[joint_ids].T
    outside = [f'{name} = {q:g} outside [{lo:g}, {hi:g}]' for name, q, lo, hi, limited
               in zip(joint_names, start, lower, upper, model.jnt_limited[joint_ids])
               if limited and not lo <= q <= hi]
    if not outside:
        return ()
    if given:
        raise ConfigError(f'initial_position: {start.tolist()!r} has {"; ".join(outside)}; '
                          "expected within each joint's range")
    return (f"initial position: the model's qpos0 has {'; '.join(outside)} (its "
            'range): the joint limit pushes it in at the start; set '
            'initial_position',)
