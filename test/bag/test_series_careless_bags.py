"""Bags from other publishers and careless recordings: every tool that reads a series says
which message breaks it (topic, stamp, what is wrong) instead of a traceback or a silent
wrong result. (Found by writing the variants other writers produce; the stance:
never accept silently.)"""

from __future__ import annotations

import io
import json
import shutil
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, IndexType, Writer

from tdc_control import cli
from tdc_control.bag import storage
from tdc_control.bag.cdr import typestore
from tdc_control.bag.metadata import BagError, default_qos
from tdc_control.bag.player import PlayOptions, play
from tdc_control.bag.reader import BagReader
from tdc_control.bag.series import joint_series
from tdc_control.bag.writer import BagWriter
from tdc_control.sim.bag_output import write_sim_bag
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import simulate

CONFIG = Path(__file__).resolve().parents[2] / 'config'
# (stamp ns, names, position, velocity, effort) of one JointState
State = tuple[int, Sequence[str], Sequence[float], Sequence[float], Sequence[float]]


def write_bag(path: Path, topics: dict[str, list[State]],
              arrays: dict[str, list[list[float]]] | None = None) -> Path:
    """JointState topics (and Float64MultiArray ones), each logged in list order, 1 ms
    apart (whatever its header stamp says)."""
    store = typestore('sensor_msgs/msg/JointState', 'std_msgs/msg/Float64MultiArray')
    types = store.types
    time_t, header_t = types['builtin_interfaces/msg/Time'], types['std_msgs/msg/Header']
    joint_t = types['sensor_msgs/msg/JointState']
    array_t, layout_t = types['std_msgs/msg/Float64MultiArray'], types[
        'std_msgs/msg/MultiArrayLayout']
    writer = BagWriter(path, 'none')
    try:
        for topic in topics:
            writer.add_topic(topic, 'sensor_msgs/msg/JointState', [default_qos()])
        for topic in arrays or {}:
            writer.add_topic(topic, 'std_msgs/msg/Float64MultiArray', [default_qos()])
        for topic, states in topics.items():
            for k, (stamp, names, position, velocity, effort) in enumerate(states):
                msg = joint_t(header_t(time_t(*divmod(stamp, 1_000_000_000)), ''),
                              list(names), np.array(position, dtype=float),
                              np.array(velocity, dtype=float), np.array(effort, dtype=float))
                writer.write(topic, bytes(store.serialize_cdr(msg, joint_t.__msgtype__)),
                             1 + k * 1_000_000)
        for topic, rows in (arrays or {}).items():
            for k, row in enumerate(rows):
                msg = array_t(layout_t([], 0), np.array(row, dtype=float))
                writer.write(topic, bytes(store.serialize_cdr(msg, array_t.__msgtype__)),
                             1 + k * 1_000_000)
    finally:
        writer.close()
    return path


def run(tmp_path: Path, name: str, states: list[State]) -> Path:
    commands = [(s, n, [], [], [0.0] * len(n)) for s, n, *_ in states]
    return write_bag(tmp_path / name, {'/joint_states': states, '/effort_commands': commands})


def steady(count: int, names: Sequence[str] = ('joint1',), start: int = 0) -> list[State]:
    n = len(names)
    return [(start + k * 1_000_000, names, [1e-3 * k] * n, [0.0] * n, [1.0] * n)
            for k in range(count)]


def fails(capsys: pytest.CaptureFixture[str], *args: str) -> str:
    assert cli.main(list(args)) == 2
    return capsys.readouterr().err


def test_a_joint_renamed_mid_run_is_named_not_taken_as_the_old(tmp_path: Path,
                                                                capsys) -> None:
    bag = run(tmp_path, 'renamed', steady(400) + [
        (s, ('elbow',), p, v, e) for s, _, p, v, e in steady(400, start=400_000_000)])
    err = fails(capsys, 'bag', 'stats', str(bag))
    assert "/joint_states at stamp 0.400000000 s names ['elbow'], not ['joint1']" in err


def test_a_reordered_name_list_is_followed(tmp_path: Path) -> None:
    """The same joints in another order from the middle on: each value stays with its joint
    (the order is found again whenever the name list changes, not only its length)."""
    first = [(k * 1_000_000, ('a', 'b'), [k, -k], [], []) for k in range(5)]
    then = [(k * 1_000_000, ('b', 'a'), [-k, k], [], []) for k in range(5, 10)]
    bag = write_bag(tmp_path / 'swapped', {'/joint_states': first + then})
    series = joint_series(BagReader(bag), '/joint_states')
    assert series.position is not None
    np.testing.assert_array_equal(series.position[:, 0], np.arange(10))
    np.testing.assert_array_equal(series.position[:, 1], -np.arange(10))
    assert series.velocity is None and series.effort is None


