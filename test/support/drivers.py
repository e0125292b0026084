"""The plant drivers' tests share these (no tests here)."""

from __future__ import annotations

from pathlib import Path

from tdc_control.params_files import load_params_file
from tdc_plant_sim import build_plant
from tdc_plant_sim.drivers import Action, RealtimeDriver
from tdc_plant_sim.plant import Plant

L = 1e-3


CONFIG = Path(__file__).resolve().parents[2] / 'config'


def arm() -> Plant:
    return build_plant(load_params_file(str(CONFIG / 'arm_1dof.yaml'), 'tdc_plant_sim'))


def silent_ticks(driver: RealtimeDriver, from_s: float, periods: int) -> list[Action]:
    """``periods`` ticks one period apart after wall time ``from_s``, no command between."""
    return [driver.tick(from_s + (i + 1) * driver.period) for i in range(periods)]
