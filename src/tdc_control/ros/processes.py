"""Node processes and private DDS domains: the console scripts, their ``--ros-args``, a
ROS_DOMAIN_ID claimed by a lock file, and a set of node processes stopped together.
"""

from __future__ import annotations

import fcntl
import itertools
import math
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from tdc_control.params_files import to_param_value, yaml_load

LOCK_DIR = Path(os.environ.get('TMPDIR', '/tmp')) / 'tdc_control_domains'


def executable(name: str) -> str:
    """The console script ``name`` next to this Python (a venv) or on PATH."""
    local = Path(sys.executable).parent / name
    if local.exists():
        return str(local)
    found = shutil.which(name)
    if found is None:
        raise FileNotFoundError(f'{name}: executable not found next to {sys.executable} nor '
                                'on PATH (pip install -e . installs it)')
    return found


def ros_args(params_files: Sequence[str | Path], overrides: Mapping[str, Any]) -> list[str]:
    """``--ros-args --params-file F … -p name:=value …`` for a node's command line."""
    args = ['--ros-args']
    for path in params_files:
        args += ['--params-file', str(path)]
    for name, value in overrides.items():
        args += ['-p', f'{name}:={param_text(to_param_value(value))}']
    return args


def param_text(value: Any) -> str:
    """A value as rcl reads it after ``-p name:=`` (YAML: true, 1.0, [1.0, 2.0], text)."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ('.nan' if math.isnan(value)
                                                         else ('.inf' if value > 0 else '-.inf'))
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(param_text(v) for v in value) + ']'
    if isinstance(value, str) and not isinstance(yaml_load(value) if value else '', str):
        # text YAML would read as another type ('0.0003', 'true'): quoted, it stays a string
        return "'" + value.replace("'", "''") + "'"
    return str(value)


_CLAIMS = itertools.count()


@contextmanager
def private_domain(env: Mapping[str, str] | None = None) -> Iterator[dict[str, str]]:
    """An environment on a ROS_DOMAIN_ID of its own (kept if already set), localhost only.

    Claims the id with an exclusive lock file, the same scheme as the test suite's, so
    parallel demos and tests never cross-talk. Successive claims in one process move on to
    the next id: a domain just released may still hold the endpoints of processes killed
    with SIGKILL (until their discovery lease runs out), which a new run would count as its
    subscribers.
    """
    environment = dict(os.environ if env is None else env)
    environment.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    environment.setdefault('PYTHONUNBUFFERED', '1')
    if 'ROS_DOMAIN_ID' in environment:
        yield environment
        return
    LOCK_DIR.mkdir(parents=True, exist_ok=True)
    start = (os.getpid() + next(_CLAIMS) * 37) % 100
    for offset in range(100):
        domain = 1 + (start + offset) % 100
        handle = open(LOCK_DIR / f'{domain}.lock', 'w')
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        try:
            environment['ROS_DOMAIN_ID'] = str(domain)
            yield environment
        finally:
            handle.close()
        return
    raise RuntimeError(f'no free ROS_DOMAIN_ID in 1..100 (locks in {LOCK_DIR})')


def spin_until(executor: Any, done: Callable[[], bool], timeout: float,
               step_s: float = 0.01) -> bool:
    """Spin ``executor`` until ``done()`` is true or ``timeout`` seconds passed (waking at
    least every ``step_s``); returns done()."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if done():
            return True
        executor.spin_once(timeout_sec=step_s)
    return bool(done())


@dataclass
class Nodes:
    """The processes of one live run and their log files."""

    processes: dict[str, subprocess.Popen[bytes]] = field(default_factory=dict)
    logs: dict[str, IO[bytes]] = field(default_factory=dict)

    def start(self, name: str, command: Sequence[str], env: Mapping[str, str],
              log_dir: Path) -> subprocess.Popen[bytes]:
        log = open(log_dir / f'{name}.log', 'wb')
        self.logs[name] = log
        process = subprocess.Popen(list(command), env=dict(env), stdout=log,
                                   stderr=subprocess.STDOUT)
        self.processes[name] = process
        return process

    def stop(self, timeout: float = 5.0) -> None:
        """SIGINT each running process, then SIGKILL what is left after ``timeout``."""
        for process in self.processes.values():
            if process.poll() is None:
                process.send_signal(2)
        deadline = time.monotonic() + timeout
        for process in self.processes.values():
            try:
                process.wait(max(0.1, deadline - time.monotonic()))
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait(5.0)
        for log in self.logs.values():
            log.close()

    def log_text(self, name: str) -> str:
        if not self.logs[name].closed:
            self.logs[name].flush()
        return Path(self.logs[name].name).read_text(encoding='utf-8', errors='replace')


def wait_for_line(stream: IO[str], predicate: Callable[[str], bool], timeout: float,
                  seen: list[str] | None = None) -> str:
    """Read lines until one satisfies ``predicate``; TimeoutError after ``timeout`` s,
    RuntimeError if the stream ends first.

    The lines are read from the pipe's file descriptor a byte at a time, not with
    ``stream.readline()``: the text wrapper reads ahead, so a second line that arrived with
    the first would sit in its buffer where ``select`` cannot see it, and the wait would
    time out with the line already received. Reading no further than the newline leaves
    everything after it in the pipe for a later call or ``communicate()``. So ``stream``
    must not have been read through its buffered methods before.
    """
    import select
    fd = stream.fileno()
    deadline = time.monotonic() + timeout
    pending = bytearray()
    while True:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            raise TimeoutError(f'timed out; output so far: {seen}'
                               + (f' + {bytes(pending)!r}' if pending else ''))
        readable, _, _ = select.select([fd], [], [], remaining)
        if not readable:
            continue
        byte = os.read(fd, 1)
        if not byte:
            raise RuntimeError(f'process ended; output so far: {seen}'
                               + (f' + {bytes(pending)!r}' if pending else ''))
        if byte != b'\n':
            pending += byte
            continue
        line = pending.decode('utf-8', 'replace') + '\n'
        pending.clear()
        if seen is not None:
            seen.append(line.rstrip())
        if predicate(line):
            return line