def test_unstamped_going_back_and_empty_messages(tmp_path: Path, capsys) -> None:
    zero = run(tmp_path, 'zero', [(0, n, p, v, e) for _, n, p, v, e in steady(200)])
    err = fails(capsys, 'rerun', '--params-file', str(CONFIG / 'tdcim.yaml'), str(zero))
    assert '199 of 200 messages repeat an earlier header stamp' in err
    assert 'does not stamp its messages' in err
    back = run(tmp_path, 'back', steady(300)[::-1])
    err = fails(capsys, 'bag', 'stats', str(back))
    assert 'at stamp 0.298000000 s goes back from 0.299000000 s' in err
    empty = run(tmp_path, 'empty', [(0, (), [], [], [])] + steady(10, start=1_000_000))
    assert '/joint_states at stamp 0.000000000 s names no joints' in fails(
        capsys, 'bag', 'stats', str(empty))
    # a lockstep re-send now and then is no problem: the first of each stamp is kept
    resent = steady(100)
    resent[10:10] = [resent[9]] * 3
    series = joint_series(BagReader(run(tmp_path, 'resent', resent)), '/joint_states')
    assert len(series.stamp_ns) == 100


def test_a_field_that_changes_length_names_the_message(tmp_path: Path, capsys) -> None:
    states = steady(300)
    states[250] = (states[250][0], ('joint1',), [0.1, 0.2], [0.0], [1.0])
    err = fails(capsys, 'bag', 'stats', str(run(tmp_path, 'mismatch', states)))
    assert '/joint_states at stamp 0.250000000 s: position has 2 values for 1 names' in err


def test_topics_of_another_type_are_named(tmp_path: Path, capsys) -> None:
    analyze = ['analyze', '--controller', str(CONFIG / 'tdcim.yaml'), '--plant',
               str(CONFIG / 'arm_1dof.yaml')]
    arrays = write_bag(tmp_path / 'arrays', {'/effort_commands': steady(50)},
                       {'/joint_states': [[0.0]] * 50})
    assert ('/joint_states is std_msgs/msg/Float64MultiArray; expected '
            'sensor_msgs/msg/JointState') in fails(capsys, *analyze, '--region', str(arrays))
    commands = write_bag(tmp_path / 'f64_commands', {'/joint_states': steady(50)},
                         {'/effort_commands': [[1.0]] * 50})
    err = fails(capsys, *analyze, '--latency', f'bag:{commands}')
    assert '/effort_commands is std_msgs/msg/Float64MultiArray' in err
    assert 'command_type joint_state' in err
    state = write_bag(tmp_path / 'state_as_js', {
        '/joint_states': steady(50), '/effort_commands': steady(50),
        '/tdc_controller/controller_state': steady(50)})
    err = fails(capsys, 'plot', '-o', str(tmp_path / 'x.png'), str(state))
    assert ('/tdc_controller/controller_state is sensor_msgs/msg/JointState; expected '
            'std_msgs/msg/Float64MultiArray') in err


def test_latency_and_region_from_too_little_or_non_finite_data(tmp_path: Path,
                                                               capsys) -> None:
    one = run(tmp_path, 'one', steady(1))
    err = fails(capsys, 'sim', '--controller', str(CONFIG / 'tdcim.yaml'), '--plant',
                str(CONFIG / 'arm_1dof.yaml'), '--duration', '0.05', '--latency',
                f'bag-sequence:{one}')
    assert 'fewer than two distinct stamps' in err
    states = steady(100)
    states[3] = (states[3][0], ('joint1',), [float('nan')], [0.0], [1.0])
    err = fails(capsys, 'analyze', '--controller', str(CONFIG / 'tdcim.yaml'), '--plant',
                str(CONFIG / 'arm_1dof.yaml'), '--region', str(run(tmp_path, 'nan', states)))
    assert '/joint_states at stamp 0.003000000 s has position [nan] (1 such samples)' in err


