"""builtin_interfaces/Time (and Duration) ↔ integer nanoseconds (exact: no float in between)."""

from __future__ import annotations

from typing import Any

NS_PER_S = 1_000_000_000


def stamp_to_ns(stamp: Any) -> int:
    """A ``builtin_interfaces/Time`` or ``Duration`` (``sec``, ``nanosec``) as nanoseconds."""
    return int(stamp.sec) * NS_PER_S + int(stamp.nanosec)


def set_stamp(stamp: Any, ns: int) -> None:
    """Write ``ns`` nanoseconds into a ``builtin_interfaces/Time`` in place."""
    stamp.sec, stamp.nanosec = divmod(ns, NS_PER_S)
