"""The plant drivers' tests share these (no tests here)."""

from __future__ import annotations

from pathlib import Path

from tdc_control.params import load_params_file
from tdc_plant_sim import build_plant
from tdc_plant_sim.plant import Plant

L = 1e-3


CONFIG = Path(__file__).resolve().parents[2] / 'config'


def arm() -> Plant:
    return build_plant(load_params_file(str(CONFIG / 'arm_1dof.yaml'), 'tdc_plant_sim'))
