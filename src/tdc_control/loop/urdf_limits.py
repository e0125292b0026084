"""Joint limits from a robot's URDF (``robot_description``), as ros2_control reads them.

A URDF joint's ``<limit effort="…" lower="…" upper="…" velocity="…"/>`` (URDF spec: effort and
velocity required for revolute and prismatic joints; lower/upper the position range, none
for a continuous joint) gives the controller:

- the default ``effort_limit`` of each controlled joint (the law's saturation, N·m), when
  the configuration sets none (the default, +inf everywhere);
- a ceiling for a configured ``effort_limit``: a value above the URDF's is refused, both
  values named (the drive would clamp first, and the law and its saturation counts would not
  know it);
- the default ``trajectory_position_limits`` (rad: every trajectory point within its joint's
  range), and the bounds of configured ones.

ROS-free: the URDF text in, limits out (``xml.etree``; a URDF has no entities to expand).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ElementTree
from collections.abc import Mapping, MutableMapping, Sequence
from dataclasses import dataclass
from typing import Any

from tdc_control.loop.envelope import joint_ranges
from tdc_control.params import ConfigError, ParamSpec

INF = math.inf
PARAM = 'robot_description'
# joint types whose <limit> carries a position range (continuous: none; fixed/floating/planar
# joints are not controlled)
BOUNDED_TYPES = ('revolute', 'prismatic')


@dataclass(frozen=True)
class JointLimits:
    """One URDF joint's limits; +-inf where the URDF gives none."""

    effort: float = INF
    lower: float = -INF
    upper: float = INF
    velocity: float = INF


def _number(element: ElementTree.Element, attribute: str, joint: str, default: float) -> float:
    text = element.get(attribute)
    if text is None:
        return default
    try:
        value = float(text)
    except ValueError:
        raise ConfigError(f'{PARAM}: joint {joint!r} <limit {attribute}="{text}"> is not a '
                          'number') from None
    if math.isnan(value):
        raise ConfigError(f'{PARAM}: joint {joint!r} <limit {attribute}="{text}"> is NaN')
    return value


def parse_limits(urdf: str) -> dict[str, JointLimits]:
    """{joint name: :class:`JointLimits`} of every joint of the URDF text ``urdf``.

    Raises :class:`ConfigError` naming the problem: not XML, no ``<robot>``, a limit that is
    not a number, an effort limit that is not positive, lower above upper.
    """
    try:
        root = ElementTree.fromstring(urdf)
    except ElementTree.ParseError as exc:
        raise ConfigError(f'{PARAM}: not a URDF (XML: {exc})') from None
    if root.tag != 'robot':
        raise ConfigError(f'{PARAM}: the root element is <{root.tag}>; a URDF has <robot>')
    limits = {}
    for joint in root.iter('joint'):
        name = joint.get('name')
        limit = joint.find('limit')
        if not name or limit is None:
            continue
        effort = _number(limit, 'effort', name, INF)
        if not effort > 0.0:
            raise ConfigError(f'{PARAM}: joint {name!r} <limit effort="{limit.get("effort")}">'
                              ' must be > 0')
        bounded = joint.get('type') in BOUNDED_TYPES
        lower = _number(limit, 'lower', name, 0.0) if bounded else -INF
        upper = _number(limit, 'upper', name, 0.0) if bounded else INF
        if lower > upper:
            raise ConfigError(f'{PARAM}: joint {name!r} <limit lower="{lower:g}" '
                              f'upper="{upper:g}"> has lower > upper')
        limits[name] = JointLimits(effort, lower, upper, _number(limit, 'velocity', name, INF))
    return limits


def joint_limits(joints: Sequence[str], limits: Mapping[str, JointLimits]
                 ) -> list[JointLimits]:
    """The limits of ``joints`` in their order; a joint the URDF lacks is a ConfigError."""
    absent = [name for name in joints if name not in limits]
    if absent:
        raise ConfigError(f'{PARAM}: no joint {", ".join(map(repr, absent))} with a <limit> '
                          f'in the URDF (it has {sorted(limits)!r})')
    return [limits[name] for name in joints]


