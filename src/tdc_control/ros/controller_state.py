"""``~/controller_state`` as ``control_msgs/msg/JointTrajectoryControllerState``, filled as
joint_trajectory_controller (Jazzy) fills it for an effort interface with position and
velocity states: ``reference`` θ_d, θ̇_d, θ̈_d; ``feedback`` θ, θ̇; ``error`` θ_d − θ,
θ̇_d − θ̇; ``output`` the commanded effort τ; ``header.stamp`` the stamp of the joint state
the command answers. One preallocated message, refilled per published tick."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from tdc_control.reference import ReferenceSample


class ControllerStateMessage:
    """The message for ``joints`` (requires control_msgs, :mod:`tdc_control.jtc_interfaces`)."""

    def __init__(self, joints: Sequence[str]) -> None:
        from control_msgs.msg import JointTrajectoryControllerState
        self.msg: Any = JointTrajectoryControllerState()
        self.msg.joint_names = list(joints)

    def fill(self, stamp_ns: int, reference: ReferenceSample, position: np.ndarray,
             velocity: np.ndarray | None, effort: np.ndarray) -> Any:
        """The message of one tick (the same object each time)."""
        msg = self.msg
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(stamp_ns), 1_000_000_000)
        msg.reference.positions = reference.position.tolist()
        msg.reference.velocities = _values(reference.velocity)
        msg.reference.accelerations = _values(reference.acceleration)
        msg.feedback.positions = position.tolist()
        msg.error.positions = (reference.position - position).tolist()
        if velocity is not None and reference.velocity is not None:
            msg.feedback.velocities = velocity.tolist()
            msg.error.velocities = (reference.velocity - velocity).tolist()
        else:
            msg.feedback.velocities = []
            msg.error.velocities = []
        msg.output.effort = effort.tolist()
        return msg


def _values(values: np.ndarray | None) -> list[float]:
    return [] if values is None else values.tolist()
