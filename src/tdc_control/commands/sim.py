"""``tdc sim``: run a configured law on a configured plant in-process and summarise."""

from __future__ import annotations

import argparse
from typing import Any

from tdc_control.commands.common import format_joint_values, load_configs, print_json
from tdc_control.sim import SimResult, simulate


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        'sim', help='run a law on a plant in-process (deterministic) and print the tracking '
        'summary')
    parser.add_argument('--controller', required=True, metavar='CONFIG',
                        help='controller params file (e.g. config/tdcim.yaml)')
    parser.add_argument('--plant', required=True, metavar='CONFIG',
                        help='plant params file (e.g. config/arm_1dof.yaml)')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        dest='overrides', help='override a parameter of either file '
                        '(YAML value), e.g. --set law=ipid --set k_d=[35.0]')
    parser.add_argument('--duration', type=float, default=10.0, metavar='S',
                        help='simulated time in seconds (default 10)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.set_defaults(func=run)


def summarise(result: SimResult) -> dict[str, Any]:
    return result.summary()


def run(args: argparse.Namespace) -> int:
    controller, plant = load_configs(args.controller, args.plant, args.overrides)
    result = simulate(controller, plant, args.duration)
    summary = summarise(result)
    if args.json:
        print_json(summary)
        return 0
    print(f'law {summary["law"]}, L = {summary["sample_period"] * 1e3:g} ms, '
          f'{summary["duration"]:g} s, joints {", ".join(summary["joints"])}')
    print(f'  RMS tracking error  [rad]: {format_joint_values(summary["rms_error_rad"])}')
    print(f'  max tracking error  [rad]: {format_joint_values(summary["max_error_rad"])}')
    print(f'  max |effort|             : {format_joint_values(summary["max_abs_effort"])}')
    return 0
