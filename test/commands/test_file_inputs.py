"""Every file the CLI reads, given a file that is not what it expects: binary (not UTF-8), a
directory, a FIFO (never opened: it would block), unreadable, empty. Each is one line on
stderr naming the file, exit 2, no traceback and no hang."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from types import FrameType

import pytest

import tdc_control
from tdc_control import cli

REPO = Path(__file__).resolve().parents[2]
CONFIG = REPO / 'config'
TDCIM = str(CONFIG / 'tdcim.yaml')
ARM = str(CONFIG / 'arm_1dof.yaml')
BAG = REPO / 'bags' / 'tdcim'
BINARY = b'\x89PNG\r\n\x1a\n\x00\x00\x00\rIHDR\xff\xfe\x00\x10'

KINDS = ('binary', 'directory', 'fifo', 'empty')


def make(path: Path, kind: str) -> Path:
    """``path`` made into a ``kind`` of not-a-text-file."""
    if kind == 'binary':
        path.write_bytes(BINARY)
    elif kind == 'directory':
        path.mkdir()
    elif kind == 'fifo':
        os.mkfifo(path)
    elif kind == 'empty':
        path.write_text('')
    return path


class Blocked(BaseException):
    """Not an OSError nor an Exception: no handler of the code under test takes it."""


@pytest.fixture(autouse=True)
def no_hang() -> Iterator[None]:
    """A read that blocks (a FIFO opened) fails the test instead of hanging it."""
    def expired(signum: int, frame: FrameType | None) -> None:
        raise Blocked('the command blocked for 20 s (opened a FIFO?)')
    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(20)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def one_line_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    code = cli.main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2, (argv, err)
    assert len(err.splitlines()) == 1 and 'Traceback' not in err, err
    return err


def bag_with_metadata(tmp_path: Path, kind: str) -> Path:
    bag = tmp_path / 'bag'
    bag.mkdir()
    shutil.copy(BAG / 'tdcim_0.mcap', bag)
    make(bag / 'metadata.yaml', kind)
    return bag


def mujoco_plant(tmp_path: Path, model: Path) -> Path:
    plant = tmp_path / 'plant.yaml'
    plant.write_text(f'/**:\n  ros__parameters:\n    model: mujoco\n'
                     f'    mujoco.model: {model}\n')
    return plant


# (name, argv of the bad path X and tmp_path, the text the line must name)
INPUTS: list[tuple[str, Callable[[Path, Path], list[str]]]] = [
    ('controller params', lambda x, _: ['sim', '--controller', str(x), '--plant', ARM]),
    ('plant params', lambda x, _: ['sim', '--controller', TDCIM, '--plant', str(x)]),
    ('analyze params', lambda x, _: ['analyze', '--controller', str(x), '--plant', ARM]),
    ('rerun params', lambda x, _: ['rerun', str(BAG), '--params-file', str(x)]),
    ('mujoco model', lambda x, t: ['sim', '--controller', TDCIM, '--plant',
                                   str(mujoco_plant(t, x)), '--duration', '0.01']),
    ('bag path', lambda x, _: ['bag', 'info', str(x)]),
    ('latency bag path', lambda x, _: ['sim', '--controller', TDCIM, '--plant', ARM,
                                       '--latency', f'bag:{x}', '--duration', '0.01']),
    ('plot bag path', lambda x, t: ['plot', str(x), '-o', str(t / 'out.png')]),
]


# a directory is what a bag path names: its metadata is the next test's
CASES = [(name, argv, kind) for name, argv in INPUTS for kind in KINDS
         if not (kind == 'directory' and name.endswith('bag path'))]


@pytest.mark.parametrize(('name', 'argv', 'kind'), CASES,
                         ids=[f'{name}-{kind}' for name, _, kind in CASES])
def test_a_bad_file_is_one_line_naming_it(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                          name: str, argv: Callable[[Path, Path], list[str]],
                                          kind: str) -> None:
    bad = make(tmp_path / f'bad_{kind}', kind)
    line = one_line_error(argv(bad, tmp_path), capsys)
    assert str(bad) in line, line


@pytest.mark.parametrize('kind', KINDS)
@pytest.mark.parametrize('command', ['info', 'latency', 'plot', 'stats'])
def test_a_bag_whose_metadata_is_a_bad_file_is_one_line_naming_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], command: str, kind: str) -> None:
    bag = bag_with_metadata(tmp_path, kind)
    argv = {'info': ['bag', 'info', str(bag)], 'stats': ['bag', 'stats', str(bag)],
            'plot': ['plot', str(bag), '-o', str(tmp_path / 'out.png')],
            'latency': ['sim', '--controller', TDCIM, '--plant', ARM, '--latency',
                        f'bag:{bag}', '--duration', '0.01']}[command]
    line = one_line_error(argv, capsys)
    assert str(bag / 'metadata.yaml') in line, line


@pytest.mark.parametrize('kind', ['directory', 'fifo'])
def test_the_layout_output_path_that_is_no_file_is_one_line_naming_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], kind: str) -> None:
    bad = make(tmp_path / 'layout.json', kind)
    line = one_line_error(['view', '--layout', str(bad)], capsys)
    assert str(bad) in line, line


def test_an_unreadable_params_file_is_one_line_naming_it(tmp_path: Path) -> None:
    """chmod 000. Root reads it anyway (CAP_DAC_OVERRIDE): as root, the command runs
    without the two capabilities that bypass file permissions (``setpriv``)."""
    params = tmp_path / 'secret.yaml'
    params.write_text(Path(TDCIM).read_text())
    params.chmod(0)
    prefix: list[str] = []
    if os.geteuid() == 0:
        setpriv = shutil.which('setpriv')
        if setpriv is None:
            pytest.skip('run as root without setpriv: no way here to make a file unreadable')
        prefix = [setpriv, '--bounding-set', '-dac_override,-dac_read_search']
    src = Path(tdc_control.__file__).resolve().parents[1]
    done = subprocess.run([*prefix, sys.executable, '-m', 'tdc_control.cli', 'sim',
                           '--controller', str(params), '--plant', ARM],
                          env={**os.environ, 'PYTHONPATH': str(src)}, capture_output=True,
                          text=True, timeout=120)
    err = done.stderr.strip()
    assert done.returncode == 2, err
    assert len(err.splitlines()) == 1 and str(params) in err and 'ermission' in err, err
