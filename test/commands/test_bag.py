"""``tdc bag info|recover|play``, ``tdc sim --output``, ``tdc rerun``, ``tdc plot`` from the
command line (no DDS): bad inputs give one line, exit 2, no traceback and leave files alone."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
import yaml
from support.bags import check_third_party_readers, file_state
from support.live_load import TDC

from tdc_control.bag import BagReader
from tdc_control.bag.cdr import deserialize
from tdc_control.sim.bag_output import JTC_STATE_TYPE, jtc_state_definition_installed

REPO = Path(__file__).resolve().parents[2]
ARM = str(REPO / 'config' / 'arm_1dof.yaml')
# ~/controller_state: control_msgs' type where its definition is installed, else the layout
STATE_TYPE = (JTC_STATE_TYPE if jtc_state_definition_installed()
              else 'std_msgs/msg/Float64MultiArray')


def tdc(*args: str, check: bool = True) -> subprocess.CompletedProcess[str]:
    result = subprocess.run([TDC, *args], capture_output=True, text=True, timeout=120)
    if check:
        assert result.returncode == 0, result.stderr
    return result


@pytest.fixture(scope='module')
def sim_bags(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp('sim')
    bags = {}
    for law in ('tdcim', 'ipid'):
        bags[law] = root / law
        tdc('sim', '--controller', str(REPO / 'config' / f'{law}.yaml'), '--plant', ARM,
            '--duration', '3', '--output', str(bags[law]))
    return bags


def test_sim_output_is_a_lockstep_bag(sim_bags: dict[str, Path]) -> None:
    bag = sim_bags['tdcim']
    counts = check_third_party_readers(bag)
    assert counts == {'/clock': 3000, '/joint_states': 3000, '/effort_commands': 3000,
                      '/tdc_controller/controller_state': 3000,
                      '/tdc_controller/law_state': 3000, '/diagnostics': 3}
    reader = BagReader(bag)
    assert {t.name: t.type for t in reader.metadata.topics} == {
        '/clock': 'rosgraph_msgs/msg/Clock', '/joint_states': 'sensor_msgs/msg/JointState',
        '/effort_commands': 'sensor_msgs/msg/JointState',
        '/tdc_controller/controller_state': STATE_TYPE,
        '/tdc_controller/law_state': 'std_msgs/msg/Float64MultiArray',
        '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray'}
    stamps = []
    for message in reader.messages(['/joint_states']):
        msg = deserialize(message.data, message.type)
        stamps.append(msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec)
        assert message.log_time_ns == stamps[-1]
    assert stamps == [k * 1_000_000 for k in range(3000)]       # sim time k·L


@pytest.mark.parametrize('law', ['tdcim', 'ipid'])
def test_rerun_reproduces_the_recorded_efforts(sim_bags: dict[str, Path], law: str,
                                               tmp_path: Path) -> None:
    out = tmp_path / 'rr'
    result = tdc('rerun', str(sim_bags[law]), '--params-file',
                 str(REPO / 'config' / f'{law}.yaml'), '--json', '-o', str(out))
    summary = yaml.safe_load(result.stdout)
    assert summary['law'] == law and summary['samples'] == summary['matched'] == 3000
    assert max(summary['max_abs_difference']) < 1e-9          # N·m
    table = np.genfromtxt(out / 'rerun.csv', delimiter=',', names=True)
    assert len(table) == 3000
    assert np.max(np.abs(table['recorded_effort_joint1'] - table['rerun_effort_joint1'])) < 1e-9


def test_rerun_with_another_law_differs(sim_bags: dict[str, Path]) -> None:
    result = tdc('rerun', str(sim_bags['tdcim']), '--params-file',
                 str(REPO / 'config' / 'tdcim.yaml'), '--set', 'k_p=[400.0]', '--json')
    assert max(yaml.safe_load(result.stdout)['max_abs_difference']) > 1e-3


def test_plot_overlays_bags(sim_bags: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / 'fig7.png'
    tdc('plot', str(sim_bags['tdcim']), str(sim_bags['ipid']), '-o', str(out))
    assert out.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' and out.stat().st_size > 20_000


def test_info_prints_what_ros2_bag_info_prints(sim_bags: dict[str, Path]) -> None:
    """Line for line rosbag2_py's format_bag_metadata.cpp (Jazzy) + print_output, local time
    (TZ=UTC here), then our extras after an empty line."""
    import os
    bag = sim_bags['ipid']
    size = (bag / 'ipid_0.mcap').stat().st_size
    result = subprocess.run([TDC, 'bag', 'info', str(bag)], capture_output=True, text=True,
                            timeout=120, env={**os.environ, 'TZ': 'UTC'})
    assert result.returncode == 0, result.stderr
    indent = ' ' * 19
    expected = [
        '',
        'Files:             ipid_0.mcap',
        f'Bag size:          {size / 1024:.1f} KiB',
        'Storage id:        mcap',
        'ROS Distro:        jazzy',
        'Duration:          2.999000000s',
        'Start:             Jan  1 1970 00:00:00.000000000 (0.000000000)',
        'End:               Jan  1 1970 00:00:02.999000000 (2.999000000)',
        'Messages:          15003',
        'Topic information: Topic: /clock | Type: rosgraph_msgs/msg/Clock | Count: 3000 | '
        'Serialization Format: cdr',
        f'{indent}Topic: /diagnostics | Type: diagnostic_msgs/msg/DiagnosticArray | Count: 3 | '
        'Serialization Format: cdr',
        f'{indent}Topic: /effort_commands | Type: sensor_msgs/msg/JointState | Count: 3000 | '
        'Serialization Format: cdr',
        f'{indent}Topic: /joint_states | Type: sensor_msgs/msg/JointState | Count: 3000 | '
        'Serialization Format: cdr',
        f'{indent}Topic: /tdc_controller/controller_state | Type: {STATE_TYPE}'
        ' | Count: 3000 | Serialization Format: cdr',
        f'{indent}Topic: /tdc_controller/law_state | Type: std_msgs/msg/Float64MultiArray'
        ' | Count: 3000 | Serialization Format: cdr',
        'Service:           0',
        'Service information: ',
        '',
    ]
    lines = result.stdout.split('\n')
    assert lines[:len(expected)] == expected
    assert lines[len(expected)] == 'Bag version:       9'


def _damaged(src: Path, dst: Path, kind: str) -> Path:
    import shutil
    shutil.copytree(src, dst)
    mcap = dst / f'{src.name}_0.mcap'
    data = bytearray(mcap.read_bytes())
    if kind == 'truncated':
        mcap.write_bytes(bytes(data[: len(data) // 2]))
    elif kind == 'garbage':
        mcap.write_bytes(np.random.default_rng(1).bytes(len(data)))
    elif kind == 'corrupt':
        from mcap.reader import make_reader
        with open(mcap, 'rb') as stream:
            summary = make_reader(stream).get_summary()
        assert summary is not None
        chunk = summary.chunk_indexes[0]
        middle = chunk.chunk_start_offset + chunk.chunk_length // 2   # inside compressed data
        data[middle:middle + 64] = b'\xa5' * 64
        mcap.write_bytes(bytes(data))
    elif kind == 'count':
        meta = (dst / 'metadata.yaml').read_text()
        (dst / 'metadata.yaml').write_text(meta.replace('message_count: 3000',
                                                        'message_count: 2999', 1))
    elif kind == 'metadata_garbage':
        (dst / 'metadata.yaml').write_text('rosbag2_bagfile_information: [1, 2\n')
    elif kind == 'no_metadata':
        (dst / 'metadata.yaml').unlink()
    elif kind == 'missing_file':
        mcap.unlink()
    return dst


BAD = ['truncated', 'garbage', 'corrupt', 'count', 'metadata_garbage', 'no_metadata',
       'missing_file']


def _commands(bag: Path, tmp_path: Path) -> list[tuple[str, ...]]:
    return [('bag', 'info', str(bag)), ('bag', 'play', str(bag)),
            ('plot', str(bag), '-o', str(tmp_path / 'x.png')),
            ('rerun', str(bag), '--params-file', str(REPO / 'config' / 'tdcim.yaml'))]


@pytest.mark.parametrize('kind', BAD)
def test_bad_bags_give_one_line_and_exit_2(sim_bags: dict[str, Path], tmp_path: Path,
                                           kind: str, capsys: pytest.CaptureFixture[str]
                                           ) -> None:
    from tdc_control.cli import main
    bag = _damaged(sim_bags['tdcim'], tmp_path / 'tdcim', kind)
    before = file_state(bag)
    for args in _commands(bag, tmp_path):
        # In-process (fast): an exception main() does not turn into a line fails the test.
        assert main(list(args)) == 2, args
        captured = capsys.readouterr()
        lines = captured.err.strip().splitlines()
        assert len(lines) == 1, captured.err
        assert 'error:' in lines[0] and str(bag) in lines[0], lines[0]
    assert file_state(bag) == before
    assert not (tmp_path / 'x.png').exists()


def test_bad_bag_from_the_shell_has_no_traceback(sim_bags: dict[str, Path],
                                                 tmp_path: Path) -> None:
    bag = _damaged(sim_bags['tdcim'], tmp_path / 'tdcim', 'corrupt')
    before = file_state(bag)
    for args in _commands(bag, tmp_path)[:2]:
        result = tdc(*args, check=False)
        assert result.returncode == 2, (args, result.stdout, result.stderr)
        assert len(result.stderr.strip().splitlines()) == 1, result.stderr
        assert 'Traceback' not in result.stderr and 'corrupt' in result.stderr
    assert file_state(bag) == before


def test_missing_directory_and_existing_output(tmp_path: Path, sim_bags: dict[str, Path]
                                               ) -> None:
    result = tdc('bag', 'info', str(tmp_path / 'nope'), check=False)
    assert result.returncode == 2 and 'no such bag directory' in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1
    before = file_state(sim_bags['ipid'])
    for args in (('bag', 'record', '-o', str(sim_bags['ipid']), '/joint_states'),
                 ('sim', '--controller', str(REPO / 'config' / 'ipid.yaml'), '--plant', ARM,
                  '--duration', '0.1', '--output', str(sim_bags['ipid']))):
        result = tdc(*args, check=False)
        assert result.returncode == 2 and 'never overwritten' in result.stderr, result.stderr
        assert 'Traceback' not in result.stderr
    assert file_state(sim_bags['ipid']) == before


def test_recover_command_salvages_a_truncated_bag(sim_bags: dict[str, Path],
                                                  tmp_path: Path) -> None:
    bag = _damaged(sim_bags['tdcim'], tmp_path / 'tdcim', 'truncated')
    result = tdc('bag', 'recover', str(bag))
    assert 'damaged' in result.stdout
    counts = check_third_party_readers(bag)
    assert 0 < sum(counts.values()) < 12003
    # What was salvaged is a prefix of the original, byte for byte.
    original = [m.data for m in BagReader(sim_bags['tdcim']).messages()]
    salvaged = [m.data for m in BagReader(bag).messages()]
    assert salvaged == original[:len(salvaged)]
