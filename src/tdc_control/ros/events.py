"""The pure parts' event logs (``(level, text, throttle key)``) on a node's rclpy logger.

rclpy keys its throttle and its severity to the calling line, so one forwarding function
cannot use them; the throttle here is per event kind instead: at most one message of a
kind per ``period_s``.
"""

from __future__ import annotations

import logging
import time
from typing import Any


class NodeEventLog:
    """An :class:`tdc_control.loop.health.EventLog` writing to ``logger`` (a node's)."""

    def __init__(self, logger: Any, period_s: float = 1.0) -> None:
        self._logger = logger
        self._period_s = period_s
        self._said_at: dict[str, float] = {}

    def __call__(self, level: int, text: str, throttle_key: str | None) -> None:
        if throttle_key is not None:
            now = time.monotonic()
            last = self._said_at.get(throttle_key)
            if last is not None and now - last < self._period_s:
                return
            self._said_at[throttle_key] = now
        if level >= logging.ERROR:
            self._logger.error(text)
        elif level >= logging.WARNING:
            self._logger.warning(text)
        else:
            self._logger.info(text)
