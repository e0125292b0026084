"""One ``diagnostic_msgs/DiagnosticArray`` from a :class:`tdc_control.loop.health.Health`."""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.node import Node

from tdc_control.loop.health import Health, Level

_LEVELS = {Level.OK: DiagnosticStatus.OK, Level.WARN: DiagnosticStatus.WARN,
           Level.ERROR: DiagnosticStatus.ERROR}


def diagnostic_array(node: Node, name: str, health: Health, hardware_id: str
                     ) -> DiagnosticArray:
    """A one-status array stamped with the node's clock, named ``<node>: <name>``."""
    status = DiagnosticStatus(level=_LEVELS[health.level], name=f'{node.get_name()}: {name}',
                              message=health.message, hardware_id=hardware_id,
                              values=[KeyValue(key=k, value=v)
                                      for k, v in health.values.items()])
    array = DiagnosticArray(status=[status])
    array.header.stamp = node.get_clock().now().to_msg()
    return array
