"""``colcon build`` of the repository, then the installed executables run the lockstep loop.

colcon-core and colcon-ros come from the venv; the build goes to a temporary directory (the
repository is not touched). The installed copy must be the one that runs: its
site-packages comes first on PYTHONPATH, which is what sourcing ``install/setup.bash`` does.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tdc_control.commands.common import load_configs
from tdc_control.laws import build_law
from tdc_control.live import ros_args
from tdc_control.reference import Reference
from tdc_control.sim import run_closed_loop
from tdc_plant_sim import build_plant

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent

pytestmark = pytest.mark.ros


def test_colcon_build_then_installed_executables_run_lockstep(
        ros_env: dict[str, str], tmp_path: Path) -> None:
    build = subprocess.run(
        [str(VENV_BIN / 'colcon'), '--log-base', str(tmp_path / 'log'), 'build',
         '--base-paths', str(REPO), '--build-base', str(tmp_path / 'build'),
         '--install-base', str(tmp_path / 'install')],
        cwd=tmp_path, env=ros_env, capture_output=True, text=True, timeout=300)
    assert build.returncode == 0, build.stdout + build.stderr
    assert 'Finished <<< tdc_control' in build.stdout
    prefix = tmp_path / 'install' / 'tdc_control'
    lib = prefix / 'lib' / 'tdc_control'
    share = prefix / 'share' / 'tdc_control'
    site = next(prefix.glob('lib/python3*/site-packages'))
    for name in ('tdc', 'tdc_controller', 'tdc_plant_sim'):
        assert (lib / name).is_file(), name
    assert (share / 'package.xml').is_file() and (share / 'config' / 'tdcim.yaml').is_file()
    assert (prefix.parent / 'tdc_control' / 'share' / 'ament_index' / 'resource_index'
            / 'packages' / 'tdc_control').exists()
    env = dict(ros_env)
    env['PYTHONPATH'] = f'{site}:{env.get("PYTHONPATH", "")}'.rstrip(':')
    where = subprocess.run(
        [sys.executable, '-c', 'import tdc_control.controller_node as c, '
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
