"""``~/controller_state`` as ``control_msgs/msg/JointTrajectoryControllerState``, filled as
joint_trajectory_controller (Jazzy) fills it for an effort interface with position and
velocity states: ``reference`` θ_d, θ̇_d, θ̈_d; ``feedback`` θ, θ̇; ``error`` θ_d − θ,
θ̇_d − θ̇; ``output`` the commanded effort τ; ``header.stamp`` the stamp of the joint state
the command answers.

Written as serialized CDR into a preallocated buffer, as the command is
(:mod:`tdc_control.raw_cdr`): filling an rclpy message checks every element of every array
in Python and converts it again to publish, most of 0.1 ms per tick here. The buffer's
layout is rclpy's own serialisation of a message with a marker in every value, so the bytes
are what rclpy would send (a test decodes them); one layout per combination of the optional
arrays (θ̇_d, θ̈_d, θ̇ given or not), made when first needed.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import Any

import numpy as np

from tdc_control.reference.generators import ReferenceSample

# per-tick arrays, in the order of _Layout.views
_ARRAYS = ('reference.positions', 'reference.velocities', 'reference.accelerations',
           'feedback.positions', 'feedback.velocities', 'error.positions', 'error.velocities',
           'output.effort')
_STAMP_MARKS = (0x5A3C_9E17, 0x3B1D_7F29)        # sec, nanosec: found once in the bytes


def _marker(field: int, joint: int) -> float:
    return 1.0e300 * (1.0 + field / 64.0 + joint / 65536.0)


class _Layout:
    """One serialized message and where each value sits in it."""

    def __init__(self, msg: Any, present: tuple[bool, ...], n: int) -> None:
        from rclpy.serialization import serialize_message
        for k, name in enumerate(_ARRAYS):
            part, field = name.split('.')
            setattr(getattr(msg, part), field,
                    [_marker(k, j) for j in range(n)] if present[k] else [])
        msg.header.stamp.sec, msg.header.stamp.nanosec = _STAMP_MARKS
        data = serialize_message(msg)
        self.buffer = bytearray(data)
        self.views: list[np.ndarray | None] = []
        for k in range(len(_ARRAYS)):
            if not present[k]:
                self.views.append(None)
                continue
            offset = self._find(data, struct.pack('<d', _marker(k, 0)))
            view = np.frombuffer(self.buffer, dtype='<f8', count=n, offset=offset)
            assert [float(v) for v in view] == [_marker(k, j) for j in range(n)]
            self.views.append(view)
        self.stamp_offset = self._find(data, struct.pack('<iI', *_STAMP_MARKS))

    @staticmethod
    def _find(data: bytes, pattern: bytes) -> int:
        offset = data.find(pattern)
        if offset < 0 or data.find(pattern, offset + 1) >= 0:
            raise RuntimeError('controller_state: a marker is not found exactly once in the '
                               'serialized message')
        return offset


class ControllerStateMessage:
    """The message for ``joints`` (requires control_msgs,
    :mod:`tdc_control.ros.jtc_interfaces`)."""

    def __init__(self, joints: Sequence[str]) -> None:
        from control_msgs.msg import JointTrajectoryControllerState
        self.msg_type = JointTrajectoryControllerState
        self.joints = list(joints)
        self._layouts: dict[tuple[bool, ...], _Layout] = {}

    def _layout(self, present: tuple[bool, ...]) -> _Layout:
        layout = self._layouts.get(present)
        if layout is None:
            msg = self.msg_type()
            msg.joint_names = self.joints
            layout = self._layouts[present] = _Layout(msg, present, len(self.joints))
        return layout

    def fill(self, stamp_ns: int, reference: ReferenceSample, position: np.ndarray,
             velocity: np.ndarray | None, effort: np.ndarray) -> bytes:
        """The serialized message of one tick."""
        moving = velocity is not None and reference.velocity is not None
        values = (reference.position, reference.velocity, reference.acceleration, position,
                  velocity if moving else None, reference.position - position,
                  reference.velocity - velocity if moving else None,  # type: ignore[operator]
                  effort)
        layout = self._layout(tuple(v is not None for v in values))
        for view, value in zip(layout.views, values):
            if view is not None:
                view[:] = value
        sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
        struct.pack_into('<iI', layout.buffer, layout.stamp_offset, sec, nanosec)
        return bytes(layout.buffer)

    def message(self, data: bytes) -> Any:
        """The message object of serialized bytes (for tests and tools)."""
        from rclpy.serialization import deserialize_message
        return deserialize_message(data, self.msg_type)
