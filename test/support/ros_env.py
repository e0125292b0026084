"""A private DDS domain for a test's processes and its own nodes (no tests here).

Every test that starts ROS nodes takes ``ros_env`` (conftest) or a module's tests share
``module_ros_env`` (support.ros): an environment with a ROS_DOMAIN_ID of its own, held by an
exclusive lock file for the test's duration (``tdc demo`` claims domains the same way), so
parallel test runs and leftover nodes never cross-talk, and discovery limited to localhost.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

from tdc_control.ros.processes import private_domain

_KEYS = ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE', 'RMW_IMPLEMENTATION')


@contextmanager
def isolated_ros_env() -> Iterator[dict[str, str]]:
    """A private domain for subprocesses, and for this process's own nodes too."""
    base = {k: v for k, v in os.environ.items() if k != 'ROS_DOMAIN_ID'}
    base['RMW_IMPLEMENTATION'] = 'rmw_fastrtps_cpp'
    saved = {k: os.environ.get(k) for k in _KEYS}
    with private_domain(base) as env:
        os.environ.update({k: env[k] for k in _KEYS})
        try:
            yield env
        finally:
            for key, value in saved.items():
                if value is None:
                    os.environ.pop(key, None)
                else:
                    os.environ[key] = value
