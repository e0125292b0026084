"""The recorder's load publisher (support.live_load) is a valid script."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest
from support.live_load import PUBLISHER, TDC, wait_for_line, wait_recording


def test_publisher_script_compiles() -> None:
    compile(PUBLISHER, '<publisher>', 'exec')
    assert os.path.exists(TDC)


def _writer(script: str) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, '-c', script], stdout=subprocess.PIPE, text=True)


def test_lines_that_arrive_together_are_all_seen() -> None:
    """Two lines in one write: both are found (a buffered readline would hide the second
    from select), and what follows them is left for communicate()."""
    process = _writer('import sys, time\n'
                      "sys.stdout.write('recording /a\\nrecording /b\\n'); sys.stdout.flush()\n"
                      "time.sleep(0.5); print('rest')\n")
    try:
        assert process.stdout is not None
        assert wait_recording(process, ['/a', '/b'], timeout=20.0) == [
            'recording /a', 'recording /b']
        out, _ = process.communicate(timeout=20.0)
        assert out == 'rest\n'
    finally:
        process.kill()
        process.wait(10)


def test_a_silent_process_times_out_and_an_ended_one_says_so() -> None:
    silent = _writer("import sys, time\nsys.stdout.write('partial'); sys.stdout.flush()\n"
                     'time.sleep(30)\n')
    ended = _writer("print('only line')\n")
    try:
        assert silent.stdout is not None and ended.stdout is not None
        with pytest.raises(TimeoutError, match='partial'):
            wait_for_line(silent.stdout, lambda line: True, 0.5, [])
        with pytest.raises(RuntimeError, match='only line'):
            wait_for_line(ended.stdout, lambda line: line == 'never\n', 20.0, [])
    finally:
        for process in (silent, ended):
            process.kill()
            process.wait(10)
