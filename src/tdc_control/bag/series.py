"""Time series out of a bag (numpy arrays), for ``tdc plot``, ``tdc rerun`` and ``tdc bag stats``.

The live run's (and ``tdc sim --output``'s) topics are ``/joint_states`` and
``/effort_commands`` (sensor_msgs/JointState), ``/tdc_controller/controller_state``
(control_msgs/JointTrajectoryControllerState, as joint_trajectory_controller publishes it)
beside ``/tdc_controller/law_state`` (std_msgs/Float64MultiArray, :mod:`tdc_control.
state_layout`); bags recorded before carry the layout on ``controller_state`` and no
``law_state``, and a bag may carry ``controller_state`` alone: :func:`controller_state_series`
reads any of them. Other people's bags name them
otherwise: :func:`select_loop_topics` takes the names given (``--joint-states``,
``--commands``) or picks each by type when exactly one topic fits.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tdc_control import interface
from tdc_control.bag.cdr import deserialize
from tdc_control.bag.metadata import BagError
from tdc_control.bag.reader import BagReader
from tdc_control.loop.state_layout import unpack

JOINT_STATES = interface.JOINT_STATES_TOPIC
EFFORT_COMMANDS = interface.EFFORT_COMMANDS_TOPIC
CONTROLLER_STATE = interface.CONTROLLER_STATE_TOPIC
LAW_STATE = interface.LAW_STATE_TOPIC
JTC_STATE_TYPE = interface.JTC_STATE_TYPE
JOINT_STATE_TYPE = 'sensor_msgs/msg/JointState'
ARRAY_TYPE = 'std_msgs/msg/Float64MultiArray'
# A command topic carries JointState (efforts by name) or Float64MultiArray (ros2_control's
# JointGroupEffortController: one effort per joint, in the controller's joint order).
COMMAND_TYPES = (JOINT_STATE_TYPE, ARRAY_TYPE)


@dataclass(frozen=True)
class LoopTopics:
    """The control loop's topics in a bag: measured joint states and (if any) commands."""

    joint_states: str
    commands: str | None
    commands_type: str | None


def _looks_like_commands(name: str) -> bool:
    return 'command' in name.lower()


def _listing(reader: BagReader, names: Sequence[str]) -> str:
    return ', '.join(f'{n} ({reader.topics[n].type})' for n in names) or 'none'


def select_loop_topics(bag: BagReader | str | Path, joint_states: str | None = None,
                       commands: str | None = None) -> LoopTopics:
    """The joint-state and command topics of ``bag``: the ones named, else by type.

    Joint states: the one sensor_msgs/msg/JointState topic whose name does not say
    "command". Commands: the one JointState or Float64MultiArray topic whose name says
    "command" (None when there is none). Several candidates, or a named topic that is missing
    or of another type, are a BagError that lists the candidates.
    """
    reader = bag if isinstance(bag, BagReader) else BagReader(bag)
    where = reader.directory if len(reader.paths) != 1 else reader.paths[0]
    topics = reader.topics
    if joint_states is not None:
        if topics.get(joint_states) is None or topics[joint_states].type != JOINT_STATE_TYPE:
            states = [n for n, t in topics.items() if t.type == JOINT_STATE_TYPE]
            found = (f'is a {topics[joint_states].type}' if joint_states in topics
                     else 'is not in the bag')
            raise BagError(f'{where}: --joint-states {joint_states} {found}; '
                           f'{JOINT_STATE_TYPE} topics: {_listing(reader, states)}')
        chosen = joint_states
    else:
        states = [n for n, t in topics.items()
                  if t.type == JOINT_STATE_TYPE and not _looks_like_commands(n)]
        if len(states) != 1:
            raise BagError(f'{where}: {"no" if not states else "more than one"} '
                           f'{JOINT_STATE_TYPE} topic to take as the joint states '
                           f'(candidates: {_listing(reader, states)}; all topics: '
                           f'{_listing(reader, list(topics))}); name it with --joint-states')
        chosen = states[0]
    if commands is not None:
        if topics.get(commands) is None or topics[commands].type not in COMMAND_TYPES:
            found = (f'is a {topics[commands].type}' if commands in topics
                     else 'is not in the bag')
            options = [n for n, t in topics.items() if t.type in COMMAND_TYPES and n != chosen]
            raise BagError(f'{where}: --commands {commands} {found}; expected one of '
                           f'{", ".join(COMMAND_TYPES)}: {_listing(reader, options)}')
        return LoopTopics(chosen, commands, topics[commands].type)
    options = [n for n, t in topics.items()
               if t.type in COMMAND_TYPES and n != chosen and _looks_like_commands(n)]
    if len(options) > 1:
        raise BagError(f'{where}: more than one command topic (candidates: '
                       f'{_listing(reader, options)}); name it with --commands')
    return LoopTopics(chosen, options[0] if options else None,
                      topics[options[0]].type if options else None)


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
    log_time_ns: np.ndarray | None = None

    @property
    def time_s(self) -> np.ndarray:
        return (self.stamp_ns - self.stamp_ns[0]) * 1e-9


