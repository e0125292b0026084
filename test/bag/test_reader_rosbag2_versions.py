"""Bags as each rosbag2 version wrote them (``bag_formats.py``): read by our reader and by
rosbags, ``tdc bag info``, ``tdc rerun``, ``tdc plot``; ``tdc bag recover`` never loses a byte
(killed recordings, lost metadata, a truncated file of three, a corrupt middle chunk, a full
disk) and refuses intact bags of every version. No DDS here (play: test_bag_formats_ros)."""

from __future__ import annotations

import errno
import hashlib
import json
import shutil
import subprocess
from collections import defaultdict
from pathlib import Path

import pytest
import yaml
from support.bag_formats import (
    FORMATS,
    STATES,
    Msg,
    by_topic,
    loop_messages,
    metadata,
    read_bag,
    write_mcap,
)
from support.bags import file_state
from support.live_load import TDC

from tdc_control.bag import BagReader
from tdc_control.bag.metadata import BagError
from tdc_control.bag.recover import recover
from tdc_control.bag.series import select_loop_topics
from tdc_control.cli import main

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / 'config' / 'tdcim.yaml'      # the sim bag's (bag_formats.sim_bag)
pytest_plugins = ['support.bag_format_fixtures']       # fixtures sim_bag, formats
DIRECTORIES = [name for name in FORMATS if not name.startswith('single')]


def _copy(formats: dict[str, tuple[Path, list[Msg]]], name: str, tmp_path: Path) -> Path:
    source = formats[name][0]
    target = tmp_path / source.name
    (shutil.copytree if source.is_dir() else shutil.copy)(source, target)
    return target


def _rosbags(bag: Path) -> dict[str, list[bytes]]:
    """What rosbags (an independent reader) reads, decompressed as it does."""
    from rosbags.rosbag2 import Reader
    out: dict[str, list[bytes]] = defaultdict(list)
    with Reader(bag) as reader:
        for connection, _, data in reader.messages():
            out[connection.topic].append(bytes(data))
    return dict(out)


def _hashes(directory: Path) -> set[str]:
    return {hashlib.sha256(p.read_bytes()).hexdigest() for p in directory.rglob('*')
            if p.is_file()}


# ------------------------------------------------------------------------------ reading
@pytest.mark.parametrize('name', list(FORMATS))
def test_every_format_reads_completely(formats: dict[str, tuple[Path, list[Msg]]],
                                       name: str) -> None:
    bag, messages = formats[name]
    expected = by_topic(messages)
    reader = BagReader(bag)
    assert reader.verify() == {t: len(d) for t, d in expected.items()}
    assert read_bag(bag) == expected
    if bag.is_dir():                  # the test bag itself is valid to rosbags too
        assert _rosbags(bag) == expected
    version = int(name[1]) if name.startswith('v') else 9
    assert reader.metadata.version == version
    for topic in reader.metadata.topics:        # QoS normalised to version-9 strings
        for profile in topic.offered_qos_profiles:
            assert profile['reliability'] == 'reliable' and profile['durability'] == 'volatile'


@pytest.mark.parametrize('name', list(FORMATS))
def test_info_every_format(formats: dict[str, tuple[Path, list[Msg]]], name: str,
                           capsys: pytest.CaptureFixture[str]) -> None:
    bag, messages = formats[name]
    assert main(['bag', 'info', str(bag)]) == 0
    lines = capsys.readouterr().out.split('\n')
    storage = 'sqlite3' if 'sqlite3' in name or 'db3' in name else 'mcap'
    distro = {'v8': 'iron', 'v9': 'jazzy'}.get(name[:2], 'unknown')
    assert lines[0] == ''
    fields = {line[:19].strip(): line[19:] for line in lines if line[:1].strip()}
    assert fields['Storage id:'] == storage and fields['ROS Distro:'] == distro
    assert fields['Messages:'] == str(len(messages))
    topics = sorted({m.topic: m.type for m in messages}.items())
    assert fields['Topic information:'].startswith(
        f'Topic: {topics[0][0]} | Type: {topics[0][1]} | Count: ')
    files = BagReader(bag).metadata.paths        # as metadata.yaml lists them
    at = lines.index(f'Files:             {files[0]}')
    assert lines[at + 1:at + len(files)] == [' ' * 19 + f for f in files[1:]]
    assert lines[at + len(files)].startswith('Bag size:')


