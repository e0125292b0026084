"""``~/query_state`` (control_msgs/srv/QueryTrajectoryState) as joint_trajectory_controller
(branch jazzy) serves it: the desired state of the running trajectory at a requested time.

JTC's semantics (``query_state_service``): not active, no trajectory, a time before the
trajectory's start or one at or after its last point are ``success: false`` (JTC logs each as
an error and still fills the state it sampled: the held start, the last point); a time inside
it is the interpolated θ_d, θ̇_d, θ̈_d in the controller's joint order (``name``). The time is on
the clock of the joint_states stamps, which the trajectories run on here.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from tdc_control import interface
from tdc_control.loop.control_loop import ControlLoop
from tdc_control.reference.generators import ReferenceSample
from tdc_control.reference.trajectory import JointTrajectoryReference
from tdc_control.ros.stamps import stamp_to_ns

# why a query fails, by the trajectory's sample status (JointTrajectoryReference.sample)
FAILURES = {
    'none': 'Currently there is no valid trajectory instance.',
    'before': 'Requested sample time is earlier than the current trajectory start time.',
    'done': 'Requested sample time is at or after the current trajectory end time.',
}
NOT_ACTIVE = "Can't sample trajectory. Controller is not active."


@dataclass(frozen=True)
class TrajectoryQuery:
    """The answer to one query: ``sample`` None where there is nothing to sample."""

    success: bool
    message: str
    sample: ReferenceSample | None


def query_trajectory(reference: JointTrajectoryReference | None, active: bool,
                     time_ns: int) -> TrajectoryQuery:
    """The desired state of ``reference`` at ``time_ns`` (module docstring).

    Examples
    --------
    >>> from tdc_control.reference.trajectory import TrajectoryOptions
    >>> query_trajectory(JointTrajectoryReference(('j',), TrajectoryOptions(), 1_000_000),
    ...                  True, 0).message
    'Currently there is no valid trajectory instance.'
    """
    if not active or reference is None:
        return TrajectoryQuery(False, NOT_ACTIVE, None)
    sample, status = reference.sample(time_ns)
    if status == 'ok':
        return TrajectoryQuery(True, '', sample)
    return TrajectoryQuery(False, FAILURES[status], sample)


class QueryStateService:
    """The service on ``node`` (``service``: the node destroys it at cleanup); the loop's
    trajectory read under the node's ``lock``."""

    def __init__(self, node: Any, lock: threading.Lock, loop: Callable[[], ControlLoop | None],
                 active: Callable[[], bool], joints: tuple[str, ...]) -> None:
        from control_msgs.srv import QueryTrajectoryState
        self._lock, self._loop, self._active = lock, loop, active
        self._joints = joints
        self._log = node.get_logger()
        self.service = node.create_service(QueryTrajectoryState, interface.QUERY_STATE,
                                           self._on_request)

    def _on_request(self, request: Any, response: Any) -> Any:
        with self._lock:
            loop = self._loop()
            answer = query_trajectory(None if loop is None else loop.reference.trajectory,
                                      self._active(), stamp_to_ns(request.time))
        response.success, response.message = answer.success, answer.message
        response.name = list(self._joints)
        if answer.sample is not None:
            response.position = np.asarray(answer.sample.position, dtype=float).tolist()
            response.velocity = np.asarray(answer.sample.velocity, dtype=float).tolist()
            response.acceleration = np.asarray(answer.sample.acceleration,
                                               dtype=float).tolist()
        if not answer.success:
            self._log.error(answer.message)
        return response
