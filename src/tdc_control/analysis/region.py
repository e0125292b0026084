"""Where a loop has to work: poses (a box, the configured reference, a bag's joint_states)
and a payload range, for ``tdc analyze --region`` and ``tdc tune --region``.

``--region`` takes one of

- ``POSE±RANGE`` (or ``POSE+-RANGE``): YAML lists in rad, e.g. ``[0,0.5,0.8]±[0.3]`` (a
  length-1 list broadcasts); the box is sampled by an unscrambled Halton sequence (the same
  poses every run; ``scipy.stats.qmc``) with its centre first;
- ``reference``: the controller config's reference sampled along the run (``--duration``);
- a bag directory: the positions of its ``/joint_states``.

Poses from a reference or a bag are thinned to ``samples`` evenly spaced ones.
``--payload MIN:MAX`` gives ``payloads`` evenly spaced values (both ends included).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tdc_control.params import ConfigError, positive_int
from tdc_control.params_files import yaml_load
from tdc_control.reference.generators import Reference

Array = np.ndarray


def box_samples(lower: Any, upper: Any, count: int) -> Array:
    """``count`` configurations spread over the box [lower, upper] (rad), shape (count, n).

    An unscrambled Halton sequence: the same samples every run. The first sample is the
    box's lower corner; the centre of the box is added as the last one.
    """
    count = positive_int('workspace', count)
    lo = np.asarray(lower, dtype=float).reshape(-1)
    hi = np.asarray(upper, dtype=float).reshape(-1)
    if lo.shape != hi.shape or not (np.isfinite(lo).all() and np.isfinite(hi).all()):
        raise ConfigError(f'joint ranges: lower {lo.tolist()!r}, upper {hi.tolist()!r} must be '
                          'finite and one per joint')
    if (hi < lo).any():
        raise ConfigError(f'joint ranges: lower {lo.tolist()!r} must be <= upper '
                          f'{hi.tolist()!r}')
    from scipy.stats import qmc  # scipy.stats loads in a second: only when sampling
    unit = qmc.Halton(d=lo.size, scramble=False).random(max(count - 1, 1))[:count - 1]
    centre = np.full((1, lo.size), 0.5)
    return lo + np.vstack([unit, centre]) * (hi - lo)


def _joint_list(text: str, name: str, n: int) -> Array:
    try:
        value = yaml_load(text)
    except Exception:
        value = None
    array = np.asarray(value if isinstance(value, list) else [value], dtype=object)
    try:
        numbers = np.asarray(array, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        numbers = np.array([])
    if numbers.size == 1:
        numbers = np.full(n, numbers[0])
    if numbers.shape != (n,) or not np.isfinite(numbers).all():
        raise ConfigError(f'--region: {name} {text!r} must be {n} numbers (rad) or one')
    return numbers


def parse_box(text: str, n: int) -> tuple[Array, Array] | None:
    """``POSE±RANGE`` → (centre, half-range), or None if ``text`` is not of that form."""
    for sep in ('±', '+-'):
        if sep in text:
            pose, _, span = text.partition(sep)
            centre = _joint_list(pose.strip(), 'pose', n)
            half = _joint_list(span.strip(), 'range', n)
            if (half < 0).any():
                raise ConfigError(f'--region: range {span!r} must be >= 0')
            return centre, half
    return None


def thin(poses: Array, count: int) -> Array:
    """At most ``count`` rows, evenly spaced, first and last kept."""
    if len(poses) <= count:
        return poses
    index = np.unique(np.round(np.linspace(0, len(poses) - 1, count)).astype(int))
    return poses[index]


def bag_poses(directory: str, joints: Sequence[str]) -> Array:
    """The joint_states positions of a bag, in ``joints`` order (rad)."""
    from tdc_control.bag.reader import BagReader
    from tdc_control.bag.series import JOINT_STATES, joint_series
    reader = BagReader(directory)
    series = joint_series(reader, JOINT_STATES, list(joints))
    if series.position is None or not len(series.position):
        raise ConfigError(f'--region: {directory!r}: its {JOINT_STATES} has no positions')
    poses = np.asarray(series.position, dtype=float)
    bad = np.flatnonzero(~np.isfinite(poses).all(axis=1))
    if bad.size:
        k = int(bad[0])
        raise ConfigError(f'--region: {directory!r}: {JOINT_STATES} at stamp '
                          f'{series.stamp_ns[k] * 1e-9:.9f} s has position '
                          f'{poses[k].tolist()!r} ({bad.size} such samples); expected finite '
                          'joint angles')
    return poses


def region_poses(text: str | None, controller: Mapping[str, Any], joints: Sequence[str],
                 samples: int, duration_s: float) -> tuple[Array, str]:
    """(poses, description) of ``--region`` (module docstring); None: the reference's
    θ_d(0), where a run starts."""
    n = len(joints)
    samples = positive_int('--samples', samples)
    reference = Reference.from_params(controller, n)
    if text is None:
        start = reference.sample_many(np.zeros(1))[0]
        return np.asarray(start, dtype=float).reshape(1, n), 'the reference at t = 0'
    box = parse_box(text, n)
    if box is not None:
        centre, half = box
        poses = box_samples(centre - half, centre + half, samples) if half.any() else (
            centre.reshape(1, n))
        # The centre first: it is the nominal pose.
        poses = np.vstack([centre, poses[:-1]]) if half.any() else poses
        return poses, f'{text} ({len(poses)} poses)'
    if text == 'reference':
        times = np.arange(0.0, duration_s, 1e-3)
        positions = np.asarray(reference.sample_many(times)[0], dtype=float)
        return thin(positions, samples), f'the reference over {duration_s:g} s'
    if Path(text).is_dir():
        return thin(bag_poses(text, joints), samples), f'the joint_states of {text}'
    raise ConfigError(f'--region: {text!r}: expected POSE±RANGE (e.g. [0,0.5]±[0.2]), '
                      '"reference", or a bag directory')


def parse_payload(text: str | None, count: int = 3) -> list[float | None]:
    """``MIN:MAX`` → ``count`` payloads (kg) from MIN to MAX; ``M``: one; None: [None]."""
    if text is None:
        return [None]
    parts = str(text).split(':')
    try:
        values = [float(p) for p in parts]
    except ValueError:
        values = []
    if len(values) not in (1, 2) or not all(math.isfinite(v) and v >= 0 for v in values):
        raise ConfigError(f'--payload: {text!r}: expected MIN:MAX (kg, >= 0) or one value')
    if len(values) == 1 or values[0] == values[1]:
        return [values[0]]
    if values[1] < values[0]:
        raise ConfigError(f'--payload: {text!r}: MIN must be <= MAX')
    return [float(v) for v in np.linspace(values[0], values[1], max(count, 2))]
