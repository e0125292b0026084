"""Joint limits from a URDF (tdc_control.loop.urdf_limits): parsed as the URDF spec defines them,
taken as the default effort_limit and trajectory_position_limits, a configured effort above
them or a configured range wider than them refused naming both values."""

from __future__ import annotations

import math

import pytest

from tdc_control.loop.urdf_limits import (
    JointLimits,
    constrain,
    describe,
    effort_limit,
    joint_limits,
    parse_limits,
    position_limits,
)
from tdc_control.params import ConfigError

URDF = """<?xml version="1.0"?>
<robot name="two">
  <link name="base"/><link name="l1"/><link name="l2"/><link name="l3"/>
  <joint name="shoulder" type="revolute">
    <parent link="base"/><child link="l1"/>
    <limit effort="80" velocity="2.5" lower="-1.5" upper="1.25"/>
  </joint>
  <joint name="wrist" type="continuous">
    <parent link="l1"/><child link="l2"/>
    <limit effort="12.5" velocity="4"/>
  </joint>
  <joint name="tool" type="fixed"><parent link="l2"/><child link="l3"/></joint>
</robot>
"""


def test_parses_effort_velocity_and_position_ranges_per_joint_type() -> None:
    limits = parse_limits(URDF)
    assert limits == {'shoulder': JointLimits(80.0, -1.5, 1.25, 2.5),
                      'wrist': JointLimits(12.5, -math.inf, math.inf, 4.0)}


def test_unset_effort_limit_takes_the_urdf_efforts_and_says_so() -> None:
    joints = ['wrist', 'shoulder']
    limits = joint_limits(joints, parse_limits(URDF))
    values, line = effort_limit([math.inf], joints, limits)
    assert values == [12.5, 80.0]
    assert line == 'effort_limit from robot_description: wrist 12.5, shoulder 80'
    ranges, said = position_limits([-math.inf, math.inf], joints, limits)
    assert describe(joints, limits, line, said).endswith(
        'trajectory_position_limits from robot_description: position limits (rad) '
        'wrist [-inf, inf], shoulder [-1.5, 1.25]')


def test_configured_effort_limit_within_the_urdf_is_kept() -> None:
    joints = ['shoulder', 'wrist']
    values, line = effort_limit([50.0, 12.5], joints, joint_limits(joints, parse_limits(URDF)))
    assert values == [50.0, 12.5]
    assert 'as configured' in line and 'shoulder 50 (URDF 80)' in line


def test_configured_effort_limit_above_the_urdf_is_refused_naming_both_values() -> None:
    joints = ['shoulder', 'wrist']
    with pytest.raises(ConfigError, match=r'wrist: 20 > 12\.5') as raised:
        effort_limit([20.0], joints, joint_limits(joints, parse_limits(URDF)))
    assert 'shoulder' not in str(raised.value)       # 20 <= 80 there


@pytest.mark.parametrize('text, message', [
    ('<robot', 'not a URDF'),
    ('<sdf/>', 'root element is <sdf>'),
    (URDF.replace('effort="80"', 'effort="lots"'), "'shoulder' <limit effort=\"lots\"> is not"),
    (URDF.replace('effort="80"', 'effort="0"'), 'must be > 0'),
    (URDF.replace('lower="-1.5"', 'lower="2"'), 'lower > upper'),
])
def test_a_bad_urdf_is_a_config_error_naming_the_problem(text: str, message: str) -> None:
    with pytest.raises(ConfigError, match='robot_description') as raised:
        parse_limits(text)
    assert message in str(raised.value)


def test_a_controlled_joint_missing_from_the_urdf_is_named() -> None:
    with pytest.raises(ConfigError, match="no joint 'elbow'"):
        joint_limits(['shoulder', 'elbow'], parse_limits(URDF))


def test_unset_trajectory_position_limits_take_the_urdf_ranges() -> None:
    joints = ['shoulder', 'wrist']
    limits = joint_limits(joints, parse_limits(URDF))
    ranges, said = position_limits([-math.inf, math.inf], joints, limits)
    assert ranges == [-1.5, 1.25, -math.inf, math.inf]
    assert said == 'trajectory_position_limits from robot_description'


def test_configured_position_ranges_within_the_urdf_are_kept() -> None:
    joints = ['shoulder', 'wrist']
    limits = joint_limits(joints, parse_limits(URDF))
    ranges, said = position_limits([-1.0, 1.0, -6.0, 6.0], joints, limits)
    assert ranges == [-1.0, 1.0, -6.0, 6.0] and 'as configured' in said
    assert position_limits([-1.0, 1.0], joints, limits)[0] == [-1.0, 1.0, -1.0, 1.0]


def test_configured_position_range_wider_than_the_urdf_is_refused_naming_both() -> None:
    joints = ['shoulder', 'wrist']
    limits = joint_limits(joints, parse_limits(URDF))
    with pytest.raises(ConfigError, match=r'shoulder: \[-2, 1\] not within \[-1\.5, 1\.25\]'):
        position_limits([-2.0, 1.0, -6.0, 6.0], joints, limits)
    with pytest.raises(ConfigError, match=r'has 3 values; expected 2 .* or 4'):
        position_limits([-1.0, 1.0, 2.0], joints, limits)


def test_constrain_replaces_only_the_limits_present_and_says_each() -> None:
    joints = ['shoulder', 'wrist']
    limits = joint_limits(joints, parse_limits(URDF))
    both = {'effort_limit': [math.inf], 'trajectory_position_limits': [-math.inf, math.inf],
            'state_timeout': 0.1}
    effort_line, position_line = constrain(both, joints, limits)
    assert both == {'effort_limit': [80.0, 12.5],
                    'trajectory_position_limits': [-1.5, 1.25, -math.inf, math.inf],
                    'state_timeout': 0.1}
    assert effort_line.startswith('effort_limit from') and 'from' in position_line
    one = {'effort_limit': [50.0, 12.5]}
    assert constrain(one, joints, limits)[1] == '' and one == {'effort_limit': [50.0, 12.5]}
    with pytest.raises(ConfigError, match='shoulder: 90 > 80'):
        constrain({'effort_limit': [90.0, 1.0]}, joints, limits)
