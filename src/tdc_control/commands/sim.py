"""``tdc sim``: run a configured law on a configured plant in-process and summarise."""

from __future__ import annotations

import argparse
from typing import Any

from tdc_control.commands.common import (
    add_config_arguments,
    format_joint_values,
    load_configs,
    print_json,
)
from tdc_control.progress import Progress
from tdc_control.sim import SimResult, simulate
from tdc_control.step_metrics import step_metrics


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        'sim', help='run a law on a plant in-process (deterministic) and print the tracking '
        'summary')
    add_config_arguments(parser, 'config/tdcim.yaml', 'config/arm_1dof.yaml')
    parser.add_argument('--duration', type=float, default=10.0, metavar='S',
                        help='simulated time in seconds (default 10)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--output', metavar='DIR', help='also write the run as a bag '
                        '(the topics, types and stamps of a live lockstep run) to new DIR')
    parser.set_defaults(func=run)


def summarise(result: SimResult) -> dict[str, Any]:
    """The run's summary; for a step reference also overshoot (%), 2 % settling time (s) and
    steady-state error (rad) per joint (:mod:`tdc_control.step_metrics`)."""
    summary = result.summary()
    metrics = step_metrics(result.time_s, result.reference, result.position)
    if metrics is not None:
        summary['step_time_s'] = metrics.step_time_s
        summary['overshoot_pct'] = metrics.overshoot_pct
        summary['settling_time_s'] = metrics.settling_time_s
        summary['steady_state_error_rad'] = metrics.steady_state_error_rad
    return summary


def run(args: argparse.Namespace) -> int:
    controller, plant = load_configs(args.controller, args.plant, args.overrides)
    with Progress(args.duration, 'tdc sim', unit='s', quiet=args.json) as progress:
        result = simulate(controller, plant, args.duration, progress.update_to)
    if args.output:
        from tdc_control.sim_bag import write_sim_bag
        write_sim_bag(result, args.output)
    summary = summarise(result)
    if args.json:
        print_json(summary)
        return 0
    print(f'law {summary["law"]}, L = {summary["sample_period"] * 1e3:g} ms, '
          f'{summary["duration"]:g} s, joints {", ".join(summary["joints"])}')
    print(f'  RMS tracking error  [rad]: {format_joint_values(summary["rms_error_rad"])}')
    print(f'  max tracking error  [rad]: {format_joint_values(summary["max_error_rad"])}')
    print(f'  max |effort|             : {format_joint_values(summary["max_abs_effort"])}')
    if 'overshoot_pct' in summary:
        print(f'  step at {summary["step_time_s"]:g} s: overshoot [%]: '
              f'{format_joint_values(summary["overshoot_pct"])}; 2 % settling time [s]: '
              f'{format_joint_values(summary["settling_time_s"])}; steady-state error '
              f'[rad]: {format_joint_values(summary["steady_state_error_rad"])}')
    return 0
