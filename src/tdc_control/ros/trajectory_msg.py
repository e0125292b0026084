"""``trajectory_msgs/JointTrajectory`` → :class:`tdc_control.reference.trajectory.Trajectory`,
the plain data the pure loop checks and starts."""

from __future__ import annotations

from typing import Any

from tdc_control.reference.trajectory import Trajectory, TrajectoryPoint
from tdc_control.ros.stamps import stamp_to_ns


def from_msg(msg: Any) -> Trajectory:
    """Plain data from a ``trajectory_msgs/JointTrajectory`` (read by attribute; every
    length and value is left to :func:`tdc_control.reference.trajectory.check_trajectory`)."""
    return Trajectory(tuple(msg.joint_names), tuple(
        TrajectoryPoint(stamp_to_ns(p.time_from_start), tuple(p.positions), tuple(p.velocities),
                        tuple(p.accelerations), tuple(p.effort)) for p in msg.points),
        stamp_to_ns(msg.header.stamp))