@pytest.mark.parametrize('name', list(FORMATS))
def test_rerun_and_plot_every_format(formats: dict[str, tuple[Path, list[Msg]]], name: str,
                                     tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                     ) -> None:
    bag, messages = formats[name]
    assert main(['rerun', str(bag), '--params-file', str(CONFIG), '--json']) == 0
    summary = json.loads(capsys.readouterr().out, parse_constant=_no_constant)
    samples = sum(m.topic == STATES for m in messages)
    assert summary['joint_states_topic'] == '/one_shot/joint_state'
    assert summary['commands_topic'] == '/one_shot/effort_commands'
    assert summary['samples'] == summary['matched'] == samples
    assert max(summary['max_abs_difference']) < 1e-9       # the recording's law, reproduced
    out = tmp_path / 'fig.png'
    assert main(['plot', str(bag), '-o', str(out)]) == 0
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'


def _no_constant(text: str) -> None:
    raise AssertionError(f'{text} in JSON output')


def test_rerun_json_is_valid_without_commands(formats: dict[str, tuple[Path, list[Msg]]],
                                             tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    messages = [m for m in formats['v9_mcap'][1] if m.topic == STATES]
    path = tmp_path / 'states.mcap'
    write_mcap(path, messages, [])
    assert main(['rerun', str(path), '--params-file', str(CONFIG), '--json']) == 0
    summary = json.loads(capsys.readouterr().out, parse_constant=_no_constant)
    assert summary['matched'] == 0 and summary['commands_topic'] is None
    assert summary['max_abs_difference'] == [None]


def test_topics_by_name_and_by_type(formats: dict[str, tuple[Path, list[Msg]]],
                                    tmp_path: Path) -> None:
    messages = formats['v9_mcap'][1]
    both = tmp_path / 'two_states.mcap'
    extra = [Msg('/other/joint_states', m.type, m.data, m.log_time_ns) for m in messages
             if m.topic == STATES]
    write_mcap(both, messages + extra, [])
    with pytest.raises(BagError, match='more than one.*/one_shot/joint_state.*'
                       '/other/joint_states.*--joint-states'):
        select_loop_topics(both)
    chosen = select_loop_topics(both, joint_states='/other/joint_states')
    assert (chosen.joint_states, chosen.commands) == ('/other/joint_states',
                                                      '/one_shot/effort_commands')
    with pytest.raises(BagError, match='--joint-states /clock is a rosgraph_msgs/msg/Clock'):
        select_loop_topics(both, joint_states='/clock')
    with pytest.raises(BagError, match='--commands /nope is not in the bag'):
        select_loop_topics(both, '/other/joint_states', '/nope')
    assert main(['plot', str(both), '-o', str(tmp_path / 'x.png')]) == 2
    assert main(['plot', str(both), '--joint-states', STATES, '-o',
                 str(tmp_path / 'x.png')]) == 0


def test_metadata_fields_by_version(tmp_path: Path) -> None:
    """A field a version does not have is not required; one it has is (yaml.hpp)."""
    messages = [Msg(STATES, 'sensor_msgs/msg/JointState', b'\x00\x01\x00\x00', 1)]
    for version in range(1, 10):
        info = yaml.safe_load(metadata(version, 'mcap', [('b_0.mcap', messages)], messages))
        from tdc_control.bag.metadata import parse_metadata
        meta = parse_metadata(info, 'm')
        assert meta.version == version and meta.message_count == 1
        if version >= 7:
            del info['rosbag2_bagfile_information']['topics_with_message_count'][0][
                'topic_metadata']['type_description_hash']
            with pytest.raises(BagError, match='type_description_hash'):
                parse_metadata(info, 'm')
    info = yaml.safe_load(metadata(9, 'mcap', [('b_0.mcap', messages)], messages))
    info['rosbag2_bagfile_information']['version'] = 10
    with pytest.raises(BagError, match='version: 10; .*1 to 9'):
        parse_metadata(info, 'm')


# ------------------------------------------------------------------------------ recover
@pytest.mark.parametrize('name', DIRECTORIES)
def test_recover_refuses_an_intact_bag_of_every_version(
        formats: dict[str, tuple[Path, list[Msg]]], name: str, tmp_path: Path) -> None:
    bag = _copy(formats, name, tmp_path)
    before = file_state(bag)
    with pytest.raises(BagError, match='intact.*nothing to recover'):
        recover(bag)
    assert main(['bag', 'recover', str(bag)]) == 2
    assert file_state(bag) == before


@pytest.mark.parametrize('name', DIRECTORIES)
def test_recover_without_metadata_from_every_version(
        formats: dict[str, tuple[Path, list[Msg]]], name: str, tmp_path: Path) -> None:
    bag = _copy(formats, name, tmp_path)
    (bag / 'metadata.yaml').unlink()
    before = file_state(bag)
    metadata_, notes = recover(bag)
    assert all('intact' in note for note in notes), notes
    for relative, content in before.items():             # no original byte touched
        assert file_state(bag)[relative] == content
    expected = by_topic(formats[name][1])
    assert read_bag(bag) == expected and _rosbags(bag) == expected
    written = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert written['version'] == 9 and metadata_.message_count == sum(map(len,
                                                                          expected.values()))
    for topic in written['topics_with_message_count']:
        for profile in topic['topic_metadata']['offered_qos_profiles']:
            assert profile['history'] in ('unknown', 'keep_last')   # strings, not integers


def test_recover_one_truncated_file_of_three(formats: dict[str, tuple[Path, list[Msg]]],
                                             tmp_path: Path) -> None:
    bag = _copy(formats, 'v8_mcap_split', tmp_path)
    middle = bag / 'v8_mcap_split_1.mcap'
    original = [m.data for m in BagReader(bag).file_messages(middle)]
    data = middle.read_bytes()
    middle.write_bytes(data[:len(data) // 2])
    before, hashes = file_state(bag), _hashes(bag)
    with pytest.raises(BagError):
        BagReader(bag)
    _, notes = recover(bag)
    assert _hashes(bag) >= hashes                     # every original byte is still here
    assert (bag / 'v8_mcap_split_1.mcap.orig').read_bytes() == before['v8_mcap_split_1.mcap'][1]
    for untouched in ('v8_mcap_split_0.mcap', 'v8_mcap_split_2.mcap'):
        assert file_state(bag)[untouched] == before[untouched]
    salvaged = [m.data for m in BagReader(bag).file_messages(middle)]
    assert 0 < len(salvaged) < len(original) and salvaged == original[:len(salvaged)]
    assert any('damaged' in n and 'lost bytes' in n for n in notes), notes
    assert read_bag(bag) == _rosbags(bag)
    assert BagReader(bag).verify() == {t: len(v) for t, v in read_bag(bag).items()}


def _many_chunks(tmp_path: Path, messages: list[Msg]) -> Path:
    bag = tmp_path / 'chunks'
    bag.mkdir()
    write_mcap(bag / 'chunks_0.mcap', messages, [], chunk_size=16 * 1024)
    (bag / 'metadata.yaml').write_text(metadata(9, 'mcap', [('chunks_0.mcap', messages)],
                                                messages, qos=[]))
    return bag


def test_recover_keeps_the_chunks_after_a_corrupt_one(
        formats: dict[str, tuple[Path, list[Msg]]], tmp_path: Path) -> None:
    from mcap.reader import make_reader
    messages = formats['v9_mcap'][1]
    bag = _many_chunks(tmp_path, messages)
    path = bag / 'chunks_0.mcap'
    with open(path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    assert summary is not None
    chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
    assert len(chunks) >= 10
    bad = chunks[len(chunks) // 2]
    in_bad = sum(bad.message_end_time >= m.log_time_ns >= bad.message_start_time
                 for m in messages)
    data = bytearray(path.read_bytes())
    # Overwrite the chunk's record header and the start of its data: length and CRC wrong.
    data[bad.chunk_start_offset:bad.chunk_start_offset + 200] = b'\xa5' * 200
    path.write_bytes(bytes(data))
    hashes = _hashes(bag)
    _, notes = recover(bag)
    assert _hashes(bag) >= hashes
    recovered = read_bag(bag)
    assert sum(map(len, recovered.values())) == len(messages) - in_bad
    last = [m.data for m in messages if m.topic == STATES][-1]
    assert recovered[STATES][-1] == last                  # the chunks after it are all there
    assert f'lost bytes {bad.chunk_start_offset}-' in ' '.join(notes)
    assert _rosbags(bag) == recovered


def test_recover_a_killed_recording_with_and_without_metadata(
        formats: dict[str, tuple[Path, list[Msg]]], tmp_path: Path) -> None:
    """As rosbag2 leaves a bag when killed after a split: metadata.yaml written at the split
    (the first file only), the second file unfinished (no summary, a torn chunk)."""
    messages = formats['v9_mcap'][1]
    first, second = messages[:len(messages) // 2], messages[len(messages) // 2:]
    for keep_metadata in (True, False):
        bag = tmp_path / f'killed_{keep_metadata}'
        bag.mkdir()
        write_mcap(bag / 'killed_0.mcap', first, [], chunk_size=16 * 1024)
        write_mcap(bag / 'killed_1.mcap', second, [], chunk_size=16 * 1024)
        if keep_metadata:
            (bag / 'metadata.yaml').write_text(metadata(
                9, 'mcap', [('killed_0.mcap', first)], first, qos=[]))
        from mcap.reader import make_reader
        with open(bag / 'killed_1.mcap', 'rb') as stream:
            summary = make_reader(stream).get_summary()
        assert summary is not None
        cut = sorted(c.chunk_start_offset for c in summary.chunk_indexes)[-2] + 100
        data = (bag / 'killed_1.mcap').read_bytes()
        (bag / 'killed_1.mcap').write_bytes(data[:cut])      # mid-chunk, no summary
        hashes = _hashes(bag)
        _, notes = recover(bag)
        assert _hashes(bag) >= hashes
        recovered = read_bag(bag)
        expected = by_topic(first)
        got_first = {t: v[:len(expected[t])] for t, v in recovered.items()}
        assert got_first == expected                         # the finished file: all of it
        assert len(second) * 0.5 < sum(map(len, recovered.values())) - len(first) < len(second)
        assert _rosbags(bag) == recovered
        assert (bag / 'killed_1.mcap.orig').exists()
        assert (bag / 'metadata.yaml.orig').exists() == keep_metadata


def test_recover_on_a_full_disk_changes_nothing(formats: dict[str, tuple[Path, list[Msg]]],
                                                tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    import tdc_control.bag.recover as module
    bag = _copy(formats, 'v8_mcap_split', tmp_path)
    path = bag / 'v8_mcap_split_2.mcap'
    path.write_bytes(path.read_bytes()[:-500])
    before = file_state(bag)

    class Full:
        """A file that takes 1000 bytes, then reports ENOSPC (as a full disk does)."""

        def __init__(self, name: Path, mode: str) -> None:
            self.name, self.handle, self.size = name, open(name, mode), 0

        def write(self, data: bytes) -> int:
            self.size += len(data)
            if self.size > 1000:
                raise OSError(errno.ENOSPC, 'No space left on device', str(self.name))
            return int(self.handle.write(data))

        def __getattr__(self, attr: str) -> object:
            return getattr(self.handle, attr)

        def __enter__(self) -> Full:
            return self

        def __exit__(self, *exc: object) -> None:
            self.handle.close()

    monkeypatch.setattr(module, 'open', Full, raising=False)
    with pytest.raises(BagError, match=r'v8_mcap_split_2\.mcap: no space left on device.*'
                       'nothing was changed'):
        recover(bag)
    assert file_state(bag) == before                      # no leftover, not even empty


def test_recover_on_a_real_full_filesystem(formats: dict[str, tuple[Path, list[Msg]]],
                                           tmp_path: Path) -> None:
    """A tmpfs just big enough for the bag (root: mount works here; else the monkeypatched
    test above covers the same path)."""
    mount = tmp_path / 'small'
    mount.mkdir()
    source = formats['v9_mcap'][0]
    size = sum(p.stat().st_size for p in source.iterdir())
    result = subprocess.run(['mount', '-t', 'tmpfs', '-o', f'size={size + 64 * 1024}',
                             'tmpfs', str(mount)], capture_output=True)
    if result.returncode != 0:
        pytest.skip(f'cannot mount a tmpfs here: {result.stderr!r}')
    try:
        bag = mount / 'bag'
        shutil.copytree(source, bag)
        path = bag / 'v9_mcap_0.mcap'
        path.write_bytes(path.read_bytes()[:-300])
        before = file_state(bag)
        completed = subprocess.run([TDC, 'bag', 'recover', str(bag)], capture_output=True,
                                   text=True, timeout=120)
        assert completed.returncode == 2
        lines = completed.stderr.strip().splitlines()
        assert len(lines) == 1 and 'no space left on device' in lines[0], completed.stderr
        assert str(bag) in lines[0]
        assert file_state(bag) == before
        assert sorted(p.name for p in bag.iterdir()) == sorted(before)
    finally:
        subprocess.run(['umount', str(mount)], check=False)


def test_loop_messages_are_the_sim_bags(sim_bag: Path) -> None:
    assert len(loop_messages(sim_bag)) == 3 * 1000


def test_info_lists_service_events_as_rosbag2_does() -> None:
    """format_bag_metadata.cpp: service-event topics under Service information (indent 21),
    not in Topic information nor in Messages; sizes as format_file_size."""
    import os
    import time as time_module

    from tdc_control.bag.info import ros2_bag_info_text, size_text
    from tdc_control.bag.metadata import BagMetadata, FileInfo, TopicInfo
    topics = [TopicInfo('/b', 'std_msgs/msg/String', [], '', 2),
              TopicInfo('/a', 'std_msgs/msg/String', [], '', 1),
              TopicInfo('/add/_service_event', 'example_interfaces/srv/AddTwoInts_Event', [],
                        '', 4),
              TopicInfo('/sub/_service_event', 'example_interfaces/srv/Trigger_Event', [], '',
                        6)]
    meta = BagMetadata(topics, [FileInfo('x_0.mcap', 1_700_000_000_123_456_789, 5, 13)],
                       1_700_000_000_123_456_789, 1_500_000_001, '', storage_identifier='mcap')
    saved = os.environ.get('TZ')
    os.environ['TZ'] = 'UTC'
    time_module.tzset()
    try:
        text = ros2_bag_info_text(meta, 1536)
    finally:
        if saved is None:
            os.environ.pop('TZ')
        else:
            os.environ['TZ'] = saved
        time_module.tzset()
    assert text.split('\n') == [
        '',
        'Files:             x_0.mcap',
        'Bag size:          1.5 KiB',
        'Storage id:        mcap',
        'ROS Distro:        unknown',
        'Duration:          1.500000001s',
        'Start:             Nov 14 2023 22:13:20.123456789 (1700000000.123456789)',
        'End:               Nov 14 2023 22:13:21.623456790 (1700000001.623456790)',
        'Messages:          3',
        'Topic information: Topic: /a | Type: std_msgs/msg/String | Count: 1 | '
        'Serialization Format: cdr',
        '                   Topic: /b | Type: std_msgs/msg/String | Count: 2 | '
        'Serialization Format: cdr',
        'Service:           2',
        'Service information: Service: /add | Type: example_interfaces/srv/AddTwoInts | '
        'Event Count: 4 | Serialization Format: cdr',
        '                     Service: /sub | Type: example_interfaces/srv/Trigger | '
        'Event Count: 6 | Serialization Format: cdr',
        '', '']
    assert [size_text(n) for n in (0, 1023, 1024, 5 * 1024**3, 3 * 1024**5)] == [
        '0 B', '1023 B', '1.0 KiB', '5.0 GiB', '3072.0 TiB']


def test_json_output_has_no_nan(capsys: pytest.CaptureFixture[str]) -> None:
    """Every command's --json goes through print_json: not-a-number values are null."""
    import numpy as np

    from tdc_control.commands.common import print_json
    print_json({'a': float('nan'), 'b': np.array([1.0, np.inf]), 'c': [np.float64(-np.inf)],
                'd': {'e': np.nan}, 'f': 2})
    assert json.loads(capsys.readouterr().out, parse_constant=_no_constant) == {
        'a': None, 'b': [1.0, None], 'c': [None], 'd': {'e': None}, 'f': 2}
