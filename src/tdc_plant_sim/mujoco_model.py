"""Loading a model as manufacturers ship it (MJCF from a model zoo, URDF from a description
package) for the ``mujoco`` plant, edited through MuJoCo's ``MjSpec`` before it is compiled.

Every choice is one line in :attr:`LoadedModel.notes`; every refusal is a ValueError naming
the file, the element and what to do.

- **Meshes** (``mujoco.meshes``): ``package://NAME/...`` is resolved through
  ``mujoco.package_paths`` (``NAME=DIR`` entries), the ament index (``AMENT_PREFIX_PATH``:
  ``share/ament_index/resource_index/packages/NAME`` → ``share/NAME``) and
  ``ROS_PACKAGE_PATH`` (``ROOT/NAME`` or ``ROOT`` itself holding a package.xml), in that order;
  ``file://`` is stripped; a relative path is relative to the model file (and its
  ``meshdir``). ``all`` (default): a missing mesh is an error naming it. ``collision_only``:
  visual-only mesh geoms (contype = conaffinity = 0) are dropped. ``skip``: every mesh geom is
  dropped, for a dynamics-only model; each body must then carry an explicit ``<inertial>``.
- **Joints**: ``joints`` if given (in that order, taken as given); else every named hinge and
  slide joint in model order, except those tied to another by a joint equality constraint (a
  URDF ``<mimic>`` becomes one: both fingers of such a gripper), those in a closed kinematic
  loop (every joint on the path between the two bodies of an active ``<connect>`` or
  ``<weld>`` equality, from each body up to their common ancestor, or up to the world for one
  tied to the world: a gripper's four-bar linkage) and those matching a
  ``mujoco.exclude_joints`` pattern (fnmatch, e.g. ``finger_*``).
- **Free and ball joints** (``mujoco.free_joints``) on a body that carries controlled joints
  (a floating base: the robot would fall): ``error`` (default) refuses them, naming the joint
  and the body; ``fix`` removes them, welding the body to its parent at its initial pose
  (its ``pos``/``quat`` in the model). One on a body that carries no controlled joint (a
  loose object in the scene) is left as it is.
- **Actuators** on controlled joints (joint transmission), ``mujoco.actuators``:
  ``torque`` (default): they are deleted — a position servo left in the model would fight the
  controller — and the effort goes in as joint torque (``qfrc_applied``), clamped to the
  drive's range taken from them (``forcerange``, else a motor's gear·ctrlrange) and from the
  joint's ``actuatorfrcrange`` (a URDF ``<limit effort>``); that range is the joint's
  default ``effort_limit``. ``motor``: the model's motor actuators carry the effort
  (ctrl = τ/gear, MuJoCo applies ctrlrange and forcerange); any other kind is refused, by
  name. ``error``: any actuator on a controlled joint is refused, by name. Actuators on the
  other joints are kept and keep working (a gripper servo holds its finger at ctrl = 0).
- **Time step** (``mujoco.substeps``, sub-steps per control period L): n > 0 gives L/n;
  0 (default) keeps the model's timestep when it divides L, else uses L/k with the smallest k
  that is not coarser than the model's (a zoo model's 2 ms at L = 1 ms becomes 1 ms).
"""

from __future__ import annotations

import fnmatch
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tdc_control.optional import MUJOCO, MissingDependency, require
from tdc_control.params import ConfigError

ACTUATOR_MODES = ('torque', 'motor', 'error')
MESH_MODES = ('all', 'collision_only', 'skip')
FREE_JOINT_MODES = ('error', 'fix')
# How close (relative) L must be to a whole number of timesteps to count as one.
PERIOD_TOLERANCE = 1e-9

Array = np.ndarray


def import_mujoco() -> Any:
    """The ``mujoco`` module, or a ValueError saying how to get it (an optional dependency)."""
    try:
        return require(MUJOCO)
    except MissingDependency as exc:
        raise ValueError(f'model: {exc}; the other models work without it') from None


@dataclass(frozen=True)
class LoadOptions:
    """How to load a model: the ``mujoco.*`` parameters (see the module docstring)."""

    joints: tuple[str, ...] = ()
    exclude_joints: tuple[str, ...] = ()
    actuators: str = 'torque'
    meshes: str = 'all'
    free_joints: str = 'error'
    package_paths: Mapping[str, str] = field(default_factory=dict)
    sample_period: float | None = None
    substeps: int = 0


