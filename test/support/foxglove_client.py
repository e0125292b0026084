"""A Foxglove WebSocket client of the tests' own (no tests here): what the Foxglove app does.

Speaks the Foxglove WebSocket protocol (https://github.com/foxglove/ws-protocol, spec v1;
the SDK's servers name it ``foxglove.sdk.v1``, identical to ``foxglove.websocket.v1`` but for
the name): reads ``serverInfo`` and ``advertise``, sends ``subscribe``, and splits the binary
``messageData`` frames (opcode 0x01, uint32 subscription id, uint64 log time in ns, payload,
little-endian).
"""

from __future__ import annotations

import json
import struct
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

SUBPROTOCOL = 'foxglove.sdk.v1'
MESSAGE_DATA = 0x01
_HEADER = struct.Struct('<BIQ')
# Subscribe a moment after an advertisement, as the app does (it renders first): the SDK's
# server may not yet know a channel it has just advertised ("unknown channel").
SUBSCRIBE_DELAY_S = 0.2


@dataclass
class Received:
    log_time_ns: int
    payload: bytes


@dataclass
class FoxgloveClient:
    url: str
    server_info: dict[str, Any] = field(default_factory=dict)
    channels: dict[int, dict[str, Any]] = field(default_factory=dict)   # by channel id
    messages: dict[str, list[Received]] = field(default_factory=dict)   # by topic
    _subscribed: dict[int, str] = field(default_factory=dict)           # sub id → topic
    _pending: list[tuple[float, int]] = field(default_factory=list)     # (due, channel id)
    _socket: Any = None

    def __enter__(self) -> FoxgloveClient:
        self._socket = connect(self.url, subprotocols=[SUBPROTOCOL], proxy=None,
                               open_timeout=10.0).__enter__()
        assert self._socket.subprotocol == SUBPROTOCOL
        self.server_info = json.loads(self._socket.recv(timeout=10.0))
        assert self.server_info['op'] == 'serverInfo', self.server_info
        return self

    def __exit__(self, *exc: Any) -> None:
        self._socket.close()        # closing a closed connection is allowed

    def channels_by_topic(self) -> dict[str, dict[str, Any]]:
        return {c['topic']: c for c in self.channels.values()}

    def subscribed_topics(self) -> set[str]:
        return set(self._subscribed.values())

    def topic_channel(self, topic: str) -> dict[str, Any] | None:
        found = [c for c in self.channels.values() if c['topic'] == topic]
        return found[-1] if found else None

    def run_until(self, done: Callable[[], bool], timeout_s: float,
                  topics: tuple[str, ...]) -> bool:
        """Read frames, subscribing to each advertised channel of ``topics``, until
        ``done()`` or ``timeout_s``."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline and not done():
            self._subscribe_due()
            try:
                frame = self._socket.recv(timeout=0.2)
            except TimeoutError:
                continue
            except ConnectionClosed:         # the server stopped
                break
            if isinstance(frame, bytes):
                opcode, subscription, log_time = _HEADER.unpack_from(frame)
                if opcode == MESSAGE_DATA and subscription in self._subscribed:
                    self.messages.setdefault(self._subscribed[subscription], []).append(
                        Received(log_time, frame[_HEADER.size:]))
                continue
            message = json.loads(frame)
            if message['op'] == 'advertise':
                for channel in message['channels']:
                    self.channels[channel['id']] = channel
                    if channel['topic'] in topics:
                        self._pending.append((time.monotonic() + SUBSCRIBE_DELAY_S,
                                              channel['id']))
            elif message['op'] == 'unadvertise':
                for channel_id in message['channelIds']:
                    self.channels.pop(channel_id, None)
        return done()

    def _subscribe_due(self) -> None:
        now = time.monotonic()
        due = [channel for at, channel in self._pending if at <= now]
        self._pending = [(at, channel) for at, channel in self._pending if at > now]
        new = []
        for channel in due:
            if channel in self.channels:
                subscription = len(self._subscribed) + 1
                self._subscribed[subscription] = self.channels[channel]['topic']
                new.append({'id': subscription, 'channelId': channel})
        if new:
            self._socket.send(json.dumps({'op': 'subscribe', 'subscriptions': new}))
