"""The per-tick input of a node on a thread of its own (:class:`DedicatedSubscription`)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterable
from typing import Any

import rclpy
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.node import Node

from tdc_control.ros.realtime import set_thread_priority

# A raw subscription, its message type and what takes each message: (bytes, message info).
RawTaker = tuple[Any, type, Callable[[bytes, dict[str, Any]], None]]


def take_all(takers: Iterable[RawTaker]) -> None:
    """Take every message queued on each raw subscription and hand it to its taker.

    For a node that follows many busy topics through an executor (``tdc bag record``,
    ``tdc view``): the executor hands over one message per wake-up and rebuilds its wait
    set each time (most of a millisecond here), which a 1 kHz loop's few topics outrun;
    called from any one subscription's callback, this takes the rest, from all topics, in
    one go. The reception time the middleware stamps is in each message's info.
    """
    for subscription, msg_type, taker in takers:
        with subscription.handle:
            take = subscription.handle.take_message
            while (taken := take(msg_type, True)) is not None:
                taker(taken[0], taken[1])


class DedicatedSubscription:
    """A subscription served by a thread of its own, outside the executor.

    rclpy's executor rebuilds its wait set from every entity of the node on each wake-up
    (parameter services, QoS event handlers, timers, …): about 0.4 ms per message here,
    which caps a lockstep loop below 1 kHz. The per-tick input of a node gets a one-entity
    wait set instead, waited on by this thread (the GIL is released while waiting), the
    way ``rclpy.wait_for_message`` does it. The subscription lives on a small helper node
    (``<name>_io``: no parameter services, no rosout) that no executor spins; global
    remappings apply to it as to the main node. ``callback`` runs in this thread: guard
    state shared with executor callbacks by a lock.

    ``watchdog = (period_s, check)`` runs ``check`` in this thread at least every period
    (also when no message comes): a timeout check that needs no executor timer, whose
    wake-ups would hold the GIL for a good part of a millisecond, 20 times a second.

    ``raw``: ``callback`` gets the serialized CDR bytes (decoded by the node itself,
    :mod:`tdc_control.raw_cdr`), not a message object.

    ``busy_poll_s`` > 0 (``realtime.busy_poll``): after each batch of messages the thread
    polls the wait set without sleeping (timeout 0) for up to that long, or until the next
    message; its core never enters an idle state between messages, so the next one is
    taken without the wake-up from idle (on a VM: a halt and the hypervisor's round trip).
    The price is that core, spinning at 100 % for that long after every message.
    """

    _count: dict[str, int] = {}

    def __init__(self, node: Node, msg_type: Any, topic: str,
                 callback: Callable[[Any], None], qos: Any, priority: int = 0,
                 watchdog: tuple[float, Callable[[], None]] | None = None,
                 raw: bool = False, busy_poll_s: float = 0.0) -> None:
        name = f'{node.get_name()}_io'
        index = DedicatedSubscription._count.get(name, 0)
        DedicatedSubscription._count[name] = index + 1
        self._io = rclpy.create_node(name + (f'_{index}' if index else ''),
                                     namespace=node.get_namespace(),
                                     context=node.context, start_parameter_services=False,
                                     enable_rosout=False)
        self._logger = node.get_logger()
        self._callback = callback
        self._msg_type = msg_type
        self._raw = raw
        self.subscription = self._io.create_subscription(msg_type, topic, lambda _: None, qos,
                                                         raw=raw)
        self._wake = self._io.create_guard_condition(lambda: None)
        self._running = True
        self._priority = priority
        self._watchdog = watchdog
        self._busy_poll_s = float(busy_poll_s)
        self._thread = threading.Thread(target=self._run, name=f'{topic} input', daemon=True)
        self._thread.start()

    def _run(self) -> None:
        set_thread_priority(self._priority, self._logger)
        context = self._io.context
        handle = self.subscription.handle
        wait_set = _rclpy.WaitSet(1, 1, 0, 0, 0, 0, context.handle)
        period = self._watchdog[0] if self._watchdog is not None else 0.1
        period_ns, busy_poll_s = int(period * 1e9), self._busy_poll_s
        monotonic = time.monotonic
        last_check = monotonic()
        poll_until = 0.0            # busy poll: the end of the window after the last batch
        while self._running and context.ok():
            wait_set.clear_entities()
            wait_set.add_subscription(handle)
            wait_set.add_guard_condition(self._wake.handle)
            wait_set.wait(0 if busy_poll_s and monotonic() < poll_until else period_ns)
            if not self._running:
                break
            if self._watchdog is not None and time.monotonic() - last_check >= period:
                last_check = time.monotonic()
                self._watchdog[1]()
            if handle.pointer not in wait_set.get_ready_entities('subscription'):
                continue
            while self._running:
                taken = handle.take_message(self._msg_type, self._raw)
                if taken is None:
                    break
                try:
                    self._callback(taken[0])
                except Exception as exc:  # noqa: BLE001 - a node never dies on a message
                    self._logger.error(f'{self.subscription.topic_name} callback failed: '
                                       f'{type(exc).__name__}: {exc}',
                                       throttle_duration_sec=1.0)
            if busy_poll_s:
                poll_until = monotonic() + busy_poll_s

    def close(self) -> None:
        self._running = False
        try:
            self._wake.trigger()
        except Exception:  # noqa: BLE001 - context already shut down
            pass
        self._thread.join(2.0)
        self._io.destroy_node()


def single_type(node: Node, name: str, types: list[str], doing: str) -> str | None:
    """The one type ``name`` is published with, or None (warned, throttled) while publishers
    disagree on it: a subscription of one type would miss the others' messages."""
    if len(types) == 1:
        return types[0]
    node.get_logger().warning(f'not {doing} {name} yet: published with {len(types)} types '
                              f'({", ".join(types)})', throttle_duration_sec=5.0)
    return None
