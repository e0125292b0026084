"""A stand-in for the rclpy node an outputs object publishes through: its publishers keep
what they are given (no DDS; no tests here)."""

from __future__ import annotations

from typing import Any


class FakePublisher:
    """Keeps each published message (bytes or message object)."""

    def __init__(self, msg_type: Any, topic: str) -> None:
        self.msg_type, self.topic = msg_type, topic
        self.sent: list[Any] = []

    def publish(self, msg: Any) -> None:
        self.sent.append(msg)


class FakeNode:
    """create_(lifecycle_)publisher and destroy_(lifecycle_)publisher, by topic."""

    def __init__(self, name: str = 'fake') -> None:
        self.name = name
        self.publishers: dict[str, FakePublisher] = {}
        self.lifecycle: set[str] = set()
        self.destroyed: list[FakePublisher] = []

    def get_name(self) -> str:
        return self.name

    def create_publisher(self, msg_type: Any, topic: str, qos: Any) -> FakePublisher:
        self.publishers[topic] = FakePublisher(msg_type, topic)
        return self.publishers[topic]

    def create_lifecycle_publisher(self, msg_type: Any, topic: str, qos: Any) -> FakePublisher:
        self.lifecycle.add(topic)
        return self.create_publisher(msg_type, topic, qos)

    def destroy_publisher(self, publisher: FakePublisher) -> None:
        self.destroyed.append(publisher)

    def destroy_lifecycle_publisher(self, publisher: FakePublisher) -> None:
        self.destroyed.append(publisher)
