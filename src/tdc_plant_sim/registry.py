"""Plant models by name (the ``model`` parameter)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from tdc_control.params import ParamSpec, check_choice
from tdc_plant_sim.arm_1dof import Arm1Dof
from tdc_plant_sim.arm_2link import Arm2Link
from tdc_plant_sim.azimuth_stage import AzimuthStage
from tdc_plant_sim.mujoco_plant import MujocoPlant
from tdc_plant_sim.plant import Plant

PLANTS: dict[str, type[Plant]] = {
    Arm1Dof.model: Arm1Dof,
    AzimuthStage.model: AzimuthStage,
    Arm2Link.model: Arm2Link,
    MujocoPlant.model: MujocoPlant,
}

MODEL_SPEC = ParamSpec('model', 'arm_1dof', 'string',
                       'Plant model: ' + ', '.join(PLANTS) + '.', read_only=True)


def plant_specs(model: str) -> tuple[ParamSpec, ...]:
    return (MODEL_SPEC,) + PLANTS[check_choice('model', model, tuple(PLANTS))].SPECS


def build_plant(params: Mapping[str, Any]) -> Plant:
    """Build the plant named by ``params['model']`` from flat parameters."""
    model = check_choice('model', params.get('model', MODEL_SPEC.default), tuple(PLANTS))
    return PLANTS[model].from_params(params)
