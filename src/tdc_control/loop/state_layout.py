"""The layout of ``~/controller_state``: one self-describing ``std_msgs/Float64MultiArray``.

No custom message type is needed (none can be built from the wheels), and a bag alone explains
a run: ``layout.dim[0]`` is the field axis, its label ``fields:reference,position,...``;
``layout.dim[1]`` the joint axis, label ``joints:joint1,joint2``. ``data`` is row-major
(field, joint): value of field f for joint j is ``data[f * n_joints + j]``. The first field is
the tick's stamp in seconds (the same for every joint), so the array is also time-stamped.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tdc_control.laws.base import LawInternals

FIELDS = ('stamp', 'reference', 'position', 'error', 'error_star', 'time_delay_estimate',
          'effort_unsaturated', 'effort')
FIELD_PREFIX = 'fields:'
JOINT_PREFIX = 'joints:'


@dataclass(frozen=True)
class StateLayout:
    """Labels and sizes of the two dimensions, as they go into MultiArrayLayout.dim."""

    field_label: str
    joint_label: str
    n_fields: int
    n_joints: int


def layout_for(joint_names: Sequence[str]) -> StateLayout:
    return StateLayout(FIELD_PREFIX + ','.join(FIELDS), JOINT_PREFIX + ','.join(joint_names),
                       len(FIELDS), len(joint_names))


def pack(stamp_s: float, internals: LawInternals) -> np.ndarray:
    """The ``data`` array for one tick: shape (fields × joints,), row-major by field."""
    n = internals.position.shape[0]
    return np.concatenate((np.full(n, stamp_s), internals.reference, internals.position,
                           internals.error, internals.error_star,
                           internals.time_delay_estimate, internals.effort_unsaturated,
                           internals.effort))


def unpack(field_label: str, joint_label: str, data: Sequence[float]
           ) -> tuple[tuple[str, ...], dict[str, np.ndarray]]:
    """Inverse of :func:`pack` from the labels found in a message: (joints, {field: values})."""
    if not field_label.startswith(FIELD_PREFIX) or not joint_label.startswith(JOINT_PREFIX):
        raise ValueError(f'controller_state layout: labels {field_label!r}, {joint_label!r} '
                         f'do not start with {FIELD_PREFIX!r} and {JOINT_PREFIX!r}')
    fields = tuple(field_label[len(FIELD_PREFIX):].split(','))
    joints = tuple(joint_label[len(JOINT_PREFIX):].split(','))
    values = np.asarray(data, dtype=float)
    if values.size != len(fields) * len(joints):
        raise ValueError(f'controller_state: {values.size} values, expected '
                         f'{len(fields)} fields × {len(joints)} joints')
    table = values.reshape(len(fields), len(joints))
    return joints, {name: table[i] for i, name in enumerate(fields)}
