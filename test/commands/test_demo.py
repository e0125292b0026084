"""`tdc demo`, the README's main job: live lockstep run, bag, summary and plot."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from tdc_control.bag.reader import BagReader
from tdc_control.bag.series import controller_state_series
from tdc_control.commands.live_run import DEMO_TOPICS
from tdc_control.commands.rerun import rerun_bag
from tdc_control.params_files import load_params_file

pytestmark = pytest.mark.ros
REPO = Path(__file__).resolve().parents[2]


def test_demo_records_the_run_and_plots_from_the_bag(ros_env, tmp_path):
    bag, png = tmp_path / 'bags' / 'tdcim', tmp_path / 'demo.png'
    out = subprocess.run([sys.executable, '-m', 'tdc_control.cli', 'demo', '--config',
                          str(REPO / 'config/tdcim.yaml'), '--duration', '1.0', '--bag',
                          str(bag), '--plot', str(png)], env=ros_env, cwd=tmp_path,
                         capture_output=True, text=True, timeout=240)
    assert out.returncode == 0, out.stdout + out.stderr
    assert 'max |Δτ| live − in-process: 0' in out.stdout, out.stdout
    assert png.stat().st_size > 10_000
    reader = BagReader(bag)
    assert set(DEMO_TOPICS) <= set(reader.topics)
    counts = {topic: info.message_count for topic, info in reader.topics.items()}
    # Every tick from the first: 1000 states, 1000 commands, 1000 controller states.
    for topic in ('/joint_states', '/effort_commands', '/tdc_controller/controller_state'):
        assert counts[topic] >= 1000, counts
    joints, fields = controller_state_series(reader)
    assert joints == ('joint1',)
    assert fields['stamp'][0, 0] == 0.0 and np.all(np.diff(fields['stamp'][:, 0]) > 0)
    # The recording alone explains the run: re-running it through TDCIM reproduces it.
    result = rerun_bag(str(bag), load_params_file(REPO / 'config/tdcim.yaml'))
    assert result['matched'] == result['samples'] >= 1000
    assert max(result['max_abs_difference']) <= 1e-9
    # A bag is never overwritten.
    again = subprocess.run([sys.executable, '-m', 'tdc_control.cli', 'demo', '--bag',
                            str(bag), '--duration', '0.1'], env=ros_env, cwd=REPO,
                           capture_output=True, text=True, timeout=60)
    assert again.returncode == 2 and 'is never overwritten' in again.stderr
