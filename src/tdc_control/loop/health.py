"""What the pure parts report, without ROS: a ``/diagnostics`` status (level, message,
values) and the events a node logs (:class:`EventLog`)."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Protocol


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


class EventLog(Protocol):
    """Where the loop says what happened: ``(logging level, text, throttle key)``. An event
    with a key (its kind: ``'rejected'``, ``'fault'``, …) may be dropped when one of the same
    kind was said within the last second (a 1 kHz loop must not log at 1 kHz); one without
    is always said."""

    def __call__(self, level: int, text: str, throttle_key: str | None) -> None: ...


def silent(level: int, text: str, throttle_key: str | None) -> None:
    """An :class:`EventLog` that says nothing (the default)."""
