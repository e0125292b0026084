"""Benchmark of the CLI's start-up: how long ``tdc`` takes to answer, beside ``python -c pass``
(the interpreter's own start, the floor any command pays) measured in the same run.

Each case is a fresh interpreter (``python -m tdc_control.cli …``), run ``--repeat`` times in
turn with the others (so a load change hits every case alike); the figure is the median wall
time, absolute and as a ratio to the median of ``python -c pass``. The cases: ``tdc --help``,
``tdc <cmd> --help`` for every command, and a 1 s ``tdc sim`` of the paper's 1-DOF arm
(TDCIM, 1000 ticks, its text summary with the run metrics). The issue's targets: help under
0.3 s, the 1 s sim under 1 s.

    .venv/bin/python bench/bench_cli_startup.py [--repeat N]
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'src'))

from tdc_control.cli import COMMANDS  # noqa: E402

SIM = ['sim', '--controller', 'config/tdcim.yaml', '--plant', 'config/arm_1dof.yaml',
       '--duration', '1']


def cases() -> dict[str, list[str]]:
    cli = [sys.executable, '-m', 'tdc_control.cli']
    out = {'python -c pass': [sys.executable, '-c', 'pass'], 'tdc --help': cli + ['--help']}
    out.update({f'tdc {name} --help': cli + [name, '--help'] for name in COMMANDS})
    out['tdc sim 1 s (1-DOF)'] = cli + SIM
    return out


def wall_s(argv: list[str], env: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run(argv, cwd=ROOT, env=env, stdout=subprocess.DEVNULL, check=True)
    return time.perf_counter() - start


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--repeat', type=int, default=7)
    args = parser.parse_args()
    env = {**os.environ, 'PYTHONPATH': str(ROOT / 'src')}
    runs = cases()
    for argv in runs.values():    # warm the file cache and numba's/Python's caches once
        wall_s(argv, env)
    times: dict[str, list[float]] = {name: [] for name in runs}
    for _ in range(args.repeat):
        for name, argv in runs.items():
            times[name].append(wall_s(argv, env))
    floor = statistics.median(times['python -c pass'])
    print(f'{platform.node()}: {os.cpu_count()} CPUs, load average '
          f'{" ".join(f"{x:.2f}" for x in os.getloadavg())}, {args.repeat} runs each, median')
    print(f'{"case":<28} {"median s":>9} {"min s":>7} {"x pass":>7}')
    for name, values in times.items():
        median = statistics.median(values)
        print(f'{name:<28} {median:9.3f} {min(values):7.3f} {median / floor:7.1f}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
