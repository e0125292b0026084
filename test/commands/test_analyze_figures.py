"""What ``tdc analyze`` computes (commands.analyze_figures): its ``--sweep`` grid, and the
paper-001 loop built from a configured filtered-TDC law on the azimuth stage."""

from __future__ import annotations

import numpy as np
import pytest
from support.loop_validation import CONFIG

from tdc_control.analysis.choices import INERTIA_SWEEPS, LOOP_SWEEPS
from tdc_control.commands.analyze_figures import filtered_tdc_loop, parse_sweep
from tdc_control.laws import build_law
from tdc_control.laws.filtered_tdc import FilteredTdc
from tdc_control.params import ConfigError
from tdc_control.sim.configs import load_configs
from tdc_plant_sim import build_plant
from tdc_plant_sim.azimuth_stage import AzimuthStage


def test_a_sweep_is_n_values_from_start_to_stop() -> None:
    name, grid = parse_sweep(' b_hat =5:25:5', LOOP_SWEEPS)
    assert name == 'b_hat'
    assert np.array_equal(grid, [5.0, 10.0, 15.0, 20.0, 25.0])


@pytest.mark.parametrize('text, message', [
    ('m_bar', 'expected NAME=START:STOP:N'),
    ('m_bar=1:2', 'expected NAME=START:STOP:N'),
    ('b_hat=1:2:3', 'is not one of m_bar, k_d, k_p, inertia'),
    ('m_bar=a:2:3', 'START and STOP must be numbers, N an integer'),
    ('m_bar=1:2:0', 'N must be >= 1'),
    ('m_bar=1:inf:3', 'START, STOP finite'),
])
def test_a_bad_sweep_is_refused_with_what_was_expected(text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        parse_sweep(text, INERTIA_SWEEPS)


def test_the_001_loop_takes_the_law_s_gains_and_the_stage_s_model() -> None:
    controller, plant_params = load_configs(str(CONFIG / 'filtered_tdc.yaml'),
                                            str(CONFIG / 'azimuth_stage.yaml'))
    plant = build_plant(plant_params)
    assert isinstance(plant, AzimuthStage)
    law = build_law(controller, plant.n_joints)
    assert isinstance(law, FilteredTdc)
    loop = filtered_tdc_loop(law, plant)
    assert (loop.b, loop.omega_n, loop.zeta_n) == (plant.params.b, plant.params.omega_n,
                                                   plant.params.zeta_n)
    assert (loop.b_hat, loop.omega_c, loop.k_p, loop.k_d) == (
        float(law.b_hat[0]), float(law.omega_c[0]), float(law.k_p[0]), float(law.k_d[0]))
    assert loop.sample_period == law.sample_period
