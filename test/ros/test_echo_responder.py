"""The echo responders' command line (their DDS use: test/scenarios/test_realtime_loop.py)."""

from __future__ import annotations

import subprocess
import sys

import pytest

from tdc_control.ros.echo_responder import KINDS, echo_command, settings_arguments


@pytest.mark.parametrize('kind', KINDS)
def test_echo_command_runs_this_python_on_the_module(kind: str) -> None:
    command = echo_command(kind, '--priority', '50')
    assert command == [sys.executable, '-m', 'tdc_control.ros.echo_responder', '--echo', kind,
                       '--priority', '50']


def test_an_unknown_kind_is_refused_with_the_kinds_named() -> None:
    with pytest.raises(ValueError, match=r"echo kind: 'fast', expected one of raw, executor"):
        echo_command('fast')


def test_the_module_help_names_its_options() -> None:
    done = subprocess.run(echo_command('raw')[:3] + ['--help'], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == 0, done.stderr
    for option in ('--echo', '--priority', '--cpus', '--cpu-dma-latency', '--busy-poll'):
        assert option in done.stdout


def test_a_nodes_settings_become_the_responders_options() -> None:
    arguments = settings_arguments(thread_priority=50, cpu_affinity=[1], cpu_dma_latency=0)
    assert arguments == ['--priority', '50', '--cpus', '1', '--cpu-dma-latency', '0']
    assert settings_arguments() == ['--priority', '0', '--cpus', '', '--cpu-dma-latency', '-1']
