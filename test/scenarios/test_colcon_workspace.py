"""The ROS-install path: a colcon workspace with this package in ``src/``, built and tested.

colcon-core, colcon-ros and the colcon-common-extensions pieces used here come from the venv
(on a ROS install they come with ROS). The workspace is a temporary directory whose
``src/tdc_control`` links to the repository, as a clone into a workspace would be; the
repository itself is not touched. The installed copy must be the one that runs: its
site-packages comes first on PYTHONPATH, which is what sourcing ``install/setup.bash`` does.
"""

from __future__ import annotations

import re
import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from tdc_control.laws import build_law
from tdc_control.reference.generators import Reference
from tdc_control.ros.processes import ros_args
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import run_closed_loop
from tdc_plant_sim import build_plant

REPO = Path(__file__).resolve().parents[2]
VENV_BIN = Path(sys.executable).parent
COLCON = str(VENV_BIN / 'colcon')
# What CI runs through colcon test: the ROS-free tests of the laws and the rosdep keys' check
# (which reads the package's files from the source tree). The whole suite runs in the same CI
# job through `make test` (and under `colcon test` when no selection is given); running it
# twice would double the job for no new information: this checks that colcon test runs the
# package's tests and counts them, and the installed executables are checked over DDS by the
# lockstep test below.
COLCON_TEST_SELECTION = 'not ros and not slow'
COLCON_TEST_PATHS = ('test/laws', 'test/scenarios/test_rosdep_keys.py')

pytestmark = pytest.mark.ros


@pytest.fixture(scope='module')
def workspace(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Path]:
    """``colcon build`` of a workspace holding the package, as the README's commands do."""
    ws = tmp_path_factory.mktemp('ws')
    (ws / 'src').mkdir()
    (ws / 'src' / 'tdc_control').symlink_to(REPO, target_is_directory=True)
    build = subprocess.run([COLCON, 'build'], cwd=ws, capture_output=True, text=True,
                           timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    assert 'Finished <<< tdc_control' in build.stdout
    yield ws


def test_colcon_test_runs_the_package_tests_and_test_result_counts_them(
        workspace: Path) -> None:
    test = subprocess.run([COLCON, 'test', '--packages-select', 'tdc_control',
                           '--pytest-args', '-m', COLCON_TEST_SELECTION, *COLCON_TEST_PATHS],
                          cwd=workspace, capture_output=True, text=True, timeout=900)
    assert test.returncode == 0, test.stdout[-4000:] + test.stderr[-4000:]
    result = subprocess.run([COLCON, 'test-result', '--all'], cwd=workspace,
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, result.stdout + result.stderr
    summary = re.search(r'Summary: (\d+) tests, (\d+) errors, (\d+) failures, (\d+) skipped',
                        result.stdout)
    assert summary is not None, result.stdout
    tests, errors, failures, skipped = (int(g) for g in summary.groups())
    assert (errors, failures, skipped) == (0, 0, 0), result.stdout
    # the count colcon reports is the junit file's, and it is every test of the selection
    suite = ElementTree.parse(workspace / 'build' / 'tdc_control' / 'pytest.xml').getroot()
    cases = list(suite.iter('testcase'))
    assert len(cases) == tests
    collected = subprocess.run([sys.executable, '-m', 'pytest', '--collect-only', '-q',
                                '-m', COLCON_TEST_SELECTION, '-p', 'no:cacheprovider',
                                *COLCON_TEST_PATHS],
                               cwd=REPO, capture_output=True, text=True, timeout=300)
    count = re.search(r'(\d+)(?:/\d+)? tests? collected|^(\d+) selected', collected.stdout,
                      re.M)
    names = [line for line in collected.stdout.splitlines() if '::' in line]
    assert count is not None or names, collected.stdout[-2000:]
    assert tests == len(names) > 100, (tests, len(names))
    assert any(case.get('classname', '').endswith('test_rosdep_keys') for case in cases)


def test_colcon_build_then_installed_executables_run_lockstep(
        ros_env: dict[str, str], workspace: Path) -> None:
    prefix = workspace / 'install' / 'tdc_control'
    lib = prefix / 'lib' / 'tdc_control'
    share = prefix / 'share' / 'tdc_control'
    site = next(prefix.glob('lib/python3*/site-packages'))
    for name in ('tdc', 'tdc_controller', 'tdc_plant_sim'):
        assert (lib / name).is_file(), name
    assert (share / 'package.xml').is_file() and (share / 'config' / 'tdcim.yaml').is_file()
    assert (share / 'rosdep' / 'tdc_control.yaml').is_file()
    assert (prefix.parent / 'tdc_control' / 'share' / 'ament_index' / 'resource_index'
            / 'packages' / 'tdc_control').exists()
    env = dict(ros_env)
    env['PYTHONPATH'] = f'{site}:{env.get("PYTHONPATH", "")}'.rstrip(':')
    where = subprocess.run(
        [sys.executable, '-c', 'import tdc_control.ros.controller_node as c, '
         'tdc_plant_sim.plant_node as p; print(c.__file__); print(p.__file__)'],
        env=env, capture_output=True, text=True, timeout=60)
    assert all(line.startswith(str(site)) for line in where.stdout.split()), where.stdout

    controller = subprocess.Popen(
        [str(lib / 'tdc_controller')] + ros_args([share / 'config' / 'tdcim.yaml'], {}),
        env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        plant = subprocess.run(
            [str(lib / 'tdc_plant_sim')] + ros_args([share / 'config' / 'arm_1dof.yaml'],
                                                    {'duration': 0.5}),
            env=env, capture_output=True, text=True, timeout=120)
    finally:
        controller.send_signal(2)
        try:
            out, _ = controller.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            controller.kill()
            out, _ = controller.communicate(timeout=5)
    log = plant.stdout + plant.stderr
    assert plant.returncode == 0, log
    done = re.search(r'done: (\d+) periods .* answered (\d+)/(\d+).* final position '
                     r'\[([^\]]+)\]', log)
    assert done is not None, log + out
    assert done.group(1) == '500' and done.group(2) == done.group(3) == '500'
    # the same 500 periods in-process: the final position agrees to the last digits
    c, p = load_configs(str(REPO / 'config' / 'tdcim.yaml'), str(REPO / 'config' /
                                                                 'arm_1dof.yaml'))
    arm = build_plant(p)
    run_closed_loop(build_law(c, 1), arm, Reference.from_params(c, 1), 0.5)
    assert np.isclose(float(done.group(4)), arm.measure().position[0], rtol=0, atol=1e-12)
    assert 'law tdcim' in out
