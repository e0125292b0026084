"""What the CLI imports before it answers (structure, not timing: bench/bench_cli_startup.py
times it): `tdc --help` and `tdc <cmd> --help` load no heavy library and no numpy, a 1-DOF
`tdc sim` only what it runs."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import tdc_control
from tdc_control.cli import COMMANDS

REPO = Path(__file__).resolve().parents[2]
# the tree under test (the one this process imported), for the probe's interpreter too
SRC = Path(tdc_control.__file__).resolve().parents[1]
# each costs from a fifth of a second (rclpy) to over a second (scipy.signal, python-control)
HEAVY = ('scipy', 'matplotlib', 'rclpy', 'mujoco', 'numba', 'control')

PROBE = """
import contextlib, io, json, sys
from tdc_control.cli import build_parser, main
argv = json.loads(sys.argv[1])
out = io.StringIO()
with contextlib.redirect_stdout(out), contextlib.redirect_stderr(out):
    try:
        main(argv) if argv[-1:] != ['--help'] else build_parser(argv).parse_args(argv)
    except SystemExit:
        pass
print(json.dumps(sorted(sys.modules)))
"""


def loaded_modules(argv: list[str]) -> set[str]:
    """The modules in sys.modules of a fresh interpreter after the CLI ran ``argv``."""
    env = {**os.environ, 'PYTHONPATH': str(SRC)}
    done = subprocess.run([sys.executable, '-c', PROBE, json.dumps(argv)], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=120, check=True)
    return set(json.loads(done.stdout.splitlines()[-1]))


def heavy_in(modules: set[str]) -> list[str]:
    return sorted(m for m in modules if m.split('.')[0] in HEAVY)


def test_tdc_help_imports_no_heavy_library() -> None:
    modules = loaded_modules(['--help'])
    assert heavy_in(modules) == []
    # the list of commands needs none of their modules, nor numpy
    assert {m for m in modules if m.startswith('tdc_control.commands.')} == {
        'tdc_control.commands.summaries'}
    assert 'numpy' not in modules


def test_a_command_s_help_imports_no_other_command() -> None:
    commands = {m for m in loaded_modules(['gains', '--help'])
                if m.startswith('tdc_control.commands.')}
    assert commands <= {'tdc_control.commands.gains', 'tdc_control.commands.common',
                        'tdc_control.commands.summaries'}, commands


@pytest.mark.parametrize('argv', [[name, '--help'] for name in COMMANDS]
                         + [['bag', action, '--help'] for action in
                            ('record', 'play', 'info', 'recover', 'stats')],
                         ids=lambda argv: ' '.join(argv[:-1]))
def test_command_help_imports_no_heavy_library_nor_numpy(argv: list[str]) -> None:
    modules = loaded_modules(argv)
    assert heavy_in(modules) == []
    # numpy alone is a fifth of a second: no parser needs a module that imports it (yaml, a
    # fiftieth, the params files' parser, is allowed)
    assert 'numpy' not in modules, sorted(m for m in modules if m.startswith('tdc_'))


@pytest.mark.parametrize('module', ['tdc_control.commands.common', 'tdc_control.params',
                                    'tdc_control.analysis.choices',
                                    'tdc_control.metrics.windows'])
def test_the_modules_the_parsers_share_import_no_numpy(module: str) -> None:
    env = {**os.environ, 'PYTHONPATH': str(SRC)}
    done = subprocess.run([sys.executable, '-c', f'import sys, {module}; '
                           "print('numpy' in sys.modules)"], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.strip() == 'False'


def test_a_1dof_sim_imports_only_what_it_runs() -> None:
    modules = loaded_modules(['sim', '--controller', 'config/tdcim.yaml', '--plant',
                              'config/arm_1dof.yaml', '--duration', '0.3'])
    assert 'tdc_plant_sim.arm_1dof' in modules  # it did run
    assert heavy_in(modules) == []
