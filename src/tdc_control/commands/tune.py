"""``tdc tune``: choose M̄ per joint on the coupled loop and print a ready params YAML.

:func:`tdc_control.analysis.tune.tune_loop` on the linearised loop of
:mod:`tdc_control.analysis.closed_loop` (full M(q), damping, latency) over the region and
payload range.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from tdc_control.analysis.choices import INERTIA_LAWS
from tdc_control.commands.common import (
    add_config_arguments,
    add_region_arguments,
    float_list,
    format_joint_values,
    print_json,
)
from tdc_control.commands.summaries import SUMMARIES
from tdc_control.params import ConfigError, positive_float
from tdc_control.params_files import dump_params_yaml, parse_override

if TYPE_CHECKING:
    import numpy as np

    from tdc_control.analysis.tune import LoopTuneResult
    from tdc_plant_sim.plant import Plant


def plant_inertia_model(plant: Plant) -> tuple[Callable[[np.ndarray], np.ndarray], np.ndarray,
                                               np.ndarray]:
    """(θ ↦ M(θ), lower, upper joint range) of a plant, or a ValueError if it has none."""
    import numpy as np

    from tdc_plant_sim.arm_1dof import Arm1Dof
    from tdc_plant_sim.plant import InertiaModel
    if isinstance(plant, Arm1Dof):
        inertia = plant.params.inertia_kg_m2            # m·l², constant
        return (lambda theta: np.array([[inertia]]), np.array([-np.pi]), np.array([np.pi]))
    if not isinstance(plant, InertiaModel):
        raise ConfigError(f'model: {plant.model!r} has no mass matrix M(θ) to tune M̄ from')
    lower, upper = plant.joint_limits()
    return plant.mass_matrix, np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        'tune', help=SUMMARIES['tune'])
    add_config_arguments(parser, None, 'config/arm6.yaml')
    parser.add_argument('--controller', metavar='CONFIG',
                        help='controller params file: law, k_d, k_p, sample_period, '
                        'use_measured_effort and the reference (for --region reference) as '
                        'defaults')
    add_region_arguments(
        parser, "POSE±RANGE (YAML lists, rad), 'reference' or a bag directory (see tdc "
        "analyze); default: the model's joint ranges (±π where none)", 64,
        "τ(k−1) of the estimate (default: the controller's use_measured_effort, else "
        'reported)')
    parser.add_argument('--margin', type=float, default=0.3,
                        help='stable for every M̄ × c, 1/(1+g) ≤ c ≤ 1+g, on every sample '
                        '(default g = 0.3)')
    parser.add_argument('--gains', action='store_true',
                        help='also choose the bandwidth: K_D × f, K_P × f² for f from 2 to '
                        '0.25, the best predicted tracking')
    parser.add_argument('--law', choices=INERTIA_LAWS,
                        help="law (default: the controller config's, else tdcim)")
    parser.add_argument('--k-d', type=float_list, default=None, help='K_D per joint (1/s)')
    parser.add_argument('--k-p', type=float_list, default=None, help='K_P per joint (1/s²)')
    parser.add_argument('--sample-period', type=float, default=None, metavar='L',
                        help="L in seconds (default: the controller's, the plant file's, or "
                        '0.001)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.set_defaults(func=run)


def tune_command(args: argparse.Namespace) -> tuple[LoopTuneResult, dict[str, Any]]:
    """Everything ``tdc tune`` decides, from its arguments (for tests and the CLI)."""
    from tdc_control.analysis.region import parse_box, parse_payload, region_poses
    from tdc_control.analysis.tde_model import with_effort_argument
    from tdc_control.analysis.tune import tune_loop, workspace_samples
    from tdc_control.analysis.tune_estimate import CANDIDATES, choose_estimate, wants_choice
    from tdc_control.commands.analyze_figures import warn_start
    from tdc_control.latency.model import check_latency
    from tdc_control.laws.tde_effort import resolve_tde_effort
    from tdc_control.progress import Progress
    from tdc_control.sim.configs import (
        CONTROLLER_NODE,
        PLANT_NODE,
        check_controller,
        check_plant,
        load_node_params,
    )
    from tdc_plant_sim import build_plant
    plant_params = load_node_params(args.plant, PLANT_NODE)
    controller: dict[str, Any] = (load_node_params(args.controller, CONTROLLER_NODE)
                                  if args.controller else {})
    for text in args.overrides:
        name, value = parse_override(text)
        (controller if name in controller and name not in plant_params
         else plant_params)[name] = value
    # checked as the nodes check them: unknown names refused, every value by its rule
    plant_params = check_plant(plant_params, args.plant)
    if args.controller:
        controller = check_controller(controller)
    plant = build_plant(plant_params)
    law = args.law or controller.get('law', 'tdcim')
    k_d = args.k_d if args.k_d is not None else controller.get('k_d', [20.0])
    k_p = args.k_p if args.k_p is not None else controller.get('k_p', [100.0])
    period = args.sample_period or controller.get('sample_period') or plant_params.get(
        'sample_period', 0.001)
    use_measured = (args.effort != 'commanded' if args.effort is not None
                    else bool(controller.get('use_measured_effort', True)))
    latency = check_latency(args.latency, float(period))
    estimate = None
    if args.effort is not None or 'tde_effort' in controller:
        chosen = with_effort_argument(controller, args.effort, getattr(args, 'loop_delay', None),
                                      latency)
        kind, _ = resolve_tde_effort(chosen)
        estimate = (kind, float(chosen.get('loop_delay', 0.0)) if kind == 'aligned' else 0.0)
    box = None
    if args.region is None:
        lower, upper = plant_inertia_model(plant)[1:]
        poses = workspace_samples(lower, upper, args.samples)
        box = (0.5 * (lower + upper), 0.5 * (upper - lower))
        where = f"the model's joint ranges ({len(poses)} poses)"
    else:
        poses, where = region_poses(args.region, controller, plant.joint_names, args.samples,
                                    positive_float('--duration', args.duration))
        warn_start(args.region, controller, plant)
        box = parse_box(args.region, plant.n_joints)
    payloads = parse_payload(args.payload)
    # one step per pose analysed for a set of gains (7 sets with --gains; the remedies, if
    # any, come after the bar's end)
    total = len(poses) * (7 if args.gains else 1)
    choose = wants_choice(args.effort, controller, latency)
    total *= len(CANDIDATES) if choose else 1
    with Progress(total, 'tdc tune: loops', unit='pose', quiet=args.json) as progress:
        arguments = dict(plant=plant, law=law, k_d=k_d, k_p=k_p, sample_period=float(period),
                         poses=poses, payloads=payloads, latency=latency,
                         use_measured_effort=use_measured, margin=args.margin,
                         gains=args.gains, remedies=True, box=box,
                         progress=lambda: progress.update_to(progress.done + 1))
        if choose:
            result = choose_estimate(tune_loop, latency, **arguments)
        else:
            result = tune_loop(**arguments, estimate=estimate)
    info: dict[str, Any] = {'region': where, 'controller': controller}
    armature = getattr(plant, 'joint_armature', None)
    if not result.feasible and armature is not None:
        bare = [name for name, value in zip(plant.joint_names, armature()) if value == 0.0]
        if bare:
            info['note'] = (
                f'joints {", ".join(bare)} have no armature (rotor inertia) in the model. On '
                "a geared arm the drive's reflected rotor inertia (gear² × J_rotor, from "
                "its datasheet) is a large part of M(θ), the wrist joints' most of all; a "
                'model that leaves it out is a likely reason why no diagonal M̄ has a margin '
                'here: set <joint armature="..."> from the drive data')
    return result, info


def tuned_params(result: LoopTuneResult, controller: dict[str, Any]) -> dict[str, Any]:
    """The params file ``tdc tune`` prints: the given controller config (its reference,
    effort limit, slew limit and every other setting, which a tuned file that dropped them
    would silently put back to their defaults) with the tuned law, M̄, gains and iPID
    equivalents in place of its own."""
    return {**controller, **result.controller_params()}


def run(args: argparse.Namespace) -> int:
    from tdc_control.analysis.tde_model import describe_estimate
    result, info = tune_command(args)
    controller = info.pop('controller')
    if args.json:
        summary = result.summary()
        summary.update(info)
        if result.feasible:
            summary['params'] = tuned_params(result, controller)
        print_json(summary)
        return 0 if result.feasible else 1
    summary = result.summary()
    effort = describe_estimate(summary['tde_effort'], result.loop_delay)
    payloads = ', '.join('as configured' if p is None else f'{p:g}' for p in result.payloads)
    print(f'# tdc tune: {args.plant}, law {result.law}, L = {result.sample_period:g} s, '
          f'latency {result.latency * 1e3:g} ms, τ(k−1) = {effort}')
    for reason in result.estimate_reasons:
        print(f'# estimate             : {reason}')
    print(f'# region               : {info["region"]}; payloads {payloads}')
    print(f'# joints               : {", ".join(result.joint_names)}')
    print(f'# K_D, K_P             : {format_joint_values(result.k_d)}; '
          f'{format_joint_values(result.k_p)}')
    print(f'# min diag M(θ) [kg·m²]: {format_joint_values(result.diagonal_min)}')
    print(f'# max diag M(θ) [kg·m²]: {format_joint_values(result.diagonal_max)}')
    print(f'# coupling κ           : {result.coupling:.6g}')
    if not result.feasible:
        print(f'# NO diagonal M̄ keeps the linearised loop stable with margin {result.margin:g} '
              'on every pose and payload. Each of these alone would make one exist:',
              file=sys.stderr)
        for remedy in result.remedies:
            print(f'#   - {remedy}', file=sys.stderr)
        if 'note' in info:
            print(f'# note: {info["note"]}', file=sys.stderr)
        return 1
    low, high = result.scale_window
    print(f'# stable for M̄ × c     : {low:.4g} < c < {high:.4g} on every sample (margin '
          f'{result.margin:g} asked: {1 / (1 + result.margin):.3g} … {1 + result.margin:.3g})')
    print(f'# upper bound (c_high) : {format_joint_values(result.bound)} at θ = '
          f'[{format_joint_values(result.worst_configuration)}]')
    print(f'# lower bound (c_low)  : {format_joint_values(result.lower_bound)} at θ = '
          f'[{format_joint_values(result.lower_configuration)}]')
    print(f'# predicted tracking   : {result.cost:.4g} rad²·s per (N·m)² after a unit step '
          'torque disturbance (worst sample)')
    print('# iPID gains by Table 1: K = M̄·K_D/L², T_D = 1/K_D, T_I = K_D/K_P')
    if controller:
        print(f'# every other parameter : as in {args.controller}')
    print(dump_params_yaml(tuned_params(result, controller)), end='')
    return 0
