"""The nodes on one params file for both (a launch setup's ``/**`` file): each starts, skips
the other's parameters, warns about a name of no node; a typo in its own section still
stops it (one line, exit 2)."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

CONFIG = Path(__file__).resolve().parents[2] / 'config'
PYTHON = sys.executable

pytestmark = pytest.mark.ros


def shared_file(path: Path, sections: dict[str, dict[str, Any]] | None = None) -> Path:
    merged: dict[str, Any] = {}
    for name in ('tdcim.yaml', 'arm_1dof.yaml'):
        merged.update(yaml.safe_load((CONFIG / name).read_text())['/**']['ros__parameters'])
    merged['k_dd'] = [3.0]       # a typo of no node's name, under the wildcard
    document: dict[str, Any] = {'/**': {'ros__parameters': merged}}
    for node, params in (sections or {}).items():
        document[node] = {'ros__parameters': params}
    path.write_text(yaml.safe_dump(document))
    return path


def wait_for(log: Path, text: str, proc: subprocess.Popen[bytes], timeout_s: float) -> str:
    """The log once it holds ``text`` (or the process ended, or the timeout passed)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline and proc.poll() is None:
        content = log.read_text(errors='replace')
        if text in content:
            return content
        time.sleep(0.1)
    return log.read_text(errors='replace')


def test_both_nodes_start_on_one_file_and_warn_only_about_a_name_of_neither(
        ros_env: dict[str, str], tmp_path: Path) -> None:
    path = shared_file(tmp_path / 'both.yaml')
    procs: dict[str, tuple[subprocess.Popen[bytes], Path]] = {}
    ready = {'controller': 'law tdcim on joint1', 'plant': 'model arm_1dof (joint1)'}
    try:
        for name, module in (('controller', 'tdc_control.ros.controller_node'),
                             ('plant', 'tdc_plant_sim.plant_node')):
            log = tmp_path / f'{name}.log'
            with open(log, 'wb') as out:
                procs[name] = (subprocess.Popen(
                    [PYTHON, '-m', module, '--ros-args', '--params-file', str(path)],
                    env=ros_env, stdout=out, stderr=subprocess.STDOUT), log)
        for name, (proc, log) in procs.items():
            content = wait_for(log, ready[name], proc, 90.0)
            assert proc.poll() is None, (name, content)   # running, not exited
            assert ready[name] in content, (name, content)
            warnings = [line for line in content.splitlines() if 'WARN' in line]
            # the other node's names (gravity, m_bar, …) pass in silence; k_dd is named
            assert len(warnings) == 1, (name, warnings)
            assert "'k_dd'" in warnings[0] and "did you mean 'k_d'?" in warnings[0]
    finally:
        for proc, _ in procs.values():
            proc.terminate()
        for proc, _ in procs.values():
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=30)


@pytest.mark.parametrize(('module', 'section', 'typo', 'hint'), [
    ('tdc_control.ros.controller_node', 'tdc_controller', {'m_barr': [0.4]}, 'm_bar'),
    ('tdc_plant_sim.plant_node', '/tdc_plant_sim', {'masss': 2.0}, 'mass')])
def test_a_typo_in_the_node_s_own_section_stops_it(ros_env: dict[str, str], tmp_path: Path,
                                                   module: str, section: str,
                                                   typo: dict[str, Any], hint: str) -> None:
    path = shared_file(tmp_path / 'both.yaml', {section: typo})
    done = subprocess.run([PYTHON, '-m', module, '--ros-args', '--params-file', str(path)],
                          env=ros_env, capture_output=True, text=True, timeout=90)
    assert done.returncode == 2, done.stderr
    name = next(iter(typo))
    errors = done.stderr.strip().splitlines()
    assert len(errors) == 1 and f"'{name}' (did you mean '{hint}'?)" in errors[0], errors
