"""What ``tdc view`` offers a Foxglove client, and the named form of ``~/controller_state``.

The plant's and the controller's ROS 2 topics go through unchanged: their CDR bytes, with the
type's ``ros2msg`` definition as schema (as foxglove_bridge and rosbag2 give them), so the
Foxglove app decodes them itself (its Diagnostics panels read ``/diagnostics`` directly).
The law's state (``~/law_state``) is a ``Float64MultiArray`` whose meaning sits in its layout
labels (:mod:`tdc_control.state_layout`); the view sends it as JSON with the fields named, one
object per joint, so a plot path reads ``/tdc_controller/law_state.joints.joint1.error``. A
controller of before ``~/law_state`` published that layout on ``~/controller_state``: the view
shows it on the same named channel. A ``control_msgs`` ``~/controller_state`` goes through as
the other ROS topics do.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from tdc_control import interface
from tdc_control.loop.state_layout import FIELDS, unpack

# the named channel of the law's state, and the ROS topic of its name that feeds it
STATE_TOPIC = interface.LAW_STATE_TOPIC
CONTROLLER_STATE_TOPIC = interface.CONTROLLER_STATE_TOPIC
# The ROS topics the view forwards as they are (CDR, ros2msg schema).
PASSTHROUGH_TOPICS = ('/joint_states', '/effort_commands', '/diagnostics')
VIEW_TOPICS = (*PASSTHROUGH_TOPICS, STATE_TOPIC)
# The names the view node resolves in its namespace, with its remapping rules, as the loop's
# nodes resolve theirs (the controller's ``~/law_state`` is ``NS/tdc_controller/law_state``);
# in the root namespace without rules they are VIEW_TOPICS and ~/controller_state
# (control_msgs' type: forwarded too; the layout of an older controller: shown on the named
# channel).
LAW_STATE_NAME = f'{interface.CONTROLLER_NODE}/law_state'
CONTROLLER_STATE_NAME = f'{interface.CONTROLLER_NODE}/controller_state'
VIEW_NAMES = ('joint_states', 'effort_commands', '/diagnostics', LAW_STATE_NAME,
              CONTROLLER_STATE_NAME)
STATE_SCHEMA_NAME = 'tdc_control/ControllerState'
# Per joint: every field of the state layout but the stamp, which is the message's own.
JOINT_FIELDS = tuple(name for name in FIELDS if name != 'stamp')


def named_state(field_label: str, joint_label: str, data: Sequence[float]
                ) -> tuple[tuple[str, ...], dict[str, Any]]:
    """(joints, message) for one ``~/controller_state`` sample: ``{'stamp_s': t, 'joints':
    {joint: {field: value}}}``, every value the published float64 unchanged (a non-finite
    one, which JSON cannot carry, as null)."""
    joints, values = unpack(field_label, joint_label, data)
    message = {'stamp_s': _number(values['stamp'][0]) if 'stamp' in values else None,
               'joints': {joint: {name: _number(column[j]) for name, column in values.items()
                                  if name != 'stamp'}
                          for j, joint in enumerate(joints)}}
    return joints, message


def _number(value: float) -> float | None:
    number = float(value)
    return number if math.isfinite(number) else None


def state_schema(fields: Sequence[str] = JOINT_FIELDS) -> dict[str, Any]:
    """The JSON schema of :func:`named_state`'s messages: any joints (known only once the
    first sample's labels arrive), each with these fields."""
    joint = {'type': 'object', 'properties': {name: {'type': ['number', 'null']}
                                              for name in fields}}
    return {'title': STATE_SCHEMA_NAME, 'type': 'object',
            'properties': {'stamp_s': {'type': 'number', 'description': 'tick stamp, s'},
                           'joints': {'type': 'object', 'additionalProperties': joint}}}