def effort_limit(configured: Sequence[float], joints: Sequence[str],
                 limits: Sequence[JointLimits]) -> tuple[list[float], str]:
    """The ``effort_limit`` to use and the one log line saying where it came from.

    ``configured`` (length 1 broadcasts) all +inf: not set, the URDF's efforts are taken.
    Otherwise it is kept, but a joint's value above its URDF effort is a ConfigError naming
    both values.
    """
    values = [float(v) for v in configured]
    if len(values) == 1:
        values = values * len(joints)
    urdf = [limit.effort for limit in limits]
    if all(math.isinf(v) for v in values):
        taken = ', '.join(f'{name} {effort:g}' for name, effort in zip(joints, urdf))
        return urdf, f'effort_limit from {PARAM}: {taken}'
    above = [f'{name}: {value:g} > {effort:g}'
             for name, value, effort in zip(joints, values, urdf) if value > effort]
    if above:
        raise ConfigError(f"effort_limit: above the {PARAM}'s <limit effort> on "
                          f'{"; ".join(above)} (configured > URDF); the drive cannot give it: '
                          "lower effort_limit or leave it unset to take the URDF's")
    kept = ', '.join(f'{name} {value:g} (URDF {effort:g})'
                     for name, value, effort in zip(joints, values, urdf))
    return values, f'effort_limit as configured, within {PARAM}: {kept}'


def position_limits(configured: Sequence[float], joints: Sequence[str],
                    limits: Sequence[JointLimits]) -> tuple[list[float], str]:
    """The ``trajectory_position_limits`` to use (low1, high1, … per joint) and what the log
    line says of them.

    ``configured`` all infinite: not set, the URDF's ranges are taken. Otherwise each joint's
    configured range (one pair broadcasts) must lie within the URDF's, else a ConfigError
    naming both ranges.
    """
    lows, highs = joint_ranges('trajectory_position_limits', list(configured), len(joints))
    if all(math.isinf(v) for v in (*lows, *highs)):
        taken = [bound for limit in limits for bound in (limit.lower, limit.upper)]
        return taken, f'trajectory_position_limits from {PARAM}'
    wider = [f'{name}: [{low:g}, {high:g}] not within [{limit.lower:g}, {limit.upper:g}]'
             for name, low, high, limit in zip(joints, lows, highs, limits)
             if low < limit.lower or high > limit.upper]
    if wider:
        raise ConfigError(f"trajectory_position_limits: wider than the {PARAM}'s <limit lower "
                          f'upper> on {"; ".join(wider)} (configured, URDF; rad): narrow it or '
                          "leave it unset to take the URDF's")
    values = [float(bound) for pair in zip(lows, highs) for bound in pair]
    return values, 'trajectory_position_limits as configured, within the URDF'


def constrain(params: MutableMapping[str, Any], joints: Sequence[str],
              limits: Sequence[JointLimits]) -> tuple[str, str]:
    """``effort_limit`` and ``trajectory_position_limits`` in ``params`` (those it has)
    replaced, in place, by the values to use within the URDF's ``limits``
    (:func:`effort_limit`, :func:`position_limits`); their log lines ('' for one absent)."""
    effort_line = position_line = ''
    if 'effort_limit' in params:
        params['effort_limit'], effort_line = effort_limit(params['effort_limit'], joints,
                                                           limits)
    if 'trajectory_position_limits' in params:
        params['trajectory_position_limits'], position_line = position_limits(
            params['trajectory_position_limits'], joints, limits)
    return effort_line, position_line


ROBOT_DESCRIPTION_SPEC = ParamSpec(
    PARAM, '', 'string',
    "The robot's URDF (as ros2_control nodes take it; '' : none, or the last one published "
    "on the transient-local robot_description topic before configure): each joint's "
    '<limit effort> is the default effort_limit and a ceiling for a configured one, its '
    '<limit lower upper> the default trajectory_position_limits and their bounds.',
    read_only=True)


def describe(joints: Sequence[str], limits: Sequence[JointLimits], effort_line: str,
             position_line: str) -> str:
    """The one log line of what was taken from the URDF: efforts and position ranges."""
    ranges = ', '.join(f'{name} [{limit.lower:g}, {limit.upper:g}]'
                       for name, limit in zip(joints, limits))
    return f'{effort_line}; {position_line}: position limits (rad) {ranges}'
