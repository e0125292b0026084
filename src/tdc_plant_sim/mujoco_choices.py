"""What the model loader of the ``mujoco`` plant decides on an ``MjSpec``: which joints are
controlled, what happens to free and ball joints and to the actuators on controlled joints,
and the time step (the rules: :mod:`tdc_plant_sim.mujoco_model`).

Each choice takes the ``mujoco`` module ``mj``, ``where`` (the model file, for the errors)
and ``notes``, the list it appends its one-line notes to; a refusal is a ValueError (a
ConfigError for a floating base) naming the file, the element and what to do.
"""

from __future__ import annotations

import fnmatch
import math
from typing import Any

import numpy as np

from tdc_control.params import ConfigError

# How close (relative) L must be to a whole number of timesteps to count as one.
PERIOD_TOLERANCE = 1e-9

Array = np.ndarray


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


# ------------------------------------------------------------------ joints
def choose_joints(mj: Any, spec: Any, requested: tuple[str, ...],
                  exclude: tuple[str, ...], where: str, notes: list[str]) -> tuple[str, ...]:
    """The controlled joints: ``requested`` (``joints``) if given, else every named hinge
    and slide joint not tied by a joint equality, not in a closed loop and not matching an
    ``exclude`` pattern (``mujoco.exclude_joints``)."""
    one_dof = (int(mj.mjtJoint.mjJNT_HINGE), int(mj.mjtJoint.mjJNT_SLIDE))
    available = [j.name for j in spec.joints if int(j.type) in one_dof and j.name]
    if requested:
        missing = [n for n in requested if n not in available]
        if missing:
            raise ValueError(f'joints: {where} has no hinge/slide joint named '
                             f'{", ".join(map(repr, missing))} (the model has '
                             f'{", ".join(map(repr, available)) or "none"})')
        chosen = tuple(requested)
        reasons = {n: 'not in joints' for n in available if n not in chosen}
    else:
        tied = {name for e in spec.equalities
                if int(e.type) == int(mj.mjtEq.mjEQ_JOINT) and e.active
                for name in (e.name1, e.name2) if name}
        loops = closed_loops(mj, spec)
        reasons = {}
        for name in available:
            why = ['tied by a joint equality, e.g. a mimic'] if name in tied else []
            why += loops.get(name, [])
            if any(fnmatch.fnmatchcase(name, p) for p in exclude):
                why.append('mujoco.exclude_joints')
            if why:
                reasons[name] = '; '.join(why)
        chosen = tuple(n for n in available if n not in reasons)
        if not chosen:
            raise ValueError(f'{where}: no joint to control (hinge/slide joints: '
                             f'{", ".join(map(repr, available)) or "none"}; '
                             f'{"; ".join(f"{n}: {r}" for n, r in reasons.items())}); '
                             'name them in joints')
    notes.append(f'joints controlled: {", ".join(chosen)}')
    notes.append('joints left alone: ' + (', '.join(
        f'{n} ({r})' for n, r in reasons.items()) or 'none'))
    return chosen


def closed_loops(mj: Any, spec: Any) -> dict[str, list[str]]:
    """Joint name → why it is in a closed kinematic loop: it is on the path between the
    two bodies of an active connect or weld equality (from each up to their common
    ancestor; a body tied to the world: from it up to the world)."""
    kinds = {int(mj.mjtEq.mjEQ_CONNECT): 'connect', int(mj.mjtEq.mjEQ_WELD): 'weld'}
    loops: dict[str, list[str]] = {}
    for eq in spec.equalities:
        kind = kinds.get(int(eq.type))
        if kind is None or not eq.active:
            continue
        ends = [equality_body(mj, spec, eq, name) for name in (eq.name1, eq.name2)]
        if ends[0] is None or ends[1] is None:
            continue                  # a name the compiler refuses, with its message
        why = (f'in a closed linkage (equality {kind} '
               f'{eq.name1 or "world"}–{eq.name2 or "world"})')
        for body in loop_path(ends[0], ends[1]):
            for joint in body.joints:
                if joint.name and why not in loops.get(joint.name, []):
                    loops.setdefault(joint.name, []).append(why)
    return loops


def equality_body(mj: Any, spec: Any, eq: Any, name: str) -> Any:
    """The body an equality's end ``name`` is on (a site's body; '' is the world)."""
    if not name:
        return spec.worldbody
    if int(eq.objtype) == int(mj.mjtObj.mjOBJ_SITE):
        site = spec.site(name)
        return None if site is None else site.parent
    return spec.body(name)


# ------------------------------------------------------------------ free joints
def choose_free_joints(mj: Any, spec: Any, joints: tuple[str, ...], mode: str, where: str,
                       notes: list[str]) -> bool:
    """Refuse (``mode`` ``error``) or remove (``fix``) the free and ball joints on bodies
    that carry controlled joints (with the actuators and sensors on them); leave the others,
    with a note. ``spec`` must have been compiled once: MuJoCo then keeps each keyframe
    per joint, so deleting a joint deletes its keyframe entries too. True if it
    removed any (the spec is to be compiled again)."""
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
        notes.append(f'free/ball joints left as they are: {", ".join(loose)} '
                     '(they carry no controlled joint, e.g. loose objects)')
    if not carrying:
        return False
    described = '; '.join(text for _, text in carrying)
    if mode == 'error':
        raise ConfigError(
            f"mujoco.free_joints: 'error' (the default), and {where} has {described}: "
            'a floating base, which would fall under the controller; set '
            'mujoco.free_joints: fix to weld each such body to its parent at its initial '
            'pose, or use a model whose base is fixed')
    dangling = []
    for joint, _ in carrying:
        dangling += delete_users(mj, spec, joint.name) if joint.name else []
        spec.delete(joint)
    notes.append(f'free joints (fix): removed {described}; each body welded to its '
                 'parent at its initial pose'
                 + (f'; with them {", ".join(dangling)}, which acted on or measured '
                    'them' if dangling else ''))
    return True


