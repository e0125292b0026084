"""Hostile joint_states for the controller fuzz (test/test_ros_fuzz.py, bench/fuzz_controller.py).

:func:`fuzz_messages` draws messages from a seeded generator: random values and hand-picked
hostile ones (NaN, ±inf, 1e300, 1e308, values just inside and outside
``MAX_SAMPLE_MAGNITUDE``), wrong lengths, duplicate, missing, extra and permuted names,
missing velocity/effort, stamps repeated, going back, skipping and jumping. Each comes with
the rejection an independent oracle (:func:`expected_rejection`, not the node's code)
expects: '' for a message that must be accepted.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from sensor_msgs.msg import JointState

MAGNITUDE = 1e150          # tdc_control.loop.MAX_SAMPLE_MAGNITUDE, restated: an oracle
HOSTILE = (math.nan, math.inf, -math.inf, 1e300, -1e300, 1e308, -1e308, 1.0000001e150,
           -2e150, 1e149, -1e149, 5e-324, -0.0)
PERIOD_NS = 1_000_000


@dataclass(frozen=True)
class FuzzMessage:
    msg: JointState
    rejection: str          # '' accepted, else the reason the controller must count


def expected_rejection(names: Sequence[str], position: Sequence[float],
                       velocity: Sequence[float], effort: Sequence[float],
                       joints: Sequence[str]) -> str:
    """What the controller must do with this message (its documented rules)."""
    if len(set(names)) != len(names):
        return 'duplicate_names'
    if any(j not in names for j in joints):
        return 'missing_joint'
    n = len(names)
    if len(position) != n or len(velocity) not in (0, n) or len(effort) not in (0, n):
        return 'length_mismatch'
    index = [list(names).index(j) for j in joints]
    values = [position[i] for i in index]
    for field in (velocity, effort):
        if field:
            values += [field[i] for i in index]
    if not all(math.isfinite(v) for v in values):
        return 'non_finite'
    if any(abs(v) > MAGNITUDE for v in values):
        return 'out_of_envelope'
    return ''


def _value(rng: np.random.Generator, scale: float, hostile: float) -> float:
    if rng.random() < hostile:
        return float(HOSTILE[rng.integers(len(HOSTILE))])
    return float(rng.uniform(-scale, scale))


def fuzz_messages(seed: int, count: int, joints: Sequence[str], base_ns: int,
                  hostile: float = 0.04) -> Iterator[FuzzMessage]:
    """``count`` messages; ``hostile``: probability of a hand-picked value per field."""
    rng = np.random.default_rng(seed)
    stamp = base_ns
    for _ in range(count):
        draw = rng.random()
        if draw < 0.05:
            pass                                        # the same stamp again
        elif draw < 0.08:
            stamp = max(base_ns, stamp - int(rng.integers(1, 50)) * PERIOD_NS)   # back
        elif draw < 0.12:
            stamp += int(rng.integers(2, 6)) * PERIOD_NS                        # skipped
        elif draw < 0.14:
            stamp += int(rng.integers(20, 200)) * PERIOD_NS                     # a gap
        else:
            stamp += PERIOD_NS
        names = list(joints)
        shape = rng.random()
        if shape < 0.1:
            rng.shuffle(names)
        elif shape < 0.15:
            names.append('extra')
        elif shape < 0.19:
            names.append(names[int(rng.integers(len(names)))])                  # duplicate
        elif shape < 0.23 and len(names) > 1:
            names.pop(int(rng.integers(len(names))))                            # missing
        elif shape < 0.25:
            names = []
        n = len(names)
        position = [_value(rng, 3.0, hostile) for _ in range(n)]
        velocity = [_value(rng, 20.0, hostile) for _ in range(n)]
        effort = [_value(rng, 30.0, hostile) for _ in range(n)]
        fields = rng.random()
        if fields < 0.05:
            velocity = []
        elif fields < 0.1:
            effort = []
        elif fields < 0.13:
            position = position[:-1] if position else [0.0]                     # short
        elif fields < 0.16:
            velocity = velocity + [0.0]                                         # long
        elif fields < 0.19 and effort:
            effort = effort[1:]
        msg = JointState(name=names, position=position, velocity=velocity, effort=effort)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
        yield FuzzMessage(msg, expected_rejection(names, position, velocity, effort, joints))
