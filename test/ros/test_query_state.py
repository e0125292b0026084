"""``~/query_state`` (ros.query_state): the running trajectory's desired state at a time,
with joint_trajectory_controller's successes and failures; served over DDS in
test_follow_joint_trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from tdc_control.reference.trajectory import (
    JointTrajectoryReference,
    Trajectory,
    TrajectoryOptions,
    TrajectoryPoint,
)
from tdc_control.ros.query_state import FAILURES, NOT_ACTIVE, query_trajectory

MS = 1_000_000
START_NS = 5_000 * MS


def running() -> JointTrajectoryReference:
    """One joint from 0 to 1 rad over 100 ms (linear: positions only), started at 5 s."""
    reference = JointTrajectoryReference(('j',), TrajectoryOptions(), MS)
    reference.hold(np.zeros(1), START_NS)
    trajectory = Trajectory(('j',), (TrajectoryPoint(100 * MS, (1.0,)),))
    assert reference.accept(trajectory, START_NS, np.zeros(1), np.zeros(1)) is not None
    return reference


def test_a_time_inside_the_trajectory_is_its_interpolated_state() -> None:
    answer = query_trajectory(running(), True, START_NS + 25 * MS)
    assert answer.success and answer.message == ''
    assert answer.sample is not None
    np.testing.assert_allclose(answer.sample.position, [0.25], rtol=0, atol=1e-12)
    np.testing.assert_allclose(answer.sample.velocity, [10.0], rtol=0, atol=1e-9)


@pytest.mark.parametrize('offset_ms, status', [(-1, 'before'), (100, 'done'), (250, 'done')])
def test_a_time_outside_the_trajectory_fails_as_jtc(offset_ms: int, status: str) -> None:
    answer = query_trajectory(running(), True, START_NS + offset_ms * MS)
    assert not answer.success and answer.message == FAILURES[status]
    assert answer.sample is not None        # the state sampled there, as JTC fills it


def test_without_a_trajectory_or_inactive_it_fails() -> None:
    empty = JointTrajectoryReference(('j',), TrajectoryOptions(), MS)
    answer = query_trajectory(empty, True, START_NS)
    assert (answer.success, answer.message, answer.sample) == (False, FAILURES['none'], None)
    assert query_trajectory(running(), False, START_NS + MS).message == NOT_ACTIVE
    assert query_trajectory(None, True, START_NS).message == NOT_ACTIVE