def delete_users(mj: Any, spec: Any, joint_name: str) -> list[str]:
    """Delete the actuators that drive joint ``joint_name`` and the sensors that measure
    it (they would not compile without it); their labels."""
    users = [(f'actuator {a.name or "(unnamed)"!r}', a) for a in spec.actuators
             if int(a.trntype) == int(mj.mjtTrn.mjTRN_JOINT) and a.target == joint_name]
    users += [(f'sensor {x.name or "(unnamed)"!r}', x) for x in spec.sensors
              if int(x.objtype) == int(mj.mjtObj.mjOBJ_JOINT) and x.objname == joint_name]
    for _, element in users:
        spec.delete(element)
    return [label for label, _ in users]


# ------------------------------------------------------------------ actuators
def describe_actuator(mj: Any, model: Any, a: int) -> tuple[str, bool]:
    """('position servo' / 'motor' / ..., is a plain motor) of compiled actuator ``a``."""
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


def choose_actuators(mj: Any, spec: Any, model: Any, joints: tuple[str, ...], mode: str,
                     where: str, notes: list[str]) -> tuple[Array, Array, Array, Array]:
    """The actuators on the controlled ``joints`` of compiled ``model`` by ``mode``
    (``mujoco.actuators``): (motor actuator per joint, −1 for joint torque; 1/gain; the
    drive's lower and upper effort). ``torque`` deletes them from ``spec``."""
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
            kind, is_motor = describe_actuator(mj, model, a)
            on_joints.append((a, joint_ids.index(target), kind, is_motor))

    def names(items: list[tuple[int, int, str, bool]]) -> str:
        return ', '.join(f'{mj.mj_id2name(model, mj.mjtObj.mjOBJ_ACTUATOR, a) or f"#{a}"!r}'
                         f' ({kind} on {joints[i]})' for a, i, kind, _ in items)

    for a, i, _, is_motor in on_joints:
        lo, hi = drive_range(model, a, is_motor)
        lower[i], upper[i] = max(lower[i], lo), min(upper[i], hi)
    if mode == 'error' and on_joints:
        raise ValueError(f'{where}: actuators on controlled joints: '
                         f'{names(on_joints)}; set mujoco.actuators: torque to disable '
                         'them (the effort goes in as joint torque) or motor to drive '
                         'through motor actuators')
    if mode == 'motor':
        servos = [item for item in on_joints if not item[3]]
        if servos:
            raise ValueError(f'{where}: mujoco.actuators motor: {names(servos)} '
                             'would fight the controller; set mujoco.actuators: torque '
                             'to disable them, or replace them by <motor> actuators')
        for a, i, _, _ in on_joints:
            gain = float(model.actuator_gear[a, 0] * model.actuator_gainprm[a, 0])
            if motor[i] < 0 and gain != 0.0:
                motor[i], scale[i] = a, 1.0 / gain
        notes.append('actuators (motor): ' + (names(on_joints) or 'none')
                     + ' carry the effort (ctrl = τ/gear); other controlled joints '
                     'by joint torque')
        return motor, scale, lower, upper
    for item in sorted(on_joints, reverse=True):
        spec.delete(spec.actuators[item[0]])
    limits = ', '.join(f'{joints[i]} [{lower[i]:g}, {upper[i]:g}]' for i in range(n)
                       if math.isfinite(lower[i]) or math.isfinite(upper[i]))
    notes.append('actuators (torque): ' + (
        f'disabled {names(on_joints)}' if on_joints else 'none on controlled joints')
        + '; effort as joint torque; drive limits: ' + (limits or 'none in the model'))
    return motor, scale, lower, upper


# ------------------------------------------------------------------ time step
def choose_timestep(spec: Any, period: float | None, substeps: int, notes: list[str]) -> None:
    """Set ``spec``'s timestep for control period ``period`` (s; None: keep the model's)
    and ``substeps`` (``mujoco.substeps``; 0: automatic)."""
    dt = float(spec.option.timestep)
    if substeps < 0:
        raise ValueError(f'mujoco.substeps: {substeps!r} must be >= 0 (0: automatic)')
    if period is None:
        if substeps:
            raise ValueError('mujoco.substeps: needs sample_period (the control period)')
        notes.append(f"timestep: {dt * 1e3:g} ms (the model's)")
        return
    ratio = period / dt
    if substeps:
        new, why = period / substeps, f'L/{substeps} (mujoco.substeps)'
    elif abs(ratio - round(ratio)) <= PERIOD_TOLERANCE * ratio and round(ratio) >= 1:
        notes.append(f"timestep: {dt * 1e3:g} ms (the model's), "
                     f'{round(ratio)} per L = {period * 1e3:g} ms')
        return
    else:
        k = max(1, math.ceil(ratio - PERIOD_TOLERANCE * ratio))
        new, why = period / k, (f"L/{k}: the model's {dt * 1e3:g} ms does not divide "
                                f'L = {period * 1e3:g} ms; set mujoco.substeps to choose')
    spec.option.timestep = new
    notes.append(f'timestep: {new * 1e3:g} ms = {why}')


def split_period(timestep: float, duration: float) -> tuple[int, float]:
    """``duration`` as n whole timesteps of ``timestep`` and a rest (s; 0 when it is a
    whole number)."""
    ratio = duration / timestep
    n = round(ratio)
    if n >= 1 and abs(n * timestep - duration) <= PERIOD_TOLERANCE * duration:
        return n, 0.0
    n = math.floor(ratio)
    return n, duration - n * timestep
