"""Shared test fixtures: ``ros_env``, a private DDS domain per test
(:func:`support.ros_env.isolated_ros_env`), and the repository's config folder."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest
from support.control_msgs import control_msgs_available  # noqa: F401  (the fixture)
from support.ros_env import isolated_ros_env

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / 'config'


@pytest.fixture
def ros_env() -> Iterator[dict[str, str]]:
    """Environment for ROS subprocesses (and this process) on a private domain id."""
    with isolated_ros_env() as env:
        yield env


@pytest.fixture
def config_dir() -> Path:
    return CONFIG
