"""Plant models by name (the ``model`` parameter)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from tdc_control.params import ConfigError, ParamSpec, check_choice, check_specs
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
                       'Plant model: ' + ', '.join(PLANTS) + '.', read_only=True,
                       choices=tuple(PLANTS))


def plant_specs(model: str) -> tuple[ParamSpec, ...]:
    return (MODEL_SPEC,) + PLANTS[check_choice('model', model, tuple(PLANTS))].SPECS


def check_plant_params(params: Mapping[str, Any]) -> dict[str, Any]:
    """Check every value that has a spec of the model against the spec's rule (the one the
    node's descriptors show); the checked values. A ConfigError names the field."""
    model = check_choice('model', params.get('model', MODEL_SPEC.default), tuple(PLANTS))
    specs = plant_specs(model)
    joints = params.get('joints', next(s.default for s in specs if s.name == 'joints'))
    n_joints = len(joints) if isinstance(joints, (list, tuple)) and joints else None
    return check_specs(params, specs, n_joints)


def build_plant(params: Mapping[str, Any]) -> Plant:
    """Build the plant named by ``params['model']`` from flat parameters.

    Values are checked by their specs first; what a model's constructor refuses beyond
    them (a cross-field rule, a model file that does not load) is a ConfigError too: every
    input here is configuration."""
    checked = check_plant_params(params)
    try:
        return PLANTS[checked['model'] if 'model' in checked else MODEL_SPEC.default
                      ].from_params(checked)
    except ConfigError:
        raise
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc
    except ArithmeticError as exc:     # finite values whose products overflow (r = 1e308)
        name, value = max(((k, v) for k, v in checked.items() if _magnitude(v) >= 0),
                          key=lambda item: _magnitude(item[1]), default=('model', None))
        reason = exc.args[-1] if exc.args else exc
        raise ConfigError(f'{name}: {value!r}: the {checked.get("model", MODEL_SPEC.default)} '
                          f'model overflows double precision with it ({reason}); expected a '
                          'physically sized value') from exc


def _magnitude(value: Any) -> float:
    """The largest |number| in a parameter value (-1 for non-numbers)."""
    items = value if isinstance(value, list) else [value]
    numbers = [abs(v) for v in items if isinstance(v, (int, float)) and not isinstance(v, bool)]
    return max(numbers, default=-1.0)
