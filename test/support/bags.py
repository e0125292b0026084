"""Shared pieces of the bag tests: third-party reader checks, file snapshots. (The load
publisher and the recorder processes are :mod:`support.live_load`, shared with the
bench.)"""

from __future__ import annotations

import signal
import subprocess
from pathlib import Path

import yaml

from support.live_load import (
    TOPICS,
    kill,
    start_publisher,
    start_recorder,
    stop,
    wait_for_line,
    wait_recording,
)


def check_third_party_readers(bag: Path) -> dict[str, int]:
    """Read ``bag`` with rosbags' AnyReader (every message deserialised) and with mcap +
    mcap_ros2's decoder; both counts per topic must equal metadata.yaml's. Returns them."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    from rosbags.highlevel import AnyReader

    meta = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    expected = {t['topic_metadata']['name']: t['message_count']
                for t in meta['topics_with_message_count']}
    counts: dict[str, int] = dict.fromkeys(expected, 0)
    with AnyReader([bag]) as reader:
        for connection, _, raw in reader.messages():
            reader.deserialize(raw, connection.msgtype)
            counts[connection.topic] += 1
    assert counts == expected, ('rosbags', counts, expected)
    counts = dict.fromkeys(expected, 0)
    for entry in meta['files']:
        with open(bag / entry['path'], 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[DecoderFactory()])
            assert reader.get_header().profile == 'ros2'
            for _, channel, _, decoded in reader.iter_decoded_messages():
                assert decoded is not None
                counts[channel.topic] += 1
    assert counts == expected, ('mcap_ros2', counts, expected)
    return counts


def file_state(directory: Path) -> dict[str, tuple[int, bytes]]:
    """Names, sizes and contents of every file under ``directory`` (to prove nothing moved)."""
    return {str(p.relative_to(directory)): (p.stat().st_size, p.read_bytes())
            for p in sorted(directory.rglob('*')) if p.is_file()}


def _record_run(env: dict[str, str], bag: Path, rate: float, count: int,
                sig: int = signal.SIGINT, *extra: str) -> tuple[str, str]:
    recorder = start_recorder(env, bag, *TOPICS, *extra)
    publisher = None
    try:
        publisher = start_publisher(env, rate, count)
        wait_recording(recorder, TOPICS)
        out, err = publisher.communicate(timeout=60 + count / rate)
        assert publisher.returncode == 0, err
        assert f'published {count}' in out
        out, err = stop(recorder, sig)
        assert recorder.returncode == 0, err
        return out, err
    finally:
        kill(recorder, *([publisher] if publisher else []))


def start_when_recording(player: subprocess.Popen[str], recorder: subprocess.Popen[str],
                         topics: list[str] | tuple[str, ...]) -> None:
    """The player (``--wait-for-subscribers 1 --start-paused``) announces 'playing' once
    its publishers have matched the recorder's subscriptions (volatile QoS: a message
    published before the match is not delivered), then waits paused; SIGUSR1 starts it."""
    assert player.stdout is not None
    wait_recording(recorder, topics, timeout=60)
    wait_for_line(player.stdout, lambda line: line.startswith('playing'), 60)
    player.send_signal(signal.SIGUSR1)