@dataclass
class LoadedModel:
    """A compiled model and what the loader decided."""

    model: Any
    joint_names: tuple[str, ...]
    # per controlled joint: the motor actuator carrying its effort (−1: qfrc_applied), 1/gain
    motor_actuator: Array
    motor_scale: Array
    # the drive's range per controlled joint (±inf where the model gives none)
    effort_lower: Array
    effort_upper: Array
    notes: list[str]


def parse_package_paths(entries: Any) -> dict[str, str]:
    """``mujoco.package_paths`` (``['NAME=DIR', ...]``) as a map; a bad entry is an error."""
    if isinstance(entries, str) or not isinstance(entries, Sequence):
        raise ValueError(f'mujoco.package_paths: {entries!r} must be a list of NAME=DIR')
    paths: dict[str, str] = {}
    for entry in entries:
        name, sep, directory = str(entry).partition('=')
        if not sep or not name.strip() or not directory.strip():
            raise ValueError(f'mujoco.package_paths: {entry!r} must be NAME=DIR '
                             '(e.g. my_robot_description=/opt/robots/my_robot_description)')
        paths[name.strip()] = directory.strip()
    return paths


def find_package(name: str, package_paths: Mapping[str, str]) -> Path | None:
    """The directory of ROS package ``name``: ``package_paths``, the ament index, then
    ``ROS_PACKAGE_PATH``; None if none has it."""
    if name in package_paths:
        return Path(package_paths[name]).expanduser()
    for prefix in filter(None, os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep)):
        marker = Path(prefix) / 'share' / 'ament_index' / 'resource_index' / 'packages' / name
        if marker.is_file():
            return Path(prefix) / 'share' / name
    for root in filter(None, os.environ.get('ROS_PACKAGE_PATH', '').split(os.pathsep)):
        for candidate in (Path(root) / name, Path(root)):
            if candidate.name == name and (candidate / 'package.xml').is_file():
                return candidate
    return None


def resolve_asset(uri: str, model_dir: Path, package_paths: Mapping[str, str],
                  where: str) -> Path:
    """A mesh file name as a path: ``package://``, ``file://``, absolute or relative."""
    if uri.startswith('package://'):
        package, _, rest = uri[len('package://'):].partition('/')
        root = find_package(package, package_paths)
        if root is None:
            raise ValueError(
                f'{where}: package {package!r} of {uri!r} not found in mujoco.package_paths, '
                'the ament index (AMENT_PREFIX_PATH) or ROS_PACKAGE_PATH; source its '
                f"workspace or set mujoco.package_paths: ['{package}=/path/to/{package}'] "
                "(or mujoco.meshes: skip for dynamics only)")
        return root / rest
    if uri.startswith('file://'):
        uri = uri[len('file://'):]
    path = Path(uri).expanduser()
    return path if path.is_absolute() else model_dir / path


def drive_range(model: Any, actuator: int, is_motor: bool) -> tuple[float, float]:
    """The joint torque range (N·m or N) actuator ``actuator`` of ``model`` can deliver:
    gear · forcerange, else for a motor gear · gain · ctrlrange; ±inf if unlimited."""
    gear = float(model.actuator_gear[actuator, 0])
    if model.actuator_forcelimited[actuator]:
        lo, hi = np.sort(model.actuator_forcerange[actuator] * gear)
    elif is_motor and model.actuator_ctrllimited[actuator]:
        gain = gear * float(model.actuator_gainprm[actuator, 0])
        lo, hi = np.sort(model.actuator_ctrlrange[actuator] * gain)
    else:
        return -math.inf, math.inf
    return float(lo), float(hi)


def ancestors(body: Any) -> list[Any]:
    """``body`` of an ``MjSpec`` and its parents, up to and including the world body."""
    chain = [body]
    while chain[-1].parent is not None:
        chain.append(chain[-1].parent)
    return chain


def loop_path(first: Any, second: Any) -> list[Any]:
    """The bodies of an ``MjSpec`` whose joints move ``first`` relative to ``second``: each
    and its parents below their common ancestor (the world, if nothing else)."""
    up, other = ancestors(first), ancestors(second)
    common = next(i for i, body in enumerate(up) if any(body is b for b in other))
    rest = next(i for i, body in enumerate(other) if body is up[common])
    return up[:common] + other[:rest]


