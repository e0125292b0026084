"""A plant backed by the MuJoCo physics engine, for any MJCF or URDF model (000-eq. 1).

``mujoco.model`` names the model file. An absolute path is used as it is; a relative one is
resolved against the package's ``config/`` directory (the source tree's ``config/`` in a
checkout or editable install, else ``share/tdc_control/config``), so params files can say
``mujoco.model: models/arm6.xml`` wherever they are run from.

How a manufacturer's model is loaded (meshes and ``package://``, which joints are controlled,
what happens to the model's actuators, the time step) is :mod:`tdc_plant_sim.mujoco_model`;
each choice is a line of :attr:`MujocoPlant.notes` (the plant node and ``tdc sim`` print
them).

- Joints are matched by name (``joints``); joints the model does not have are a ValueError
  naming the file and the joints.
- Effort goes in as joint torque (``qfrc_applied``, clamped to the drive's range), or with
  ``mujoco.actuators: motor`` to the joint's motor actuator (ctrl = τ / gear). The measured
  effort is what MuJoCo applied to the joint (``qfrc_actuator + qfrc_applied``).
- Friction is the model's: ``frictionloss`` (Coulomb, a constraint in MuJoCo's solver) and
  ``damping`` (viscous); ``armature`` adds the reflected rotor inertia to M(θ).
- The payload is a body's mass (``mujoco.payload_body``, ``mujoco.payload_mass``); it can
  change at run time; the body's inertia scales with it (same radius of gyration; a body
  of zero mass in the model stays a point mass). A body with a joint of its own (a moving
  link, e.g. a zoo model's flange link) keeps its mass and inertia and carries the payload
  on top, a point mass at its centre of mass.
- Deterministic: the same inputs from ``reset`` on give the same outputs, bit for bit.

``mujoco`` is imported when a plant is built, so the rest of ``tdc_plant_sim`` works without it.
"""

from __future__ import annotations

import copy
import math
import sys
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from tdc_control.params import (
    ConfigError,
    ParamSpec,
    check_choice,
    finite_float,
    positive_float,
)
from tdc_plant_sim.mujoco_model import (
    ACTUATOR_MODES,
    FREE_JOINT_MODES,
    MESH_MODES,
    PERIOD_TOLERANCE,
    LoadOptions,
    import_mujoco,
    load_model,
    parse_package_paths,
)
from tdc_plant_sim.plant import Array, Measurement, Plant, joint_names_from

PACKAGE = 'tdc_control'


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


def _index(indices: Array) -> Array | slice:
    """``indices`` as a slice when they are consecutive and ascending, else as they are."""
    if indices.size and np.array_equal(indices, np.arange(indices[0], indices[0] + indices.size)):
        return slice(int(indices[0]), int(indices[0]) + int(indices.size))
    return indices


