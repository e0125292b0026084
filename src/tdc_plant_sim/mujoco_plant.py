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
from collections.abc import Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from tdc_control.params import ConfigError, finite_float, positive_float
from tdc_plant_sim.mujoco_choices import split_period
from tdc_plant_sim.mujoco_model import LoadOptions, import_mujoco, load_model
from tdc_plant_sim.mujoco_params import (
    MUJOCO_SPECS,
    check_start,
    load_options,
    resolve_model_path,
)
from tdc_plant_sim.mujoco_payload import Payload, find_body
from tdc_plant_sim.plant import Array, Measurement, Plant, joint_names_from


def _index(indices: Array) -> Array | slice:
    """``indices`` as a slice when they are consecutive and ascending, else as they are."""
    if indices.size and np.array_equal(indices, np.arange(indices[0], indices[0] + indices.size)):
        return slice(int(indices[0]), int(indices[0]) + int(indices.size))
    return indices


class MujocoPlant(Plant):
    """A MuJoCo model stepped at MuJoCo's timestep inside each control period."""

    model = 'mujoco'
    SPECS = MUJOCO_SPECS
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
        self._payload = Payload(m, find_body(mujoco, m, payload_body, self._describe())
                                if payload_body else -1)
        if self._payload.on_link:
            self.notes += (f'payload: body {payload_body!r} is a moving link (mass '
                           f'{self._payload.mass0:g} kg): mujoco.payload_mass is added to '
                           'it, at its centre of mass',)
        self._data = mujoco.MjData(m)
        self._scratch = mujoco.MjData(m)
        if payload_mass is not None:
            self._set_payload_mass(payload_mass)
        self._effort = np.zeros(self.n_joints)
        given = not (initial_position is None or np.size(initial_position) == 0)
        start = (self._position('initial_position', initial_position) if given
                 else m.qpos0[self._qpos])
        self.notes += check_start(m, self._joint_ids, self.joint_names, start, given)
        self.reset(start)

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

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> MujocoPlant:
        path = resolve_model_path(params.get('mujoco.model', ''))
        joints = joint_names_from(params, ()) if params.get('joints') else ()
        body = params.get('mujoco.payload_body', '') or ''
        if not isinstance(body, str):
            raise ConfigError(f'mujoco.payload_body: {body!r} must be a body name')
        mass = finite_float('mujoco.payload_mass', params.get('mujoco.payload_mass', -1.0))
        options = load_options(params)
        return cls(path, joints, body, None if mass < 0 else mass,
                   params.get('initial_position'), options)

    # ------------------------------------------------------------------ run-time params
    def _set_payload_mass(self, mass: float) -> None:
        if self._payload.body < 0:
            mj, m = self._mj, self._model
            last = mj.mj_id2name(m, mj.mjtObj.mjOBJ_BODY,
                                 int(m.jnt_bodyid[self._joint_ids[-1]]))
            raise ConfigError('mujoco.payload_mass: set mujoco.payload_body to the body that '
                              f'carries the payload, e.g. the last link {last!r} '
                              f'({self._describe()})')
        self._payload.set_mass(mass)
        # Constants derived from the masses (subtree masses, the constraint solver's
        # inverse weights) as if the model had been loaded with this payload; on scratch
        # data so the running state is untouched.
        self._mj.mj_setConst(self._model, self._scratch)

    def set_runtime_params(self, params: Mapping[str, Any]) -> None:
        super().set_runtime_params(params)
        value = params['mujoco.payload_mass']
        mass = finite_float('mujoco.payload_mass', value)
        if mass < 0:                                  # as in the model
            mass = self._payload.as_loaded
        self._set_payload_mass(mass)

    @property
    def payload_mass(self) -> float:
        """The payload now (kg): the payload body's mass, or what a moving link carries on
        top of its own; NaN without a payload body."""
        return math.nan if self._payload.body < 0 else self._payload.mass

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
        return split_period(float(self._model.opt.timestep), duration)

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