def body_label(body: Any) -> str:
    return repr(body.name) if body.name else '(unnamed)'


class ModelLoader:
    """One load of ``path`` with ``options`` (:func:`load_model` is the entry point)."""

    def __init__(self, path: Path, options: LoadOptions) -> None:
        self.mj = import_mujoco()
        self.path = path
        self.options = options
        self.notes: list[str] = []
        self.where = f'mujoco.model {str(path)!r}'

    # ------------------------------------------------------------------ parse, compile
    def parse(self) -> Any:
        if not self.path.is_file():
            raise ValueError(f'mujoco.model: {str(self.path)!r}: no such file')
        try:
            return self.mj.MjSpec.from_file(str(self.path))
        except Exception as exc:          # mujoco raises ValueError with its parser message
            raise self.load_error(exc) from None

    def compile(self, spec: Any) -> Any:
        try:
            return spec.compile()
        except Exception as exc:
            raise self.load_error(exc) from None

    def load_error(self, exc: Exception) -> ValueError:
        message = str(exc).strip().replace('\n', ' ')
        return ValueError(f'mujoco.model: {str(self.path)!r} does not load: {message}')

    # ------------------------------------------------------------------ meshes
    def prepare_meshes(self, spec: Any) -> None:
        mode = self.options.meshes
        mj = self.mj
        mesh_geoms = [g for g in spec.geoms if int(g.type) == int(mj.mjtGeom.mjGEOM_MESH)]
        if mode == 'skip':
            dropped = self.drop_geoms(spec, mesh_geoms)
            self.notes.append(f'meshes (skip): {len(dropped)} mesh geoms and all meshes '
                              'dropped; dynamics from the <inertial> elements')
            return
        if mode == 'collision_only':
            visual = [g for g in mesh_geoms if g.contype == 0 and g.conaffinity == 0]
            self.drop_geoms(spec, visual)
        model_dir = self.path.parent / (spec.meshdir or '')
        spec.strippath = False            # URDF: keep the resolved directories
        missing = []
        for mesh in spec.meshes:
            if not mesh.file:
                continue                  # vertices given inline
            where = f'{self.where}: mesh {mesh.name!r}'
            path = resolve_asset(mesh.file, model_dir, self.options.package_paths, where)
            if not path.is_file():
                missing.append(f'{mesh.name!r} ({mesh.file!r} → {str(path)!r})')
            mesh.file = str(path)
        if missing:
            raise ValueError(f'{self.where}: mesh file not found: {", ".join(missing)}; '
                             'install or point mujoco.package_paths at the description '
                             'package, or set mujoco.meshes: collision_only|skip to load '
                             'for dynamics only')
        count = len(list(spec.meshes))
        if count or mode != 'all':
            self.notes.append(f'meshes ({mode}): {count} loaded'
                              + ('' if mode == 'all' else ', visual-only mesh geoms dropped'))

    def drop_geoms(self, spec: Any, geoms: list[Any]) -> list[Any]:
        """Delete ``geoms`` and the meshes no geom uses any more; with geoms gone, every body
        that had one must define its mass by an explicit ``<inertial>``."""
        bodies = {g.parent.name: g.parent for g in geoms}
        no_inertial = sorted(name for name, body in bodies.items()
                             if not body.explicitinertial)
        if no_inertial:
            raise ValueError(
                f'{self.where}: mujoco.meshes {self.options.meshes}: body '
                f'{", ".join(map(repr, no_inertial))} has no <inertial> (its mass would come '
                'from the dropped meshes); add one, or load the meshes (mujoco.meshes: all)')
        for geom in geoms:
            spec.delete(geom)
        used = {g.meshname for g in spec.geoms}
        for mesh in [m for m in spec.meshes if m.name not in used]:
            spec.delete(mesh)
        return geoms

    # ------------------------------------------------------------------ joints
    def choose_joints(self, spec: Any) -> tuple[str, ...]:
        mj = self.mj
        one_dof = (int(mj.mjtJoint.mjJNT_HINGE), int(mj.mjtJoint.mjJNT_SLIDE))
        available = [j.name for j in spec.joints if int(j.type) in one_dof and j.name]
        requested = self.options.joints
        if requested:
            missing = [n for n in requested if n not in available]
            if missing:
                raise ValueError(f'joints: {self.where} has no hinge/slide joint named '
                                 f'{", ".join(map(repr, missing))} (the model has '
                                 f'{", ".join(map(repr, available)) or "none"})')
            chosen = tuple(requested)
            reasons = {n: 'not in joints' for n in available if n not in chosen}
        else:
            tied = {name for e in spec.equalities
                    if int(e.type) == int(mj.mjtEq.mjEQ_JOINT) and e.active
                    for name in (e.name1, e.name2) if name}
            loops = self.closed_loops(spec)
            reasons = {}
            for name in available:
                why = ['tied by a joint equality, e.g. a mimic'] if name in tied else []
                why += loops.get(name, [])
                if any(fnmatch.fnmatchcase(name, p) for p in self.options.exclude_joints):
                    why.append('mujoco.exclude_joints')
                if why:
                    reasons[name] = '; '.join(why)
            chosen = tuple(n for n in available if n not in reasons)
            if not chosen:
                raise ValueError(f'{self.where}: no joint to control (hinge/slide joints: '
                                 f'{", ".join(map(repr, available)) or "none"}; '
                                 f'{"; ".join(f"{n}: {r}" for n, r in reasons.items())}); '
                                 'name them in joints')
        self.notes.append(f'joints controlled: {", ".join(chosen)}')
        self.notes.append('joints left alone: ' + (', '.join(
            f'{n} ({r})' for n, r in reasons.items()) or 'none'))
        return chosen

    def closed_loops(self, spec: Any) -> dict[str, list[str]]:
        """Joint name → why it is in a closed kinematic loop: it is on the path between the
        two bodies of an active connect or weld equality (from each up to their common
        ancestor; a body tied to the world: from it up to the world)."""
        mj = self.mj
        kinds = {int(mj.mjtEq.mjEQ_CONNECT): 'connect', int(mj.mjtEq.mjEQ_WELD): 'weld'}
        loops: dict[str, list[str]] = {}
        for eq in spec.equalities:
            kind = kinds.get(int(eq.type))
            if kind is None or not eq.active:
                continue
            ends = [self.equality_body(spec, eq, name) for name in (eq.name1, eq.name2)]
            if ends[0] is None or ends[1] is None:
                continue                  # a name the compiler refuses, with its message
            why = (f'in a closed linkage (equality {kind} '
                   f'{eq.name1 or "world"}–{eq.name2 or "world"})')
            for body in loop_path(ends[0], ends[1]):
                for joint in body.joints:
                    if joint.name and why not in loops.get(joint.name, []):
                        loops.setdefault(joint.name, []).append(why)
        return loops

    def equality_body(self, spec: Any, eq: Any, name: str) -> Any:
        """The body an equality's end ``name`` is on (a site's body; '' is the world)."""
        if not name:
            return spec.worldbody
        if int(eq.objtype) == int(self.mj.mjtObj.mjOBJ_SITE):
            site = spec.site(name)
            return None if site is None else site.parent
        return spec.body(name)

    # ------------------------------------------------------------------ free joints
    def choose_free_joints(self, spec: Any, joints: tuple[str, ...]) -> bool:
        """Refuse (``error``) or remove (``fix``) the free and ball joints on bodies that
        carry controlled joints (with the actuators and sensors on them); leave the others,
        with a note. ``spec`` must have been compiled once: MuJoCo then keeps each keyframe
        per joint, so deleting a joint deletes its keyframe entries too. True if it
        removed any (the spec is to be compiled again)."""
        mj = self.mj
        kinds = {int(mj.mjtJoint.mjJNT_FREE): 'free', int(mj.mjtJoint.mjJNT_BALL): 'ball'}
        controlled = [(name, spec.joint(name).parent) for name in joints]
        carrying: list[tuple[Any, str]] = []
        loose: list[str] = []
        for index, joint in enumerate(spec.joints):
            kind = kinds.get(int(joint.type))
            if kind is None:
                continue
            body = joint.parent
            shown = repr(joint.name) if joint.name else f'#{index} (unnamed)'
            label = f'{kind} joint {shown} on body {body_label(body)}'
            below = [name for name, child in controlled
                     if any(b is body for b in ancestors(child))]
            if below:
                carrying.append((joint, f'{label} (carries {", ".join(below)})'))
            else:
                loose.append(label)
        if loose:
            self.notes.append(f'free/ball joints left as they are: {", ".join(loose)} '
                              '(they carry no controlled joint, e.g. loose objects)')
        if not carrying:
            return False
        described = '; '.join(text for _, text in carrying)
        if self.options.free_joints == 'error':
            raise ConfigError(
                f"mujoco.free_joints: 'error' (the default), and {self.where} has {described}: "
                'a floating base, which would fall under the controller; set '
                'mujoco.free_joints: fix to weld each such body to its parent at its initial '
                'pose, or use a model whose base is fixed')
        dangling = []
        for joint, _ in carrying:
            dangling += self._delete_users(spec, joint.name) if joint.name else []
            spec.delete(joint)
        self.notes.append(f'free joints (fix): removed {described}; each body welded to its '
                          'parent at its initial pose'
                          + (f'; with them {", ".join(dangling)}, which acted on or measured '
                             'them' if dangling else ''))
        return True

    def _delete_users(self, spec: Any, joint_name: str) -> list[str]:
        """Delete the actuators that drive joint ``joint_name`` and the sensors that measure
        it (they would not compile without it); their labels."""
        mj = self.mj
        users = [(f'actuator {a.name or "(unnamed)"!r}', a) for a in spec.actuators
                 if int(a.trntype) == int(mj.mjtTrn.mjTRN_JOINT) and a.target == joint_name]
        users += [(f'sensor {x.name or "(unnamed)"!r}', x) for x in spec.sensors
                  if int(x.objtype) == int(mj.mjtObj.mjOBJ_JOINT) and x.objname == joint_name]
        for _, element in users:
            spec.delete(element)
        return [label for label, _ in users]

    # ------------------------------------------------------------------ actuators
    def describe_actuator(self, model: Any, a: int) -> tuple[str, bool]:
        """('position servo' / 'motor' / ..., is a plain motor) of compiled actuator ``a``."""
        mj = self.mj
        dyn, gain, bias = (int(model.actuator_dyntype[a]), int(model.actuator_gaintype[a]),
                           int(model.actuator_biastype[a]))
        fixed, no_bias = int(mj.mjtGain.mjGAIN_FIXED), int(mj.mjtBias.mjBIAS_NONE)
        if dyn == int(mj.mjtDyn.mjDYN_NONE) and gain == fixed and bias == no_bias:
            return 'motor', True
        if gain == fixed and bias == int(mj.mjtBias.mjBIAS_AFFINE):
            # bias = b1·q + b2·q̇: a position servo has b1 = −kp, a velocity servo b1 = 0
            kind = 'velocity servo' if model.actuator_biasprm[a, 1] == 0 and (
                model.actuator_biasprm[a, 2] != 0) else 'position servo'
            return kind, False
        return 'actuator (gain/bias/dynamics)', False

    def choose_actuators(self, spec: Any, model: Any, joints: tuple[str, ...]
                         ) -> tuple[Array, Array, Array, Array]:
        mj = self.mj
        n = len(joints)
        joint_ids = [mj.mj_name2id(model, mj.mjtObj.mjOBJ_JOINT, name) for name in joints]
        lower, upper = np.full(n, -math.inf), np.full(n, math.inf)
        for i, j in enumerate(joint_ids):
            if model.jnt_actfrclimited[j]:
                lower[i], upper[i] = model.jnt_actfrcrange[j]
        motor = np.full(n, -1)
        scale = np.ones(n)
        on_joints: list[tuple[int, int, str, bool]] = []     # actuator, joint index, kind
        for a in range(model.nu):
            if int(model.actuator_trntype[a]) != int(mj.mjtTrn.mjTRN_JOINT):
                continue
            target = int(model.actuator_trnid[a, 0])
            if target in joint_ids:
                kind, is_motor = self.describe_actuator(model, a)
                on_joints.append((a, joint_ids.index(target), kind, is_motor))

        def names(items: list[tuple[int, int, str, bool]]) -> str:
            return ', '.join(f'{mj.mj_id2name(model, mj.mjtObj.mjOBJ_ACTUATOR, a) or f"#{a}"!r}'
                             f' ({kind} on {joints[i]})' for a, i, kind, _ in items)

        for a, i, _, is_motor in on_joints:
            lo, hi = drive_range(model, a, is_motor)
            lower[i], upper[i] = max(lower[i], lo), min(upper[i], hi)
        mode = self.options.actuators
        if mode == 'error' and on_joints:
            raise ValueError(f'{self.where}: actuators on controlled joints: '
                             f'{names(on_joints)}; set mujoco.actuators: torque to disable '
                             'them (the effort goes in as joint torque) or motor to drive '
                             'through motor actuators')
        if mode == 'motor':
            servos = [item for item in on_joints if not item[3]]
            if servos:
                raise ValueError(f'{self.where}: mujoco.actuators motor: {names(servos)} '
                                 'would fight the controller; set mujoco.actuators: torque '
                                 'to disable them, or replace them by <motor> actuators')
            for a, i, _, _ in on_joints:
                gain = float(model.actuator_gear[a, 0] * model.actuator_gainprm[a, 0])
                if motor[i] < 0 and gain != 0.0:
                    motor[i], scale[i] = a, 1.0 / gain
            self.notes.append('actuators (motor): ' + (names(on_joints) or 'none')
                              + ' carry the effort (ctrl = τ/gear); other controlled joints '
                              'by joint torque')
            return motor, scale, lower, upper
        for item in sorted(on_joints, reverse=True):
            spec.delete(spec.actuators[item[0]])
        limits = ', '.join(f'{joints[i]} [{lower[i]:g}, {upper[i]:g}]' for i in range(n)
                           if math.isfinite(lower[i]) or math.isfinite(upper[i]))
        self.notes.append('actuators (torque): ' + (
            f'disabled {names(on_joints)}' if on_joints else 'none on controlled joints')
            + '; effort as joint torque; drive limits: ' + (limits or 'none in the model'))
        return motor, scale, lower, upper

    # ------------------------------------------------------------------ time step
    def choose_timestep(self, spec: Any) -> None:
        dt = float(spec.option.timestep)
        period, substeps = self.options.sample_period, self.options.substeps
        if substeps < 0:
            raise ValueError(f'mujoco.substeps: {substeps!r} must be >= 0 (0: automatic)')
        if period is None:
            if substeps:
                raise ValueError('mujoco.substeps: needs sample_period (the control period)')
            self.notes.append(f"timestep: {dt * 1e3:g} ms (the model's)")
            return
        ratio = period / dt
        if substeps:
            new, why = period / substeps, f'L/{substeps} (mujoco.substeps)'
        elif abs(ratio - round(ratio)) <= PERIOD_TOLERANCE * ratio and round(ratio) >= 1:
            self.notes.append(f"timestep: {dt * 1e3:g} ms (the model's), "
                              f'{round(ratio)} per L = {period * 1e3:g} ms')
            return
        else:
            k = max(1, math.ceil(ratio - PERIOD_TOLERANCE * ratio))
            new, why = period / k, (f"L/{k}: the model's {dt * 1e3:g} ms does not divide "
                                    f'L = {period * 1e3:g} ms; set mujoco.substeps to choose')
        spec.option.timestep = new
        self.notes.append(f'timestep: {new * 1e3:g} ms = {why}')

    def load(self) -> LoadedModel:
        spec = self.parse()
        self.prepare_meshes(spec)
        joints = self.choose_joints(spec)
        compiled = self.compile(spec)
        if self.choose_free_joints(spec, joints):
            compiled = self.compile(spec)
        motor, scale, lower, upper = self.choose_actuators(spec, compiled, joints)
        self.choose_timestep(spec)
        model = self.compile(spec)
        return LoadedModel(model, joints, motor, scale, lower, upper, self.notes)


def load_model(path: Path, options: LoadOptions | None = None) -> LoadedModel:
    """Load an MJCF/URDF file as the module docstring says."""
    options = options or LoadOptions()
    for name, value, modes in (('mujoco.actuators', options.actuators, ACTUATOR_MODES),
                               ('mujoco.meshes', options.meshes, MESH_MODES),
                               ('mujoco.free_joints', options.free_joints, FREE_JOINT_MODES)):
        if value not in modes:
            raise ValueError(f'{name}: {value!r} must be one of {", ".join(modes)}')
    return ModelLoader(Path(path), options).load()
