"""What a node's ``/diagnostics`` status says, without ROS: a level, a message, values."""

from __future__ import annotations

import enum
from dataclasses import dataclass


class Level(enum.IntEnum):
    """Diagnostic level; the values are diagnostic_msgs/DiagnosticStatus's."""

    OK = 0
    WARN = 1
    ERROR = 2


@dataclass(frozen=True)
class Health:
    """A report: its level, a one-line message and the key/value pairs."""

    level: Level
    message: str
    values: dict[str, str]
