"""Manufacturer-style models for the MuJoCo tests (no tests here)."""

from __future__ import annotations

from pathlib import Path

from tdc_plant_sim import build_plant
from tdc_plant_sim.mujoco_plant import MujocoPlant

# TDCIM on the zoo arm: M̄ inside the stable range of both modes (0.02 chatters), no effort_limit
# (it comes from the servos' force ranges).
ZOO_CONTROLLER = {'law': 'tdcim', 'sample_period': 0.001, 'm_bar': [0.1, 0.005],
                  'k_d': [20.0], 'k_p': [100.0], 'reference.generator': 'eq33',
                  'reference.amplitude': [0.3, 0.4], 'reference.frequency': [0.5, 0.7]}


def urdf_plant(path: Path, **params: object) -> MujocoPlant:
    plant = build_plant({'model': 'mujoco', 'mujoco.model': str(path),
                         'sample_period': 0.001, **params})
    assert isinstance(plant, MujocoPlant)
    return plant
