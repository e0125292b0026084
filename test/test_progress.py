"""Progress bars: drawn on a terminal (a pseudo-terminal here), never with ``--json`` nor
when the output is piped."""

from __future__ import annotations

import fcntl
import io
import json
import os
import pty
import re
import select
import struct
import subprocess
import termios
import time
from collections.abc import Sequence
from pathlib import Path

import pytest

from tdc_control.progress import Progress, track, wanted
from tdc_control.ros.processes import executable

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / 'config'
# tqdm's "[elapsed<remaining" : the bar carries its estimate
ESTIMATE = re.compile(r'\[\d\d:\d\d<\d\d:\d\d')


def environment(base: dict[str, str] | None = None) -> dict[str, str]:
    """``base`` (default: this process's) with every bar drawn at once, on an xterm."""
    return {**(os.environ if base is None else base), 'TDC_PROGRESS_DELAY_S': '0',
            'TERM': 'xterm'}


def run_on_pty(argv: Sequence[str], env: dict[str, str], timeout_s: float = 300.0) -> str:
    """Run with stdin, stdout and stderr on a pseudo-terminal; everything it wrote."""
    master, slave = pty.openpty()
    # a terminal of 24 rows × 100 columns, as a window would have
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack('HHHH', 24, 100, 0, 0))
    process = subprocess.Popen(list(argv), stdin=slave, stdout=slave, stderr=slave, env=env,
                               cwd=REPO, close_fds=True)
    os.close(slave)
    chunks = []
    deadline = time.monotonic() + timeout_s
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 0.2)
            if ready:
                try:
                    data = os.read(master, 65536)
                except OSError:          # EIO: the child closed the terminal
                    break
                if not data:
                    break
                chunks.append(data)
            elif process.poll() is not None:
                break
        assert process.wait(30.0) == 0, b''.join(chunks).decode(errors='replace')
    finally:
        if process.poll() is None:
            process.kill()
        os.close(master)
    return b''.join(chunks).decode(errors='replace')


def run_piped(argv: Sequence[str], env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    done = subprocess.run(list(argv), env=env, cwd=REPO, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    return done


# ------------------------------------------------------------------ the module
def test_no_bar_off_a_terminal_or_when_quiet() -> None:
    stream = io.StringIO()
    assert not wanted(stream=stream)
    with Progress(10, 'work', stream=stream, delay_s=0.0) as progress:
        progress.update_to(5)
        assert not progress.shown
    assert stream.getvalue() == ''
    master, slave = pty.openpty()
    with os.fdopen(slave, 'w') as terminal:
        assert wanted(stream=terminal) and not wanted(quiet=True, stream=terminal)
        with Progress(10, 'work', stream=terminal, delay_s=0.0) as progress:
            assert progress.shown
            time.sleep(0.2)              # past tqdm's minimum interval between redraws
            progress.update_to(4)
            progress.update_to(3)        # never backwards
            assert progress.done == 4
        terminal.flush()
        drawn = ''
        while select.select([master], [], [], 0.5)[0]:
            drawn += os.read(master, 65536).decode()
    os.close(master)
    assert 'work:' in drawn and '4/10' in drawn


def test_counting_and_track_pass_everything_through() -> None:
    with Progress(3, 'calls', quiet=True) as progress:
        double = progress.counting(lambda x: 2 * x)
        assert [double(i) for i in range(3)] == [0, 2, 4]
        assert progress.done == 3
    assert list(track(iter('abc'), 3, 'letters', quiet=True)) == ['a', 'b', 'c']


# ------------------------------------------------------------------ the commands
SIM = ['sim', '--controller', str(CONFIG / 'tdcim.yaml'), '--plant', str(CONFIG / 'arm_1dof.yaml'),
       '--duration', '30']
SWEEP = ['analyze', '--controller', str(CONFIG / 'filtered_tdc.yaml'), '--plant',
         str(CONFIG / 'azimuth_stage.yaml'), '--deg', '--sweep', 'b_hat=300:1500:40']
TUNE = ['tune', '--plant', str(CONFIG / 'arm_2link.yaml'), '--samples', '400']


@pytest.mark.parametrize('command, label', [(SIM, 'tdc sim:'), (SWEEP, 'sweep b_hat:'),
                                            (TUNE, 'tdc tune: loops:')],
                         ids=['sim', 'analyze-sweep', 'tune'])
def test_bar_on_a_terminal_not_with_json_nor_piped(command: list[str], label: str) -> None:
    tdc = executable('tdc')
    env = environment()
    shown = run_on_pty([tdc, *command], env)
    assert label in shown and ESTIMATE.search(shown), shown
    as_json = run_on_pty([tdc, *command, '--json'], env)
    assert label not in as_json
    json.loads(as_json.replace('\r\n', '\n'))           # nothing but the JSON object
    piped = run_piped([tdc, *command], env)
    assert piped.stderr == '' and label not in piped.stdout and '\r' not in piped.stdout
    # the same report either way: the bar only adds to the terminal, and leaves no trace
    assert piped.stdout.splitlines()[-1] in shown


@pytest.mark.ros
def test_demo_bar_on_a_terminal(ros_env: dict[str, str], tmp_path: Path) -> None:
    tdc = executable('tdc')
    argv = [tdc, 'demo', '--duration', '0.5', '--bag', str(tmp_path / 'bag'), '--plot',
            str(tmp_path / 'demo.png')]
    shown = run_on_pty(argv, environment(ros_env))
    assert 'tdc demo:' in shown and re.search(r'\d+/500', shown), shown
    assert (tmp_path / 'demo.png').exists()
