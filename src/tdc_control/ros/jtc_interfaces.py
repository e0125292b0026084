"""Whether ``control_msgs`` (joint_trajectory_controller's interfaces) can be used here.

On a ROS 2 Jazzy install it comes with the distribution (``ros-jazzy-control-msgs``); on the
pip path it is built from the vendored sources (the Makefile), and a machine without them
runs without what needs it: ``~/controller_state`` then carries the law's state layout
(:mod:`tdc_control.state_layout`) and there is no ``~/follow_joint_trajectory``.
"""

from __future__ import annotations

import functools

MISSING = ('control_msgs is not importable (on the pip path `make` builds it from '
           '../shared/vendor; on a ROS install: apt install ros-jazzy-control-msgs)')


@functools.lru_cache(maxsize=1)
def available() -> bool:
    """True if control_msgs' Python messages import and their type support loads (its
    libraries on the library path), as a publisher of them needs."""
    try:
        from control_msgs.action import FollowJointTrajectory
        from control_msgs.msg import JointTrajectoryControllerState
        for cls in (JointTrajectoryControllerState, FollowJointTrajectory):
            cls.__class__.__import_type_support__()
    except Exception:  # noqa: BLE001 - ImportError, rosidl's UnsupportedTypeSupport, ...
        return False
    return True
