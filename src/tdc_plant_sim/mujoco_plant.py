"""A plant backed by the MuJoCo physics engine, for any MJCF or URDF model (000-eq. 1).

``mujoco.model`` names the model file. An absolute path is used as it is; a relative one is
resolved against the package's ``config/`` directory (the source tree's ``config/`` in a
checkout or editable install, else ``share/tdc_control/config``), so params files can say
``mujoco.model: models/arm6.xml`` wherever they are run from.

- Joints are matched by name (``joints``; empty: every hinge and slide joint of the model, in
  model order). Joints the model does not have are a ValueError naming the file and the
  joints.
- Effort goes to the joint's motor actuator (ctrl = τ / gear, so the joint sees τ) if the
  model has one, else to ``qfrc_applied``. The measured effort is what MuJoCo applied to the
  joint (``qfrc_actuator + qfrc_applied``), so an actuator's ``forcerange`` acts as a drive
  limit and shows in the measurement.
- Friction is the model's: ``frictionloss`` (Coulomb, a constraint in MuJoCo's solver) and
  ``damping`` (viscous); ``armature`` adds the reflected rotor inertia to M(θ).
- MuJoCo's ``timestep`` sub-steps the control period, which must be a whole number of
  timesteps.
- The payload is a body's mass (``mujoco.payload_body``, ``mujoco.payload_mass``); it can
  change at run time; the body's inertia scales with it (same radius of gyration; a body
  of zero mass in the model stays a point mass).
- Deterministic: the same inputs from ``reset`` on give the same outputs, bit for bit.

``mujoco`` is imported when a plant is built, so the rest of ``tdc_plant_sim`` works without it.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from tdc_control.params import ParamSpec, finite_float
from tdc_plant_sim.plant import Array, Measurement, Plant, joint_names_from

PACKAGE = 'tdc_control'
# How close (relative) the control period must be to a whole number of MuJoCo timesteps.
_PERIOD_TOLERANCE = 1e-9


def import_mujoco() -> Any:
    """The ``mujoco`` module, or a ValueError saying how to get it (an optional dependency)."""
    try:
        import mujoco
    except ImportError:
        raise ValueError('model: mujoco needs the mujoco package (pip install mujoco, or the '
                         'tdc_control[mujoco] extra); the other models work without it'
                         ) from None
    return mujoco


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


def load_model(path: Path) -> Any:
    """Load an MJCF/URDF file; a file that does not load is a ValueError naming it."""
    mujoco = import_mujoco()
    if not path.is_file():
        raise ValueError(f'mujoco.model: {str(path)!r}: no such file')
    try:
        return mujoco.MjModel.from_xml_path(str(path))
    except Exception as exc:             # mujoco raises ValueError with its parser message
        message = str(exc).strip().replace('\n', ' ')
        raise ValueError(f'mujoco.model: {str(path)!r} does not load: {message}') from None


class MujocoPlant(Plant):
    """A MuJoCo model stepped at MuJoCo's timestep inside each control period."""

    model = 'mujoco'
    SPECS = (
        ParamSpec('mujoco.model', '', 'string',
                  'MJCF or URDF model file; a relative path is resolved against the '
                  'package config/ directory (e.g. models/arm6.xml).', read_only=True),
        ParamSpec('joints', [], 'string_array',
                  "Controlled joints by name, in the controller's order; empty: every hinge "
                  'and slide joint of the model.', read_only=True),
        ParamSpec('mujoco.payload_body', '', 'string',
                  'Body whose mass is the payload (empty: none).', read_only=True),
        ParamSpec('mujoco.payload_mass', -1.0, 'double',
                  'Mass of the payload body (kg); negative: as in the model. Changeable at '
                  "run time; the body's inertia scales with it."),
        ParamSpec('initial_position', [], 'double_array',
                  "θ(0) per controlled joint (rad); empty: the model's qpos0."),
    )
    RUNTIME_PARAMS = ('mujoco.payload_mass',)

    def __init__(self, model_path: Path, joint_names: tuple[str, ...] = (),
                 payload_body: str = '', payload_mass: float | None = None,
                 initial_position: Any = None) -> None:
        mujoco = import_mujoco()
        self._mj = mujoco
        self.model_path = Path(model_path)
        self._model = load_model(self.model_path)
        m = self._model
        self.joint_names = self._match_joints(joint_names)
        ids = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name) for name in self.joint_names]
        self._qpos = np.array([m.jnt_qposadr[j] for j in ids])
        self._dofs = np.array([m.jnt_dofadr[j] for j in ids])
        self._joint_ids = np.array(ids)
        self._setup_actuators()
        self._payload_body = self._body_id(payload_body) if payload_body else -1
        self._payload_mass0 = 0.0
        self._payload_inertia0 = np.zeros(3)
        if self._payload_body >= 0:
            self._payload_mass0 = float(m.body_mass[self._payload_body])
            self._payload_inertia0 = m.body_inertia[self._payload_body].copy()
        self._data = mujoco.MjData(m)
        self._scratch = mujoco.MjData(m)
        if payload_mass is not None:
            self._set_payload_mass(payload_mass)
        self._effort = np.zeros(self.n_joints)
        if initial_position is None or np.size(initial_position) == 0:
            initial_position = m.qpos0[self._qpos]
        self.reset(initial_position)

    # ------------------------------------------------------------------ construction
    def _describe(self) -> str:
        return f'mujoco.model {str(self.model_path)!r}'

    def _model_joints(self) -> list[str]:
        mj, m = self._mj, self._model
        one_dof = (int(mj.mjtJoint.mjJNT_HINGE), int(mj.mjtJoint.mjJNT_SLIDE))
        return [mj.mj_id2name(m, mj.mjtObj.mjOBJ_JOINT, j) for j in range(m.njnt)
                if int(m.jnt_type[j]) in one_dof]

    def _match_joints(self, names: tuple[str, ...]) -> tuple[str, ...]:
        available = self._model_joints()
        if not names:
            if not available:
                raise ValueError(f'{self._describe()}: the model has no hinge or slide joints')
            return tuple(available)
        missing = [n for n in names if n not in available]
        if missing:
            raise ValueError(f'joints: {self._describe()} has no hinge/slide joint named '
                             f'{", ".join(map(repr, missing))} (the model has '
                             f'{", ".join(map(repr, available)) or "none"})')
        return tuple(names)

    def _body_id(self, name: str) -> int:
        mj, m = self._mj, self._model
        body = mj.mj_name2id(m, mj.mjtObj.mjOBJ_BODY, name)
        if body < 0:
            bodies = [mj.mj_id2name(m, mj.mjtObj.mjOBJ_BODY, b) for b in range(1, m.nbody)]
            raise ValueError(f'mujoco.payload_body: {self._describe()} has no body named '
                             f'{name!r} (bodies: {", ".join(map(repr, bodies))})')
        return body

    def _setup_actuators(self) -> None:
        """Per joint: the motor actuator that drives it (index, 1/gain) or −1 (qfrc_applied)."""
        mj, m = self._mj, self._model
        actuator = np.full(self.n_joints, -1)
        scale = np.ones(self.n_joints)
        for a in range(m.nu):
            motor = (int(m.actuator_trntype[a]) == int(mj.mjtTrn.mjTRN_JOINT)
                     and int(m.actuator_dyntype[a]) == int(mj.mjtDyn.mjDYN_NONE)
                     and int(m.actuator_gaintype[a]) == int(mj.mjtGain.mjGAIN_FIXED)
                     and int(m.actuator_biastype[a]) == int(mj.mjtBias.mjBIAS_NONE))
            if not motor:
                continue
            matches = np.flatnonzero(self._joint_ids == m.actuator_trnid[a, 0])
            if matches.size:
                gain = float(m.actuator_gear[a, 0] * m.actuator_gainprm[a, 0])
                if gain != 0.0:
                    actuator[matches[0]] = a
                    scale[matches[0]] = 1.0 / gain
        self._actuator = actuator
        self._by_motor = np.flatnonzero(actuator >= 0)
        self._by_force = np.flatnonzero(actuator < 0)
        self._motor_ids = actuator[self._by_motor]
        self._motor_scale = scale[self._by_motor]

    @classmethod
    def from_params(cls, params: Mapping[str, Any]) -> MujocoPlant:
        path = resolve_model_path(params.get('mujoco.model', ''))
        joints = joint_names_from(params, ()) if params.get('joints') else ()
        body = params.get('mujoco.payload_body', '') or ''
        if not isinstance(body, str):
            raise ValueError(f'mujoco.payload_body: {body!r} must be a body name')
        mass = finite_float('mujoco.payload_mass', params.get('mujoco.payload_mass', -1.0))
        plant = cls(path, joints, body, None if mass < 0 else mass,
                    params.get('initial_position'))
        if params.get('sample_period') is not None:
            plant.substeps(finite_float('sample_period', params['sample_period']))
        return plant

    # ------------------------------------------------------------------ run-time params
    def _set_payload_mass(self, mass: float) -> None:
        if self._payload_body < 0:
            raise ValueError('mujoco.payload_mass: set mujoco.payload_body to the body that '
                             f'carries the payload ({self._describe()})')
        mass = finite_float('mujoco.payload_mass', mass)
        if mass < 0:
            raise ValueError(f'mujoco.payload_mass: {mass!r} must be >= 0')
        m, b = self._model, self._payload_body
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
        self._set_payload_mass(self._payload_mass0 if mass < 0 else mass)

    @property
    def payload_mass(self) -> float:
        """The payload body's mass now (kg); NaN without a payload body."""
        return float(self._model.body_mass[self._payload_body]) if (
            self._payload_body >= 0) else math.nan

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
        d.ctrl[self._motor_ids] = effort[self._by_motor] * self._motor_scale
        d.qfrc_applied[self._dofs[self._by_force]] = effort[self._by_force]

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

    def joint_limits(self) -> tuple[Array, Array]:
        """Joint ranges from the model (rad or m); unlimited joints: ±π."""
        m = self._model
        limited = m.jnt_limited[self._joint_ids].astype(bool)
        lower = np.where(limited, m.jnt_range[self._joint_ids, 0], -math.pi)
        upper = np.where(limited, m.jnt_range[self._joint_ids, 1], math.pi)
        return lower, upper

    def substeps(self, duration: float) -> int:
        """MuJoCo timesteps in one control period of ``duration`` seconds."""
        timestep = float(self._model.opt.timestep)
        n = int(round(duration / timestep))
        if n < 1 or abs(n * timestep - duration) > _PERIOD_TOLERANCE * duration:
            raise ValueError(f'sample_period: {duration!r} s is not a whole number of '
                             f'MuJoCo timesteps ({timestep!r} s in {self._describe()})')
        return n

    def step(self, effort: Any, duration: float) -> None:
        tau = np.asarray(effort, dtype=float).reshape(-1)
        if tau.shape != (self.n_joints,) or not np.isfinite(tau).all():
            raise ValueError(f'effort: {effort!r} must be {self.n_joints} finite values')
        self._apply(tau)
        d = self._data
        self._mj.mj_step(self._model, d, nstep=self.substeps(duration))
        self._effort = d.qfrc_actuator[self._dofs] + d.qfrc_applied[self._dofs]

    def measure(self) -> Measurement:
        d = self._data
        return Measurement(d.qpos[self._qpos].copy(), d.qvel[self._dofs].copy(),
                           np.array(self._effort, dtype=float))
