"""ROS 2 plumbing both nodes (and the bag tools) share: QoS, stamps, diagnostics, the
dedicated input thread. The pure parts of the package never import this."""
