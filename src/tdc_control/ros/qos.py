"""The QoS profiles of the package's topics, each chosen once here.

- :data:`SENSOR`: best effort, depth 1, for the per-tick inputs. Best effort matches both
  reliable (joint_state_broadcaster) and sensor-data publishers; depth 1 because a loop that
  fell behind must answer the newest sample, not work through a queue of stale ones.
- :data:`RELIABLE`: reliable, depth 10 (``/diagnostics``, trajectories).
- :data:`STREAM`: reliable with a deep history for the per-period publishers: a reliable
  reader that stalls (a bag recorder on a busy host) is re-sent what it missed instead of
  losing it once ten newer samples replaced it; KEEP_LAST never blocks the publisher.
- :data:`RECORDS`: :data:`STREAM`, transient local: a record a replay needs from the run's
  first tick (the plant's ``~/applied_commands``), kept for a recorder whose subscription
  matched a few periods late (it discovers topics as they appear).
- :data:`LATCHED`: reliable, transient local, depth 1: the last message of a topic published
  once (``robot_description``, as robot_state_publisher publishes it).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                    reliability=ReliabilityPolicy.BEST_EFFORT)
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE)
STREAM = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                    reliability=ReliabilityPolicy.RELIABLE)
RECORDS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
LATCHED = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                     reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