@pytest.fixture(scope='module')
def sim_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A 1 s tdc sim bag (the package's own writer)."""
    controller, plant = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    bag = tmp_path_factory.mktemp('sim') / 'run'
    write_sim_bag(simulate(controller, plant, 1.0), bag)
    return bag


def rewritten(bag: Path, finish: bool = True, swap_pairs: bool = False,
              **options: object) -> bytes:
    """``bag``'s MCAP as the mcap library writes it with ``options`` (another writer);
    ``swap_pairs``: each two messages in the other order (log times that go back)."""
    source = next(bag.glob('*.mcap'))
    out = io.BytesIO()
    writer = Writer(out, **options)            # type: ignore[arg-type]
    writer.start('ros2', 'test')
    channels: dict[int, int] = {}
    with source.open('rb') as stream:
        found = list(make_reader(stream).iter_messages())
    if swap_pairs:
        for i in range(0, len(found) - 1, 2):
            found[i], found[i + 1] = found[i + 1], found[i]
    for schema, channel, message in found:
        if channel.id not in channels:
            assert schema is not None
            schema_id = writer.register_schema(schema.name, schema.encoding, schema.data)
            channels[channel.id] = writer.register_channel(
                channel.topic, channel.message_encoding, schema_id, channel.metadata)
        writer.add_message(channels[channel.id], message.log_time, message.data,
                           message.publish_time)
    if finish:
        writer.finish()
    return out.getvalue()


def copy_with(bag: Path, target: Path, data: bytes) -> Path:
    """``bag``'s directory (metadata.yaml) with its MCAP file replaced by ``data``."""
    shutil.copytree(bag, target)
    next(target.glob('*.mcap')).write_bytes(data)
    return target


def test_recover_never_crashes_on_a_flipped_byte(sim_bag: Path, tmp_path: Path,
                                                 capsys) -> None:
    """One flipped byte in the middle of an uncompressed bag, at 20 places: recover salvages
    what it can or says there is nothing, never a traceback (a corrupt length once reached
    the mcap reader as an OverflowError, not counted as damage)."""
    data = rewritten(sim_bag, compression=CompressionType.NONE)
    middle = len(data) // 2
    for i, where in enumerate(range(middle - 140, middle + 140, 14)):
        damaged = bytearray(data)
        damaged[where] ^= 0xff
        bag = copy_with(sim_bag, tmp_path / f'flipped{i}', bytes(damaged))
        rc = cli.main(['bag', 'recover', str(bag)])
        assert rc in (0, 2), (where, capsys.readouterr())
        capsys.readouterr()


def test_a_complete_mcap_without_summary_or_index_is_read(sim_bag: Path, tmp_path: Path,
                                                          capsys,
                                                          monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    """Writers that leave out the summary (statistics, repeated channels) or the indexes
    write valid files: read through once, they give the bag's own figures; a file without
    its footer (a recording that did not finish) is for recover, and says so."""
    def stats(bag: Path) -> dict[str, object]:
        assert cli.main(['bag', 'stats', str(bag), '--json']) == 0, capsys.readouterr()
        summary = json.loads(capsys.readouterr().out)
        assert summary.pop('bag') == str(bag)
        return summary
    expected = stats(sim_bag)
    bare = {'use_statistics': False, 'repeat_channels': False, 'repeat_schemas': False,
            'use_summary_offsets': False}
    for name, options in (('nosummary', bare),
                          ('noindex', {**bare, 'index_types': IndexType.NONE}),
                          ('noindex_unordered', {**bare, 'index_types': IndexType.NONE,
                                                 'swap_pairs': True})):
        bag = copy_with(sim_bag, tmp_path / name, rewritten(sim_bag, **options))
        assert stats(bag) == expected
        assert BagReader(bag).metadata.message_count == BagReader(sim_bag).metadata.message_count
        times = [m.log_time_ns for m in BagReader(bag).messages()]
        assert times == sorted(times) and len(times) > 1000
    # a file in log-time order is streamed, not held in memory to be sorted
    with monkeypatch.context() as patched:
        def no_sorting(*args: object, **kwargs: object) -> None:
            raise AssertionError('sorted the whole file')
        patched.setattr(storage, '_sorted_by_log_time', no_sorting)
        ordered = tmp_path / 'noindex'
        assert sum(1 for _ in BagReader(ordered).messages()) == BagReader(
            ordered).metadata.message_count
        with pytest.raises(Exception, match='sorted the whole file'):
            list(BagReader(tmp_path / 'noindex_unordered').messages())
    unfinished = copy_with(sim_bag, tmp_path / 'unfinished',
                           rewritten(sim_bag, finish=False, **bare))
    assert '`tdc bag recover` salvages it' in fails(capsys, 'bag', 'stats', str(unfinished))


def test_play_names_the_topic_whose_type_is_not_installed(tmp_path: Path) -> None:
    """A bag with a message type this machine lacks: ``tdc bag play`` says which topic,
    before any node starts, and how to play the rest."""
    bag = tmp_path / 'custom'
    writer = BagWriter(bag, 'none')
    try:
        writer.add_topic('/foo', 'my_msgs/msg/Foo', [default_qos()], type_hash='RIHS01_' +
                         '0' * 64, definition='float64 x\n')
        writer.write('/foo', bytes(8), 1)
    finally:
        writer.close()
    with pytest.raises(BagError, match=r"topic /foo: message type 'my_msgs/msg/Foo': no "
                       r'Python class my_msgs\.msg\.Foo installed \(play the others with '
                       r'--topics'):
        play(str(bag), PlayOptions())


def test_recover_leaves_out_a_byte_for_byte_copy(sim_bag: Path, tmp_path: Path,
                                                 capsys) -> None:
    """A copy of the bag's file beside it (``run_0 (copy).mcap``): recover would have listed
    both, every message twice; it leaves the copy out, says so and keeps it aside, and the
    bag is then intact with the original's messages once."""
    bag = tmp_path / 'copied'
    shutil.copytree(sim_bag, bag)
    original = next(bag.glob('*.mcap'))
    shutil.copyfile(original, bag / 'run_0 (copy).mcap')
    count = BagReader(sim_bag).metadata.message_count
    assert cli.main(['bag', 'recover', str(bag)]) == 0
    out = capsys.readouterr().out
    assert (f'run_0 (copy).mcap: the same bytes as {original.name} (a copy), left out of '
            'the bag') in out
    assert (bag / 'run_0 (copy).mcap.orig').is_file()
    assert BagReader(bag).metadata.message_count == count
    assert sum(1 for _ in BagReader(bag).messages()) == count
    assert 'nothing to recover' in fails(capsys, 'bag', 'recover', str(bag))
