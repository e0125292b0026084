"""The life of a command-line tool's node (``tdc bag record``, ``tdc bag play``), once.

A tool finishes its work on SIGINT/SIGTERM (a bag closed cleanly, acknowledgements awaited)
instead of having rclpy raise inside it, so it installs handlers of its own and initialises
rclpy without its signal handlers. Nodes that only spin use
:func:`tdc_control.ros.params.run_node`.
"""

from __future__ import annotations

import signal
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from typing import Any

import rclpy
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

SignalHandler = Callable[[int, Any], None]


class StopFlag:
    """Set by SIGINT/SIGTERM (:meth:`handlers`); the tool's loop polls :attr:`is_set`."""

    def __init__(self) -> None:
        self.is_set = False

    def set(self, signum: int = 0, frame: Any = None) -> None:
        self.is_set = True

    def handlers(self) -> dict[signal.Signals, SignalHandler]:
        return {signal.SIGINT: self.set, signal.SIGTERM: self.set}


@contextmanager
def tool_node(name: str, handlers: Mapping[signal.Signals, SignalHandler],
              ros_args: Sequence[str] = ()) -> Iterator[Node]:
    """Install ``handlers`` (signal → handler), init rclpy without its own handlers (with
    ``ros_args``, what follows ``--ros-args``: namespace, remapping rules), and yield a node
    without parameter services or rosout; on the way out destroy the node, shut rclpy down
    and put the previous handlers back (also on an exception)."""
    previous = {sig: signal.signal(sig, handler) for sig, handler in handlers.items()}
    node = None
    try:
        rclpy.init(args=[name, '--ros-args', *ros_args] if ros_args else None,
                   signal_handler_options=SignalHandlerOptions.NO)
        node = rclpy.create_node(name, start_parameter_services=False, enable_rosout=False)
        yield node
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
