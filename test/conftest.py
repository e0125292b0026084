"""Shared test fixtures.

DDS isolation: every test that starts ROS nodes takes ``ros_env``, an environment with a
ROS_DOMAIN_ID of its own (held by an exclusive lock file for the test's duration, so parallel
test runs and leftover nodes never cross-talk) and discovery limited to localhost.
"""

from __future__ import annotations

import fcntl
import os
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / 'config'
VENV_BIN = Path(sys.executable).parent
LOCK_DIR = Path(os.environ.get('TMPDIR', '/tmp')) / 'tdc_control_domains'


def _claim_domain() -> tuple[int, object]:
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    start = os.getpid() % 100
    for offset in range(100):
        domain = 1 + (start + offset) % 100          # 1..100: safe fastdds port range
        handle = open(LOCK_DIR / f'{domain}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return domain, handle
    raise RuntimeError(f'no free ROS_DOMAIN_ID in 1..100 (locks in {LOCK_DIR})')


@pytest.fixture
def ros_env() -> Iterator[dict[str, str]]:
    """Environment for ROS subprocesses (and this process) on a private domain id."""
    domain, handle = _claim_domain()
    env = dict(os.environ)
    env.update({'ROS_DOMAIN_ID': str(domain), 'ROS_AUTOMATIC_DISCOVERY_RANGE': 'LOCALHOST',
                'RMW_IMPLEMENTATION': 'rmw_fastrtps_cpp', 'PYTHONUNBUFFERED': '1'})
    saved = {k: os.environ.get(k) for k in ('ROS_DOMAIN_ID', 'ROS_AUTOMATIC_DISCOVERY_RANGE',
                                            'RMW_IMPLEMENTATION')}
    os.environ.update({k: env[k] for k in saved})
    try:
        yield env
    finally:
        for key, value in saved.items():
            if value is None:
                os.environ.pop(key, None)
            else:
                os.environ[key] = value
        handle.close()  # type: ignore[attr-defined]


@pytest.fixture
def config_dir() -> Path:
    return CONFIG