def require_topic(reader: BagReader, topic: str, types: Sequence[str] = ()) -> None:
    """``topic`` is in the bag, of one of ``types`` (any if empty), or a BagError."""
    if topic not in reader.topics:
        raise BagError(f'{reader.directory}: no topic {topic} (it has '
                       f'{", ".join(reader.topics) or "no topics"})')
    kind = reader.topics[topic].type
    if types and kind not in types:
        raise BagError(f'{reader.directory}: {topic} is {kind}; expected '
                       f'{" or ".join(types)}')


def _stamp_s(stamp_ns: int) -> str:
    return f'{stamp_ns * 1e-9:.9f} s'


def joint_series(reader: BagReader, topic: str, joints: Sequence[str] | None = None,
                 unique_stamps: bool = True) -> JointSeries:
    """The JointState messages of ``topic`` in ``joints`` order (default: the first
    message's); with ``unique_stamps`` a repeated stamp (a lockstep re-send) keeps the first.

    A BagError names the message (its stamp) that breaks the series: one that lacks a
    joint, a field with another length than the names (an empty field drops that field),
    header stamps that go back or are nearly all the same (a publisher that does not stamp
    its messages), no joint at all."""
    require_topic(reader, topic, (JOINT_STATE_TYPE,))
    stamps: list[int] = []
    log_times: list[int] = []
    rows: dict[str, list[np.ndarray]] = {'position': [], 'velocity': [], 'effort': []}
    present = {name: True for name in rows}
    order: list[int] = []
    last_names: tuple[str, ...] | None = None
    names: tuple[str, ...] = tuple(joints or ())
    seen: set[int] = set()
    total = 0
    for message in reader.messages([topic]):
        msg = deserialize(message.data, message.type)
        total += 1
        stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        if unique_stamps and stamp in seen:
            continue
        seen.add(stamp)
        where = f'{reader.directory}: {topic} at stamp {_stamp_s(stamp)}'
        if stamps and stamp < stamps[-1]:
            raise BagError(f'{where} goes back from {_stamp_s(stamps[-1])}: the tools read '
                           'one run in time order (a restart, or a publisher whose stamps '
                           'are not its time)')
        message_names = tuple(msg.name)
        if not names:
            if not message_names:
                raise BagError(f'{where} names no joints')
            names = message_names
        if message_names != last_names:        # a new name list: find the joints again
            try:
                order = [message_names.index(j) for j in names]
            except ValueError:
                raise BagError(f'{where} names {list(message_names)}, not '
                               f'{list(names)}') from None
            last_names = message_names
        stamps.append(stamp)
        log_times.append(message.log_time_ns)
        for field in rows:
            values = np.asarray(getattr(msg, field), dtype=float)
            if values.size == len(message_names):
                if present[field]:
                    rows[field].append(values[order])
            elif values.size:
                raise BagError(f'{where}: {field} has {values.size} values for '
                               f'{len(message_names)} names {list(message_names)}')
            else:
                present[field] = False
    if not stamps:
        raise BagError(f'{reader.directory}: topic {topic} has no messages')
    if unique_stamps and total >= 10 and len(stamps) < 0.5 * total:
        raise BagError(f'{reader.directory}: {topic}: {total - len(stamps)} of {total} '
                       f'messages repeat an earlier header stamp ({len(stamps)} distinct, '
                       f'from {_stamp_s(stamps[0])}): its publisher does not stamp its '
                       'messages with their time')
    arrays = {f: np.vstack(rows[f]) if present[f] and rows[f] else None for f in rows}
    return JointSeries(topic, names, np.asarray(stamps, dtype=np.int64), arrays['position'],
                       arrays['velocity'], arrays['effort'], np.asarray(log_times, np.int64))


