"""The tests that need control_msgs (``~/controller_state`` as its type, the
FollowJointTrajectory server): skipped, saying why, where it is not importable, and failed
instead under ``CI=true`` (:func:`support.vendor.require`: CI builds it, so a skip there would
hide a broken build)."""

from __future__ import annotations

import os

import pytest

from tdc_control.ros import jtc_interfaces


@pytest.fixture
def control_msgs_available() -> None:
    """Skip (fail under CI=true) unless control_msgs' messages and type support load."""
    if jtc_interfaces.available():
        return
    if os.environ.get('CI', '').lower() == 'true':
        pytest.fail(f'CI: {jtc_interfaces.MISSING}', pytrace=False)
    pytest.skip(jtc_interfaces.MISSING)


requires_control_msgs = pytest.mark.usefixtures('control_msgs_available')
