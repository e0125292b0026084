"""The tests that need control_msgs (``~/controller_state`` as its type, the
FollowJointTrajectory server): skipped, saying why, where it is not importable."""

from __future__ import annotations

import pytest

from tdc_control import jtc_interfaces

requires_control_msgs = pytest.mark.skipif(not jtc_interfaces.available(),
                                           reason=jtc_interfaces.MISSING)
