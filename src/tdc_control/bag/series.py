"""Time series out of a bag (numpy arrays), for ``tdc plot`` and ``tdc rerun``.

Topics and types are the live run's (and ``tdc sim --output``'s): ``/joint_states`` and
``/effort_commands`` (sensor_msgs/JointState), ``/tdc_controller/controller_state``
(std_msgs/Float64MultiArray, :mod:`tdc_control.state_layout`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from tdc_control import interface
from tdc_control.bag.cdr import deserialize
from tdc_control.bag.metadata import BagError
from tdc_control.bag.reader import BagReader
from tdc_control.state_layout import unpack

JOINT_STATES = interface.JOINT_STATES_TOPIC
EFFORT_COMMANDS = interface.EFFORT_COMMANDS_TOPIC
CONTROLLER_STATE = interface.CONTROLLER_STATE_TOPIC


@dataclass
class JointSeries:
    """One JointState topic: stamps (ns), and per field an array (samples, joints) or None
    where the messages leave the field empty."""

    topic: str
    joints: tuple[str, ...]
    stamp_ns: np.ndarray
    position: np.ndarray | None
    velocity: np.ndarray | None
    effort: np.ndarray | None

    @property
    def time_s(self) -> np.ndarray:
        return (self.stamp_ns - self.stamp_ns[0]) * 1e-9


def _require(reader: BagReader, topic: str) -> None:
    if topic not in reader.topics:
        raise BagError(f'{reader.directory}: no topic {topic} (it has '
                       f'{", ".join(reader.topics) or "no topics"})')


def joint_series(reader: BagReader, topic: str, joints: Sequence[str] | None = None,
                 unique_stamps: bool = True) -> JointSeries:
    """The JointState messages of ``topic`` in ``joints`` order (default: the first
    message's); with ``unique_stamps`` a repeated stamp (a lockstep re-send) keeps the first."""
    _require(reader, topic)
    stamps: list[int] = []
    rows: dict[str, list[np.ndarray]] = {'position': [], 'velocity': [], 'effort': []}
    present = {name: True for name in rows}
    order: list[int] | None = None
    names: tuple[str, ...] = tuple(joints or ())
    seen: set[int] = set()
    for message in reader.messages([topic]):
        msg = deserialize(message.data, message.type)
        stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        if unique_stamps and stamp in seen:
            continue
        seen.add(stamp)
        if not names:
            names = tuple(msg.name)
        if order is None or len(msg.name) != len(order):
            try:
                order = [list(msg.name).index(j) for j in names]
            except ValueError:
                raise BagError(f'{reader.directory}: {topic} at stamp {stamp * 1e-9:.9f} s '
                               f'names {list(msg.name)}, not {list(names)}') from None
        stamps.append(stamp)
        for field in rows:
            values = np.asarray(getattr(msg, field), dtype=float)
            if values.size == len(msg.name) and present[field]:
                rows[field].append(values[order])
            else:
                present[field] = False
    if not stamps:
        raise BagError(f'{reader.directory}: topic {topic} has no messages')
    arrays = {f: np.vstack(rows[f]) if present[f] and rows[f] else None for f in rows}
    return JointSeries(topic, names, np.asarray(stamps, dtype=np.int64), arrays['position'],
                       arrays['velocity'], arrays['effort'])


def controller_state_series(reader: BagReader, topic: str = CONTROLLER_STATE
                            ) -> tuple[tuple[str, ...], dict[str, np.ndarray]]:
    """(joints, {field: array (samples, joints)}) from the self-describing state array."""
    _require(reader, topic)
    joints: tuple[str, ...] = ()
    columns: dict[str, list[np.ndarray]] = {}
    for message in reader.messages([topic]):
        msg = deserialize(message.data, message.type)
        dims = msg.layout.dim
        if len(dims) < 2:
            raise BagError(f'{reader.directory}: {topic}: layout has {len(dims)} dimensions, '
                           'expected 2 (fields, joints)')
        try:
            joints, table = unpack(dims[0].label, dims[1].label, msg.data)
        except ValueError as exc:
            raise BagError(f'{reader.directory}: {topic}: {exc}') from None
        for name, values in table.items():
            columns.setdefault(name, []).append(values)
    if not columns:
        raise BagError(f'{reader.directory}: topic {topic} has no messages')
    return joints, {name: np.vstack(rows) for name, rows in columns.items()}
