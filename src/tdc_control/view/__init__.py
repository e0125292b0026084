"""The live view: ROS 2 topics of a running loop bridged onto a Foxglove WebSocket server.

:mod:`~tdc_control.view.channels` (pure) names the channels and turns ``~/controller_state``
into a message with named fields, :mod:`~tdc_control.view.layout` (pure) writes the Foxglove
layout on those channels, :mod:`~tdc_control.view.bridge` is the rclpy side.
"""