class MujocoPlant(Plant):
    """A MuJoCo model stepped at MuJoCo's timestep inside each control period."""

    model = 'mujoco'
    SPECS = (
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
    RUNTIME_PARAMS = ('mujoco.payload_mass',)

    def __init__(self, model_path: Path, joint_names: tuple[str, ...] = (),
                 payload_body: str = '', payload_mass: float | None = None,
                 initial_position: Any = None, options: LoadOptions | None = None) -> None:
        mujoco = import_mujoco()
        self._mj = mujoco
        self.model_path = Path(model_path)
        options = options or LoadOptions()
        if joint_names:
            options = replace(options, joints=tuple(joint_names))
        loaded = load_model(self.model_path, options)
        self.notes: tuple[str, ...] = tuple(loaded.notes)
        self._model = m = loaded.model
        self.joint_names = loaded.joint_names
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name) for name in self.joint_names]
        self._qpos = np.array([m.jnt_qposadr[j] for j in ids])
        self._dofs = np.array([m.jnt_dofadr[j] for j in ids])
        self._joint_ids = np.array(ids)
        self._by_motor = np.flatnonzero(loaded.motor_actuator >= 0)
        self._by_force = np.flatnonzero(loaded.motor_actuator < 0)
        self._motor_ids = loaded.motor_actuator[self._by_motor]
        self._motor_scale = loaded.motor_scale[self._by_motor]
        self._torque_lower = loaded.effort_lower[self._by_force]
        self._torque_upper = loaded.effort_upper[self._by_force]
        self._limit_lower, self._limit_upper = loaded.effort_lower, loaded.effort_upper
        # The indices the per-period path reads and writes, as slices where contiguous (the
        # usual serial arm): a slice of MjData's arrays costs a fraction of a fancy index.
        self._qpos_index = _index(self._qpos)
        self._dof_index = _index(self._dofs)
        self._force_index = _index(self._dofs[self._by_force])
        self._all_by_force = self._by_force.size == self.n_joints
        self._periods: dict[float, tuple[int, float]] = {}
        self._payload_body = self._body_id(payload_body) if payload_body else -1
        self._payload_mass0 = 0.0
        self._payload_inertia0 = np.zeros(3)
        # A body with a joint of its own is a link the arm moves (a zoo model's flange
        # link): the payload is carried by it, added to its mass. A body without one (a
        # tool or payload body fixed to the flange) is the payload: its mass is replaced.
        self._payload_on_link = bool(self._payload_body >= 0
                                     and m.body_jntnum[self._payload_body] > 0)
        if self._payload_body >= 0:
            self._payload_mass0 = float(m.body_mass[self._payload_body])
            self._payload_inertia0 = m.body_inertia[self._payload_body].copy()
            if self._payload_on_link:
                self.notes += (f'payload: body {payload_body!r} is a moving link (mass '
                               f'{self._payload_mass0:g} kg): mujoco.payload_mass is added to '
                               'it, at its centre of mass',)
        self._data = mujoco.MjData(m)
        self._scratch = mujoco.MjData(m)
        if payload_mass is not None:
            self._set_payload_mass(payload_mass)
        self._effort = np.zeros(self.n_joints)
        given = not (initial_position is None or np.size(initial_position) == 0)
        start = (self._position('initial_position', initial_position) if given
                 else m.qpos0[self._qpos])
        self._check_start(start, given)
        self.reset(start)

    def _check_start(self, start: Array, given: bool) -> None:
        """A start outside a limited joint's range: refused when given, a note when it is
        the model's qpos0 (zoo models ship some: the limit then pushes the joint in)."""
        m = self._model
        lower, upper = m.jnt_range[self._joint_ids].T
        outside = [f'{name} = {q:g} outside [{lo:g}, {hi:g}]' for name, q, lo, hi, limited
                   in zip(self.joint_names, start, lower, upper, m.jnt_limited[self._joint_ids])
                   if limited and not lo <= q <= hi]
        if not outside:
            return
        if given:
            raise ConfigError(f'initial_position: {start.tolist()!r} has {"; ".join(outside)}; '
                              "expected within each joint's range")
        self.notes += (f"initial position: the model's qpos0 has {'; '.join(outside)} (its "
                       'range): the joint limit pushes it in at the start; set '
                       'initial_position',)

    def __deepcopy__(self, memo: dict[int, Any]) -> MujocoPlant:
        """A copy with its own model and data (how a run-time change is tried before it is
        applied: ``tdc sim --event``, the plant node's parameter check); the ``mujoco``
        module it holds is shared (a module cannot be copied)."""
        twin = type(self).__new__(type(self))
        memo[id(self)] = twin
        for name, value in self.__dict__.items():
            twin.__dict__[name] = value if name == '_mj' else copy.deepcopy(value, memo)
        return twin

    # ------------------------------------------------------------------ construction
    def _describe(self) -> str:
        return f'mujoco.model {str(self.model_path)!r}'

    def _body_id(self, name: str) -> int:
        mj, m = self._mj, self._model
        body = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, name)
        if body < 0:
            bodies = [mj.mj_id2name(m, mj.mjtObj.mjOBJ_BODY, b) for b in range(1, m.nbody)]
            raise ConfigError(f'mujoco.payload_body: {self._describe()} has no body named '
                              f'{name!r} (bodies: {", ".join(map(repr, bodies))})')
        return body

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> MujocoPlant:
        path = resolve_model_path(params.get('mujoco.model', ''))
        joints = joint_names_from(params, ()) if params.get('joints') else ()
        body = params.get('mujoco.payload_body', '') or ''
        if not isinstance(body, str):
            raise ConfigError(f'mujoco.payload_body: {body!r} must be a body name')
        mass = finite_float('mujoco.payload_mass', params.get('mujoco.payload_mass', -1.0))
        period = params.get('sample_period')
        substeps = params.get('mujoco.substeps', 0)
        if isinstance(substeps, bool) or not isinstance(substeps, int):
            raise ValueError(f'mujoco.substeps: {substeps!r} must be an integer >= 0')
        exclude = params.get('mujoco.exclude_joints', []) or []
        if isinstance(exclude, str) or not all(isinstance(p, str) for p in exclude):
            raise ValueError(f'mujoco.exclude_joints: {exclude!r} must be a list of patterns')
        options = LoadOptions(
            exclude_joints=tuple(exclude),
            actuators=check_choice('mujoco.actuators', params.get('mujoco.actuators', 'torque'),
                                   ACTUATOR_MODES),
            meshes=check_choice('mujoco.meshes', params.get('mujoco.meshes', 'all'),
                                MESH_MODES),
            free_joints=check_choice('mujoco.free_joints',
                                     params.get('mujoco.free_joints', 'error'),
                                     FREE_JOINT_MODES),
            package_paths=parse_package_paths(params.get('mujoco.package_paths', []) or []),
            sample_period=None if period is None else finite_float('sample_period', period),
            substeps=substeps)
        return cls(path, joints, body, None if mass < 0 else mass,
                   params.get('initial_position'), options)

    # ------------------------------------------------------------------ run-time params
    def _set_payload_mass(self, mass: float) -> None:
        if self._payload_body < 0:
            mj, m = self._mj, self._model
            last = mj.mj_id2name(m, mj.mjtObj.mjOBJ_BODY,
                                 int(m.jnt_bodyid[self._joint_ids[-1]]))
            raise ConfigError('mujoco.payload_mass: set mujoco.payload_body to the body that '
                              f'carries the payload, e.g. the last link {last!r} '
                              f'({self._describe()})')
        mass = finite_float('mujoco.payload_mass', mass)
        if mass < 0:
            raise ConfigError(f'mujoco.payload_mass: {mass!r} must be >= 0')
        m, b = self._model, self._payload_body
        if self._payload_on_link:
            # A moving link keeps its own mass and inertia: the payload adds a point mass at
            # its centre of mass (no inertia about it). Replacing them would leave the link
            # without inertia at mass 0, and M(θ) singular.
            m.body_mass[b] = self._payload_mass0 + mass
        else:
            m.body_mass[b] = mass
            ratio = mass / self._payload_mass0 if self._payload_mass0 > 0 else 0.0
            m.body_inertia[b] = self._payload_inertia0 * ratio
        # Constants derived from the masses (subtree masses, the constraint solver's
        # inverse weights) as if the model had been loaded with this payload; on scratch
        # data so the running state is untouched.
        self._mj.mj_setConst(m, self._scratch)

    def set_runtime_params(self, params: Mapping[str, Any]) -> None:
        super().set_runtime_params(params)
        value = params['mujoco.payload_mass']
        mass = finite_float('mujoco.payload_mass', value)
        if mass < 0:                                  # as in the model
            mass = 0.0 if self._payload_on_link else self._payload_mass0
        self._set_payload_mass(mass)

    @property
    def payload_mass(self) -> float:
        """The payload now (kg): the payload body's mass, or what a moving link carries on
        top of its own; NaN without a payload body."""
        if self._payload_body < 0:
            return math.nan
        mass = float(self._model.body_mass[self._payload_body])
        return mass - self._payload_mass0 if self._payload_on_link else mass

    # ------------------------------------------------------------------ plant API
    def _position(self, name: str, position: Any) -> Array:
        theta = np.asarray(position, dtype=float).reshape(-1)
        if theta.size == 1 and self.n_joints > 1:
            theta = np.full(self.n_joints, theta[0])
        if theta.shape != (self.n_joints,) or not np.isfinite(theta).all():
            raise ValueError(f'{name}: {position!r} must be {self.n_joints} finite values '
                             f'(joints {", ".join(self.joint_names)})')
        return theta

    def _at_rest(self, data: Any, position: Any) -> None:
        """``data`` at rest at ``position`` (other joints at qpos0), forward computed."""
        self._mj.mj_resetData(self._model, data)
        data.qpos[self._qpos] = self._position('position', position)
        self._mj.mj_forward(self._model, data)

    def _apply(self, effort: Array) -> None:
        d = self._data
        if self._motor_ids.size:
            d.ctrl[self._motor_ids] = effort[self._by_motor] * self._motor_scale
        # a drive delivers its range at most (the model's force ranges, torque mode)
        force = effort if self._all_by_force else effort[self._by_force]
        d.qfrc_applied[self._force_index] = np.minimum(
            np.maximum(force, self._torque_lower), self._torque_upper)

    @property
    def data(self) -> Any:
        """The running ``MjData`` (to inspect, e.g. ``actuator_force``; not to step)."""
        return self._data

    @property
    def mj_model(self) -> Any:
        """The compiled ``MjModel`` as loaded (actuators disabled, timestep chosen)."""
        return self._model

    @property
    def effort_limit(self) -> Array:
        """|τ| the drives deliver per joint (N·m or N) from the model's actuator force
        ranges and the joints' actuatorfrcrange; inf where the model gives none. The
        default ``effort_limit`` of a controller run on this plant (``tdc sim``)."""
        return np.minimum(-self._limit_lower, self._limit_upper)

    def reset(self, position: Any) -> None:
        self._at_rest(self._data, position)
        hold = self.holding_effort(position)
        self._apply(hold)
        self._effort = hold

    def holding_effort(self, position: Any) -> Array:
        """Gravity compensation: qfrc_bias − qfrc_passive at rest (springs, gravcomp)."""
        s = self._scratch
        self._at_rest(s, position)
        return (s.qfrc_bias[self._dofs] - s.qfrc_passive[self._dofs]).copy()

    def mass_matrix(self, position: Any) -> Array:
        """M(θ) of the controlled joints (kg·m², armature included) by ``mj_fullM``."""
        s = self._scratch
        self._at_rest(s, position)
        full = np.zeros((self._model.nv, self._model.nv))
        self._mj.mj_fullM(self._model, s, full)
        return full[np.ix_(self._dofs, self._dofs)]

    def joint_damping(self) -> Array:
        """Viscous damping per controlled joint (N·m·s/rad), the model's ``dof_damping``."""
        return self._model.dof_damping[self._dofs].copy()

    def joint_armature(self) -> Array:
        """Rotor inertia reflected to each controlled joint (kg·m²), the model's
        ``dof_armature`` (zero where the model leaves the drive out)."""
        return self._model.dof_armature[self._dofs].copy()

    def joint_limits(self) -> tuple[Array, Array]:
        """Joint ranges from the model (rad or m); unlimited joints: ±π."""
        m = self._model
        limited = m.jnt_limited[self._joint_ids].astype(bool)
        lower = np.where(limited, m.jnt_range[self._joint_ids, 0], -math.pi)
        upper = np.where(limited, m.jnt_range[self._joint_ids, 1], math.pi)
        return lower, upper

    def substeps(self, duration: float) -> int:
        """MuJoCo timesteps in one control period of ``duration`` seconds."""
        n, rest = self._split(duration)
        if n < 1 or rest:
            raise ValueError(f'sample_period: {duration!r} s is not a whole number of '
                             f'MuJoCo timesteps ({self._model.opt.timestep!r} s in '
                             f'{self._describe()})')
        return n

    def _split(self, duration: float) -> tuple[int, float]:
        """``duration`` as n whole timesteps and a rest (s; 0 when it is a whole number)."""
        timestep = float(self._model.opt.timestep)
        ratio = duration / timestep
        n = round(ratio)
        if n >= 1 and abs(n * timestep - duration) <= PERIOD_TOLERANCE * duration:
            return n, 0.0
        n = math.floor(ratio)
        return n, duration - n * timestep

    def step(self, effort: Any, duration: float) -> None:
        """One zero-order-hold interval: whole MuJoCo timesteps, and a last shorter one where
        ``duration`` is not a whole number of them (a realtime plant's partial periods)."""
        tau = (effort if type(effort) is np.ndarray and effort.dtype == np.float64
               and effort.ndim == 1 else np.asarray(effort, dtype=float).reshape(-1))
        # (the finiteness on Python floats: numpy's reductions cost microseconds on a few
        # joints, as much as the arithmetic of a period)
        if tau.shape != (self.n_joints,) or not all(map(math.isfinite, tau.tolist())):
            raise ValueError(f'effort: {effort!r} must be {self.n_joints} finite values')
        split = self._periods.get(duration)
        if split is None:
            # a plant steps at one or a few durations (its period, a partial one): each
            # checked and split once
            split = self._split(positive_float('duration', duration))
            if len(self._periods) < 64:
                self._periods[duration] = split
        self._apply(tau)
        m, d = self._model, self._data
        n, rest = split
        if n:
            self._mj.mj_step(m, d, nstep=n)
        if rest > 0.0:
            timestep = m.opt.timestep
            m.opt.timestep = rest
            try:
                self._mj.mj_step(m, d)
            finally:
                m.opt.timestep = timestep
        dofs = self._dof_index
        self._effort = d.qfrc_actuator[dofs] + d.qfrc_applied[dofs]

    def measure(self) -> Measurement:
        d = self._data
        return Measurement(d.qpos[self._qpos_index].copy(), d.qvel[self._dof_index].copy(),
                           np.array(self._effort, dtype=float))
