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

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from tdc_control.optional import MUJOCO, MissingDependency, require
from tdc_plant_sim.mujoco_choices import (
    choose_actuators,
    choose_free_joints,
    choose_joints,
    choose_timestep,
)

ACTUATOR_MODES = ('torque', 'motor', 'error')
MESH_MODES = ('all', 'collision_only', 'skip')
FREE_JOINT_MODES = ('error', 'fix')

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

    # ------------------------------------------------------------------ the load
    def load(self) -> LoadedModel:
        """Parse, prepare the meshes, make the choices (:mod:`tdc_plant_sim.mujoco_choices`)
        and compile."""
        mj, options, where, notes = self.mj, self.options, self.where, self.notes
        spec = self.parse()
        self.prepare_meshes(spec)
        joints = choose_joints(mj, spec, options.joints, options.exclude_joints, where, notes)
        compiled = self.compile(spec)
        if choose_free_joints(mj, spec, joints, options.free_joints, where, notes):
            compiled = self.compile(spec)
        motor, scale, lower, upper = choose_actuators(mj, spec, compiled, joints,
                                                      options.actuators, where, notes)
        choose_timestep(spec, options.sample_period, options.substeps, notes)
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
