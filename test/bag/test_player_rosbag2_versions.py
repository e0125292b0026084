"""Over DDS: every rosbag2 format (``bag_formats.py``) plays completely, byte for byte; the
recorder expands and remaps relative topic names as rosbag2 does."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import pytest
from support.bag_formats import FORMATS, Msg, by_topic, read_bag
from support.bags import start_when_recording
from support.live_load import TDC, kill, start, start_recorder, stop, wait_for_line, wait_recording

pytestmark = pytest.mark.ros
pytest_plugins = ['support.bag_format_fixtures']       # fixtures sim_bag, formats


@pytest.mark.parametrize('name', list(FORMATS))
def test_every_format_plays_every_message(formats: dict[str, tuple[Path, list[Msg]]],
                                          name: str, ros_env: dict[str, str],
                                          tmp_path: Path) -> None:
    bag, messages = formats[name]
    expected = by_topic(messages)
    topics = sorted(expected)
    played = tmp_path / 'played'
    recorder = start_recorder(ros_env, played, *topics)
    player = None
    try:
        player = start([TDC, 'bag', 'play', str(bag), '--start-paused',
                        '--wait-for-subscribers', '1'], ros_env)
        start_when_recording(player, recorder, topics)
        out, err = player.communicate(timeout=120)
        assert player.returncode == 0, err
        assert f'published {len(messages)} messages' in out, out
        time.sleep(0.5)
        stop(recorder)
        assert recorder.returncode == 0
    finally:
        kill(recorder, *([player] if player else []))
    assert read_bag(played) == expected          # a subscriber got every message, same bytes


# Publishes std_msgs/String on each topic of argv: once each of the first WAIT has a
# subscriber (the others are decoys nobody should record), COUNT messages on each.
PUBLISHER = r"""
import sys, time
import rclpy
from std_msgs.msg import String
count, wait, names = int(sys.argv[1]), int(sys.argv[2]), sys.argv[3:]
rclpy.init()
node = rclpy.create_node('names_publisher')
pubs = [node.create_publisher(String, name, 100) for name in names]
deadline = time.monotonic() + 60.0
while time.monotonic() < deadline and min(p.get_subscription_count() for p in pubs[:wait]) < 1:
    time.sleep(0.02)
for k in range(count):
    for name, pub in zip(names, pubs):
        pub.publish(String(data=f'{name} {k}'))
    time.sleep(0.005)
print('published', flush=True)
time.sleep(1.0)
"""


def test_record_expands_and_remaps_names(ros_env: dict[str, str], tmp_path: Path) -> None:
    """``AAA`` in namespace /robot is /robot/AAA; ``~/own`` the recorder node's private
    topic; ``remapped`` goes where its remapping rule says."""
    from tdc_control.bag.cdr import deserialize
    resolved = ['/robot/AAA', '/robot/tdc_bag_recorder/own', '/elsewhere']
    bag = tmp_path / 'names'
    recorder = start_recorder(ros_env, bag, 'AAA', '~/own', 'remapped', '--ros-args', '-r',
                              '__ns:=/robot', '-r', 'remapped:=/elsewhere')
    publisher = None
    try:
        publisher = start([sys.executable, '-c', PUBLISHER, '50', str(len(resolved)),
                           *resolved, '/robot/remapped', '/AAA'], ros_env)
        wait_recording(recorder, resolved)
        assert publisher.stdout is not None
        wait_for_line(publisher.stdout, lambda line: line.startswith('published'), 60)
        time.sleep(0.5)
        stop(recorder)
        assert recorder.returncode == 0
    finally:
        kill(recorder, *([publisher] if publisher else []))
    from tdc_control.bag import BagReader
    reader = BagReader(bag)
    assert sorted(reader.topics) == sorted(resolved)
    for topic in resolved:
        texts = [deserialize(m.data, m.type).data for m in reader.messages([topic])]
        assert texts == [f'{topic} {k}' for k in range(50)], topic
