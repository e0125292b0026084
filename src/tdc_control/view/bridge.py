"""The rclpy side of ``tdc view``: subscribe to the loop's topics, log them on Foxglove channels.

Every ``poll_s`` the graph is searched for the view's topics (:data:`SUBSCRIBED_TOPICS`) that
have a publisher; each gets a best-effort subscription (matches reliable and best-effort publishers
and never holds a publisher back: a view must not slow the loop it watches) taking the raw
CDR bytes. Those are logged unchanged on a ``cdr`` channel with the type's ``ros2msg``
definition; the law's state layout (``~/law_state``, or an older controller's
``~/controller_state``) is logged as JSON with its fields named
(:func:`~tdc_control.view.channels.named_state`) on the channel ``/tdc_controller/law_state``.
A message's log time is its reception time as the middleware stamps it (wall clock, ns), so the
app's timeline runs with the wall clock in lockstep and real-time runs alike; the tick's own
stamp is in the message.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from typing import Any

from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message

from tdc_control.bag import schema
from tdc_control.optional import FOXGLOVE, require
from tdc_control.ros.input import RawTaker, single_type, take_all
from tdc_control.view.channels import (
    CONTROLLER_STATE_NAME,
    LAW_STATE_NAME,
    VIEW_NAMES,
    named_state,
    state_schema,
)

DEPTH = 100
STATE_TYPE = 'std_msgs/msg/Float64MultiArray'


class ViewBridge:
    """Bridge ``topics`` of ``node``'s graph onto the Foxglove ``context`` (its server)."""

    def __init__(self, node: Node, context: Any, topics: Sequence[str] = VIEW_NAMES,
                 poll_s: float = 0.2, announce: Callable[[str], None] | None = None) -> None:
        foxglove = require(FOXGLOVE)
        self._foxglove = foxglove
        self.node = node
        self.context = context
        # resolved as the loop's nodes resolve theirs: the node's namespace, remapping rules
        self.topics = tuple(node.resolve_topic_name(name) for name in topics)
        self.law_state_topic = node.resolve_topic_name(LAW_STATE_NAME)
        self.controller_state_topic = node.resolve_topic_name(CONTROLLER_STATE_NAME)
        self._state_topics = (self.law_state_topic, self.controller_state_topic)
        self.channels: dict[str, Any] = {}
        self.received: dict[str, int] = {topic: 0
                                         for topic in (*self.topics, self.law_state_topic)}
        self._subscriptions: dict[str, Any] = {}
        self._takers: list[RawTaker] = []
        self._announce = announce
        self._qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
                               reliability=ReliabilityPolicy.BEST_EFFORT,
                               durability=DurabilityPolicy.VOLATILE)
        self._timer = node.create_timer(poll_s, self.discover)
        self.discover()

    def discover(self) -> None:
        """Subscribe to every view topic that has a publisher now."""
        graph = self.node.get_topic_names_and_types()
        published = {name for name, _ in graph if self.node.count_publishers(name)}
        for name, types in graph:
            if name not in self.topics or name in self._subscriptions:
                continue
            type_name = single_type(self.node, name, types, 'viewing')
            if type_name is None or name not in published:
                continue
            if (name == self.controller_state_topic and type_name == STATE_TYPE
                    and self.law_state_topic in published):
                self._subscriptions[name] = None     # the layout again: ~/law_state has it
                continue
            self._subscribe(name, type_name)

    def _subscribe(self, name: str, type_name: str) -> None:
        try:
            cls = schema.message_class(type_name)
            definition = schema.message_definition(type_name)
        except ValueError as exc:
            self.node.get_logger().warning(f'not viewing {name}: {exc}')
            self._subscriptions[name] = None
            return
        if name in self._state_topics and type_name == STATE_TYPE:
            if self.law_state_topic in self.channels:    # fed already (one layout at a time)
                self._subscriptions[name] = None
                return
            # Advertised now, before the first tick, so that a client is subscribed by then.
            # the named channel: ~/law_state's name, whichever topic carries the layout
            self.channels[self.law_state_topic] = self._foxglove.Channel(
                self.law_state_topic, schema=state_schema(), context=self.context)
            callback = self._on_state
        else:
            channel = self._foxglove.Channel(
                name, schema=self._foxglove.Schema(name=type_name, encoding='ros2msg',
                                                   data=definition.encode()),
                message_encoding='cdr', context=self.context)
            self.channels[name] = channel

            def callback(data: bytes, info: dict[str, Any]) -> None:
                channel.log(data, log_time=int(info['received_timestamp']))
                self.received[name] += 1

        def taken(data: bytes, info: dict[str, Any]) -> None:
            callback(data, info)
            take_all(self._takers)      # the rest queued, from every topic (recorder's way)
        subscription = self.node.create_subscription(
            cls, name, taken, self._qos, raw=True)  # type: ignore[arg-type]
        self._subscriptions[name] = subscription
        self._takers.append((subscription, cls, callback))
        if self._announce is not None:
            self._announce(f'viewing {name} ({type_name})')

    def _on_state(self, data: bytes, info: dict[str, Any]) -> None:
        from std_msgs.msg import Float64MultiArray
        self.received[self.law_state_topic] += 1
        channel = self.channels[self.law_state_topic]
        if not channel.has_sinks():     # nobody watches: skip the decoding
            return
        msg = deserialize_message(data, Float64MultiArray)
        try:
            labels = [dim.label for dim in msg.layout.dim]
            if len(labels) < 2:
                raise ValueError(f'controller_state: {len(labels)} layout dimensions, '
                                 'expected 2 (fields, joints)')
            _, message = named_state(labels[0], labels[1], msg.data)
        except ValueError as exc:
            self.node.get_logger().warning(f'{self.law_state_topic}: not shown: {exc}',
                                           throttle_duration_sec=5.0)
            return
        channel.log(json.dumps(message, allow_nan=False),
                    log_time=int(info['received_timestamp']))
