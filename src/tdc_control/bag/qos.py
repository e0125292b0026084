"""QoS between rclpy profiles and the version-9 maps bags store, adapted as rosbag2 does.

Recording (``Rosbag2QoS::adapt_request_to_offers``): request reliable only if every publisher
offers it, transient-local only if every publisher does, so that no offer is refused.
Playback (``adapt_offer_to_recorded_offers``): offer the recorded profile when all recorded
offers agree on the policies that decide compatibility, else the default (reliable, volatile).

One deliberate difference: rosbag2 keeps a history of 10; at 1 kHz per topic a short stall of
the Python executor would overwrite samples in so short a queue, so both sides keep the last
:data:`DEPTH` samples (history does not take part in QoS matching, so nothing else changes).
"""

from __future__ import annotations

from typing import Any

from rclpy.duration import Duration
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    LivelinessPolicy,
    QoSProfile,
    ReliabilityPolicy,
)

from tdc_control.bag.metadata import FOXY_INFINITE

DEPTH = 1000
_COMPAT_KEYS = ('reliability', 'durability', 'deadline', 'liveliness',
                'liveliness_lease_duration')


def _duration(value: Duration) -> dict[str, int]:
    sec, nsec = divmod(int(value.nanoseconds), 1_000_000_000)
    return {'sec': sec, 'nsec': nsec}


def _from_duration(value: Any) -> Duration:
    # Foxy-era middlewares wrote "infinite" in three ways; rosbag2 (qos.cpp) reads them all as
    # RMW_DURATION_INFINITE, else the publisher is refused an invalid QoS.
    if (int(value['sec']), int(value['nsec'])) in FOXY_INFINITE:
        return Duration(nanoseconds=2**63 - 1)
    return Duration(nanoseconds=min(int(value['sec']) * 1_000_000_000 + int(value['nsec']),
                                    2**63 - 1))


def profile_to_dict(profile: QoSProfile) -> dict[str, Any]:
    """An rclpy profile (e.g. a publisher's, from the graph) as a version-9 map."""
    return {
        'history': profile.history.name.lower(),
        'depth': int(profile.depth),
        'reliability': profile.reliability.name.lower(),
        'durability': profile.durability.name.lower(),
        'deadline': _duration(profile.deadline),
        'lifespan': _duration(profile.lifespan),
        'liveliness': profile.liveliness.name.lower(),
        'liveliness_lease_duration': _duration(profile.liveliness_lease_duration),
        'avoid_ros_namespace_conventions': bool(profile.avoid_ros_namespace_conventions),
    }


def request_for_offers(offers: list[dict[str, Any]]) -> QoSProfile:
    """The subscription profile that matches every offered profile."""
    reliable = bool(offers) and all(q['reliability'] == 'reliable' for q in offers)
    transient = bool(offers) and all(q['durability'] == 'transient_local' for q in offers)
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
        reliability=ReliabilityPolicy.RELIABLE if reliable or not offers
        else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE)


def offer_from_recorded(offers: list[dict[str, Any]]) -> QoSProfile:
    """The publisher profile for playing a topic back."""
    same = bool(offers) and all(
        all(q[key] == offers[0][key] for key in _COMPAT_KEYS) for q in offers)
    if not same:
        return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=DEPTH)
    q = offers[0]

    def policy(kind: Any, name: str) -> Any:
        # "unknown" cannot be requested, and rclpy has no "manual_by_node" (deprecated, read
        # from old bags): the system default is the closest offer.
        value = kind.__members__.get(name.upper(), kind.SYSTEM_DEFAULT)
        return kind.SYSTEM_DEFAULT if value.name == 'UNKNOWN' else value

    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=DEPTH,
        reliability=policy(ReliabilityPolicy, q['reliability']),
        durability=policy(DurabilityPolicy, q['durability']),
        deadline=_from_duration(q['deadline']), lifespan=_from_duration(q['lifespan']),
        liveliness=policy(LivelinessPolicy, q['liveliness']),
        liveliness_lease_duration=_from_duration(q['liveliness_lease_duration']),
        avoid_ros_namespace_conventions=bool(q['avoid_ros_namespace_conventions']))
