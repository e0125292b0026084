"""``tdc tune``: choose M̄ per joint from a plant model and print a ready params YAML."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

import numpy as np

from tdc_control.commands.common import (
    add_config_arguments,
    format_joint_values,
    load_plant,
    print_json,
)
from tdc_control.commands.gains import _floats
from tdc_control.params import dump_params_yaml
from tdc_control.stability import INERTIA_LAWS
from tdc_control.tune import TuneResult, tune_m_bar
from tdc_plant_sim import build_plant
from tdc_plant_sim.arm_1dof import Arm1Dof
from tdc_plant_sim.plant import Plant

Array = np.ndarray


def plant_inertia_model(plant: Plant) -> tuple[Callable[[Array], Array], Array, Array]:
    """(θ ↦ M(θ), lower, upper joint range) of a plant, or a ValueError if it has none."""
    if isinstance(plant, Arm1Dof):
        inertia = plant.params.inertia_kg_m2            # m·l², constant
        return (lambda theta: np.array([[inertia]]), np.array([-np.pi]), np.array([np.pi]))
    mass_matrix = getattr(plant, 'mass_matrix', None)
    limits = getattr(plant, 'joint_limits', None)
    if mass_matrix is None or limits is None:
        raise ValueError(f'model: {plant.model!r} has no mass matrix M(θ) to tune M̄ from')
    lower, upper = limits()
    return mass_matrix, np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)


def tune_plant(plant_params: dict[str, Any], law: str = 'tdcim', k_d: Any = 20.0,
               k_p: Any = 100.0, sample_period: float | None = None, samples: int = 256,
               safety: float = 0.5) -> TuneResult:
    """Build the plant from flat params and choose M̄ over its workspace."""
    plant = build_plant(plant_params)
    if sample_period is None:
        sample_period = float(plant_params.get('sample_period', 0.001))
    mass_matrix, lower, upper = plant_inertia_model(plant)
    return tune_m_bar(mass_matrix, lower, upper, plant.joint_names, law, k_d, k_p,
                      sample_period, samples, safety)


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        'tune', help='choose M̄ per joint from the plant model: sample the configuration '
        "space, bound M̄ by the law's stability ratio, print a params YAML")
    add_config_arguments(parser, None, 'config/arm6.yaml')
    parser.add_argument('--workspace', type=int, default=256, metavar='SAMPLES',
                        help='configurations sampled (Halton) over the joint ranges (the '
                        "model's, or ±π) (default 256)")
    parser.add_argument('--law', default='tdcim', choices=INERTIA_LAWS,
                        help='law whose stability bound applies (default tdcim)')
    parser.add_argument('--k-d', type=_floats, default=[20.0], help='K_D per joint (1/s)')
    parser.add_argument('--k-p', type=_floats, default=[100.0], help='K_P per joint (1/s²)')
    parser.add_argument('--sample-period', type=float, default=None, metavar='L',
                        help="L in seconds (default: the plant file's sample_period or "
                        '0.001)')
    parser.add_argument('--safety', type=float, default=0.5,
                        help='M̄ = safety × the stability bound, in (0, 1] (default 0.5)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    plant_params = load_plant(args.plant, args.overrides)
    result = tune_plant(plant_params, args.law, args.k_d, args.k_p, args.sample_period,
                        args.workspace, args.safety)
    if args.json:
        summary = result.summary()
        summary['params'] = result.controller_params()
        print_json(summary)
        return 0
    print(f'# tdc tune: {args.plant}, {len(result.samples)} configurations, law '
          f'{result.law}, L = {result.sample_period:g} s, safety {result.safety:g}')
    print(f'# joints               : {", ".join(result.joint_names)}')
    print(f'# min diag M(θ) [kg·m²]: {format_joint_values(result.diagonal_min)}')
    print(f'# max diag M(θ) [kg·m²]: {format_joint_values(result.diagonal_max)}')
    print(f'# min 1/(M⁻¹)_jj        : {format_joint_values(result.effective_min)}'
          '   (each joint with the others free)')
    print(f'# critical M̄/M          : {format_joint_values(result.critical_ratio)}')
    print(f'# coupling κ           : {result.coupling:.6g} at θ = '
          f'[{format_joint_values(result.coupling_configuration)}]')
    print(f'# bound r·min E_j / κ  : {format_joint_values(result.bound)}')
    print(f'# M̄ = safety × bound   : {format_joint_values(result.m_bar)}')
    print(f'# lower edge M̄/M        : {format_joint_values(result.lowest_ratio)}')
    print(f'# lower bound on M̄      : {format_joint_values(result.lower_bound)}')
    if not result.feasible:
        print('# WARNING: M̄ is below the lower bound: on a pure inertia the slowest mode is '
              'unstable somewhere in the workspace (friction and damping may still hold it); '
              'lower K_D, raise --safety, or use --law tdc (a far wider window)')
    print('# iPID gains by Table 1: K = M̄·K_D/L², T_D = 1/K_D, T_I = K_D/K_P')
    print(dump_params_yaml(result.controller_params()), end='')
    return 0
