"""Hostile joint_states for the controller fuzz (test/test_ros_fuzz.py, bench/fuzz_controller.py)
and the judgement of a run (:func:`problems`).

:func:`fuzz_messages` draws messages from a seeded generator: random values and hand-picked
hostile ones (NaN, ±inf, 1e300, 1e308, values just inside and outside
``MAX_SAMPLE_MAGNITUDE``), wrong lengths, duplicate, missing, extra and permuted names,
missing velocity/effort, stamps repeated, going back, skipping and jumping. Each comes with
the rejection an independent oracle (:func:`expected_rejection`, not the node's code)
expects: '' for a message that must be accepted.
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from sensor_msgs.msg import JointState

MAGNITUDE = 1e150          # tdc_control.loop.envelope.MAX_SAMPLE_MAGNITUDE, restated: an oracle
HOSTILE = (math.nan, math.inf, -math.inf, 1e300, -1e300, 1e308, -1e308, 1.0000001e150,
           -2e150, 1e149, -1e149, 5e-324, -0.0)
PERIOD_NS = 1_000_000


@dataclass(frozen=True)
class FuzzMessage:
    msg: JointState
    rejection: str          # '' accepted, else the reason the controller must count
    repeat: bool = False    # accepted at the stamp answered last: the same answer again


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
    # position and effort are read (the default estimate, tde_effort measured, reads the
    # effort): non-finite there rejects; a non-finite velocity (read by no law) drops the
    # field, which is then not checked (tdc_control.loop.sample_rules)
    values = [position[i] for i in index] + ([effort[i] for i in index] if effort else [])
    if not all(math.isfinite(v) for v in values):
        return 'non_finite'
    speeds = [velocity[i] for i in index] if velocity else []
    if all(math.isfinite(v) for v in speeds):
        values += speeds
    if any(abs(v) > MAGNITUDE for v in values):
        return 'out_of_envelope'
    return ''


def _value(rng: np.random.Generator, scale: float, hostile: float) -> float:
    if rng.random() < hostile:
        return float(HOSTILE[rng.integers(len(HOSTILE))])
    return float(rng.uniform(-scale, scale))


def fuzz_messages(seed: int, count: int, joints: Sequence[str], base_ns: int,
                  max_stamp_gap_ns: int, hostile: float = 0.04) -> Iterator[FuzzMessage]:
    """``count`` messages; ``hostile``: probability of a hand-picked value per field. A
    stamp behind the last answered one by at most ``max_stamp_gap_ns`` (the controller's) is
    expected rejected as ``out_of_order``; further back, a restart."""
    rng = np.random.default_rng(seed)
    stamp = base_ns
    answered: int | None = None
    for _ in range(count):
        draw = rng.random()
        if draw < 0.05:
            pass                                        # the same stamp again
        elif draw < 0.08:
            back = int(rng.integers(1, 50) if rng.random() < 0.7 else rng.integers(60, 500))
            stamp = max(base_ns, stamp - back * PERIOD_NS)                      # back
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
        rejection = expected_rejection(names, position, velocity, effort, joints)
        if not rejection and answered is not None and 0 < answered - stamp <= max_stamp_gap_ns:
            rejection = 'out_of_order'
        repeat = not rejection and answered == stamp
        if not rejection:
            answered = stamp
        yield FuzzMessage(msg, rejection, repeat)


@dataclass
class FuzzSent:
    """What :func:`publish_fuzz` sent: counts, the oracle's rejections, the newest stamp."""

    count: int
    expected: dict[str, int]
    last_stamp_ns: int
    repeats: int = 0        # accepted states re-sent at the answered stamp


def _stamp_ns(msg: JointState) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def publish_fuzz(publisher: Any, seed: int, count: int, joints: Sequence[str], base_ns: int,
                 pace_s: float, max_stamp_gap_ns: int) -> FuzzSent:
    """Publish the fuzz, one message every ``pace_s``: the controller's input is depth 1, so
    a faster stream is partly overwritten (the node counts what it took). Slept, not
    busy-waited (on a 2-core host a spinning publisher takes the core the node under test
    needs), and a late publisher does not catch up in a burst, which would overwrite all
    but the last message of it."""
    sent = FuzzSent(count, {}, base_ns)
    for item in fuzz_messages(seed, count, joints, base_ns, max_stamp_gap_ns):
        published_at = time.monotonic()
        publisher.publish(item.msg)
        if item.rejection:
            sent.expected[item.rejection] = sent.expected.get(item.rejection, 0) + 1
        sent.repeats += item.repeat
        sent.last_stamp_ns = max(sent.last_stamp_ns, _stamp_ns(item.msg))
        time.sleep(max(0.0, published_at + pace_s - time.monotonic()))
    return sent


def problems(diag: Mapping[str, str], sent: FuzzSent, commands: Sequence[JointState],
             effort_limit: float, before: Mapping[str, str] | None = None) -> list[str]:
    """What is wrong with a fuzz run, judged from the controller's /diagnostics after it
    (less those of ``before`` it: the counters are cumulative) and every command it
    published: [] for a run that held."""
    def counted(key: str) -> int:
        return int(diag.get(key, '0')) - int((before or {}).get(key, '0'))
    found = []
    samples = counted('samples')
    lost = sent.count - samples
    if lost < 0:
        found.append(f'the node counts {samples} samples of {sent.count} sent')
    outcomes = (counted('ticks') + counted('repeated_states') + counted('rejected_samples')
                + counted('tick_errors') + counted('fault.non_finite_effort'))
    if samples != outcomes:
        found.append(f'{samples} samples but {outcomes} counted outcomes: {dict(diag)}')
    for reason, count in sent.expected.items():
        got = counted(f'rejected.{reason}')
        if not count - lost <= got <= count:
            found.append(f'rejected.{reason} = {got}, expected {count} ({lost} lost)')
    kinds = sum(counted(f'rejected.{r}') for r in sent.expected)
    if counted('rejected_samples') != kinds:
        found.append(f'rejections of a kind the oracle never expected: {dict(diag)}')
    if not commands:
        found.append('no command at all')
    efforts = [list(c.effort) for c in commands]
    flat = [v for effort in efforts for v in effort]
    if not all(math.isfinite(v) for v in flat):
        found.append('a non-finite command was published')
    elif flat and max(abs(v) for v in flat) > effort_limit:
        found.append(f'a command beyond effort_limit {effort_limit}: {max(map(abs, flat))}')
    for before, after in zip(commands, commands[1:]):       # a repeat: the same answer
        if _stamp_ns(before) == _stamp_ns(after) and list(before.effort) != list(after.effort):
            found.append(f'stamp {_stamp_ns(after)} answered twice differently')
    return found


def diagnostics_after(client: Any, since: float, timeout: float = 5.0) -> dict[str, str]:
    """The controller's first /diagnostics values that a support.ros Client received after
    wall time ``since`` (time.monotonic)."""
    found: list[dict[str, str]] = []

    def done() -> bool:
        for stamp, array in client.diagnostics:
            for status in array.status:
                if stamp > since and 'tdc_controller' in status.name:
                    found.append({kv.key: kv.value for kv in status.values})
                    return True
        return False
    if not client.spin_until(done, timeout):
        raise AssertionError(f'no /diagnostics from tdc_controller in {timeout:g} s')
    return found[0]