def command_series(reader: BagReader, topics: LoopTopics, states: JointSeries
                   ) -> tuple[np.ndarray, np.ndarray] | None:
    """(stamp_ns, effort (commands, joints)) of the command topic, in the order sent, or
    None without one. A JointState command carries its state's stamp; a Float64MultiArray
    one (no header) is matched to the last joint state received before it."""
    if topics.commands is None:
        return None
    if topics.commands_type == JOINT_STATE_TYPE:
        commands = joint_series(reader, topics.commands, states.joints, unique_stamps=False)
        if commands.effort is None:
            raise BagError(f'{reader.directory}: {topics.commands} carries no efforts')
        return commands.stamp_ns, commands.effort
    assert states.log_time_ns is not None
    stamps, efforts = [], []
    n = len(states.joints)
    for message in reader.messages([topics.commands]):
        values = np.asarray(deserialize(message.data, message.type).data, dtype=float)
        if values.size != n:
            raise BagError(f'{reader.directory}: {topics.commands} holds {values.size} '
                           f'efforts, {states.topic} names {n} joints')
        k = int(np.searchsorted(states.log_time_ns, message.log_time_ns, 'right')) - 1
        if k >= 0:
            stamps.append(int(states.stamp_ns[k]))
            efforts.append(values)
    if not efforts:
        return None
    return np.asarray(stamps, dtype=np.int64), np.vstack(efforts)


def state_topic(reader: BagReader) -> str | None:
    """The bag's topic of the controller's state: ``law_state`` (every field of the law) if it
    has messages, else ``controller_state`` (either type) if it has, else None."""
    for topic in (LAW_STATE, CONTROLLER_STATE):
        if topic in reader.topics and reader.topics[topic].message_count:
            return topic
    return None


def controller_state_series(reader: BagReader, topic: str | None = None
                            ) -> tuple[tuple[str, ...], dict[str, np.ndarray]]:
    """(joints, {field: array (samples, joints)}) of the controller's state (``topic``, or
    :func:`state_topic`'s): the self-describing layout gives every field of
    :data:`tdc_control.loop.state_layout.FIELDS`, a JointTrajectoryControllerState the ones it has
    (``stamp`` from its header, ``reference``, ``position`` = feedback, ``error``,
    ``effort`` = output; ``velocity`` and ``reference_velocity`` where given)."""
    if topic is None:
        topic = state_topic(reader) or CONTROLLER_STATE
    require_topic(reader, topic, (ARRAY_TYPE, JTC_STATE_TYPE))
    joints: tuple[str, ...] = ()
    columns: dict[str, list[np.ndarray]] = {}
    jtc = reader.topics[topic].type == JTC_STATE_TYPE
    for message in reader.messages([topic]):
        msg = deserialize(message.data, message.type)
        try:
            joints, table = _jtc_fields(msg) if jtc else _layout_fields(msg)
        except ValueError as exc:
            raise BagError(f'{reader.directory}: {topic}: {exc}') from None
        for name, values in table.items():
            columns.setdefault(name, []).append(values)
    if not columns:
        raise BagError(f'{reader.directory}: topic {topic} has no messages')
    lengths = {name: len(rows) for name, rows in columns.items()}
    count = max(lengths.values())
    return joints, {name: np.vstack(rows) for name, rows in columns.items()
                    if len(rows) == count}


def _layout_fields(msg: Any) -> tuple[tuple[str, ...], dict[str, np.ndarray]]:
    dims = msg.layout.dim
    if len(dims) < 2:
        raise ValueError(f'layout has {len(dims)} dimensions, expected 2 (fields, joints)')
    return unpack(dims[0].label, dims[1].label, msg.data)


def _jtc_fields(msg: Any) -> tuple[tuple[str, ...], dict[str, np.ndarray]]:
    joints = tuple(msg.joint_names)
    n = len(joints)
    stamp_s = msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9
    table = {'stamp': np.full(n, stamp_s)}
    for name, values in (('reference', msg.reference.positions),
                         ('position', msg.feedback.positions),
                         ('error', msg.error.positions), ('effort', msg.output.effort),
                         ('velocity', msg.feedback.velocities),
                         ('reference_velocity', msg.reference.velocities)):
        values = np.asarray(values, dtype=float)
        if values.size == n:
            table[name] = values
        elif values.size and name in ('reference', 'position', 'error', 'effort'):
            raise ValueError(f'{values.size} {name} values for {n} joints {list(joints)!r}')
    return joints, table


def loop_series(reader: BagReader, joint_states: str | None = None,
                commands: str | None = None
                ) -> tuple[LoopTopics, JointSeries, tuple[np.ndarray, np.ndarray] | None]:
    """A recorded loop's topics (:func:`select_loop_topics`), its joint states and its
    commands (:func:`command_series`; None without a command topic or without positions)."""
    topics = select_loop_topics(reader, joint_states, commands)
    states = joint_series(reader, topics.joint_states)
    sent = command_series(reader, topics, states) if states.position is not None else None
    return topics, states, sent
