"""The demo's real-time run read back from its bag (commands.recorded_run), without DDS."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from tdc_control.commands.recorded_run import result_from_bag
from tdc_control.sim.bag_output import write_sim_bag
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import simulate

CONFIG = Path(__file__).resolve().parents[2] / 'config'


def test_result_from_bag_is_the_recorded_run(tmp_path: Path) -> None:
    controller, plant = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    run = simulate(controller, plant, 0.3)
    write_sim_bag(run, tmp_path / 'bag')
    read = result_from_bag(tmp_path / 'bag', run.law, run.sample_period)
    assert read.joint_names == run.joint_names and len(read.time_s) == len(run.time_s)
    np.testing.assert_allclose(read.time_s, run.time_s, rtol=0, atol=1e-9)
    for name in ('reference', 'position', 'effort', 'effort_unsaturated',
                 'time_delay_estimate'):
        np.testing.assert_array_equal(getattr(read, name), getattr(run, name), err_msg=name)
    np.testing.assert_array_equal(read.velocity, run.velocity)
    assert read.summary()['rms_error_rad'] == run.summary()['rms_error_rad']
