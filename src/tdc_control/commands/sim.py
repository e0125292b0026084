"""``tdc sim``: run a configured law on a configured plant in-process and summarise."""

from __future__ import annotations

import argparse
import sys
from typing import TYPE_CHECKING, Any

from tdc_control.commands.common import (
    add_config_arguments,
    add_latency_arguments,
    add_metrics_arguments,
    format_joint_values,
    print_json,
)
from tdc_control.commands.summaries import SUMMARIES

if TYPE_CHECKING:
    from tdc_control.metrics.run import RunMetrics


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        'sim', help=SUMMARIES['sim'])
    add_config_arguments(parser, 'config/tdcim.yaml', 'config/arm_1dof.yaml')
    parser.add_argument('--duration', type=float, default=10.0, metavar='S',
                        help='simulated time in seconds (default 10)')
    parser.add_argument('--event', action='append', default=[], metavar='T:NAME=VALUE',
                        dest='events', help='change a run-time parameter at simulated time T '
                        '(s), as ros2 param set does live: a plant payload (e.g. '
                        '1.5:payload=3.0) or a controller gain (e.g. 2:k_d=[30.0]); repeatable')
    add_metrics_arguments(parser)
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.add_argument('--output', metavar='DIR', help='also write the run as a bag '
                        '(the topics, types and stamps of a live lockstep run) to new DIR')
    add_latency_arguments(parser)
    parser.set_defaults(func=run)


def print_metrics(metrics: RunMetrics) -> None:
    """The metrics lines of a text summary: maxima after settling, then CHATTER/SATURATED
    per joint in words (nothing when the run is clean)."""
    import numpy as np
    if np.isnan(metrics.max_error_after_settle_rad).all():
        # nothing after the settling window: say so rather than print NaN
        print(f'  after {metrics.settle_s:g} s: n/a (the run ends before; --settle shortens '
              'the window)')
    else:
        print(f'  after {metrics.settle_s:g} s: max error [rad]: '
              f'{format_joint_values(metrics.max_error_after_settle_rad)}; max |effort|: '
              f'{format_joint_values(metrics.max_abs_effort_after_settle)}')
    print(f'  {"saturated fraction":<25}: {format_joint_values(metrics.saturated_fraction)}')
    print(f'  {f"effort RMS > {metrics.cutoff_hz:g} Hz":<25}: '
          f'{format_joint_values(metrics.effort_hf_rms)}')
    for line in metrics.warnings():
        print(f'  {line}')


def run(args: argparse.Namespace) -> int:
    from tdc_control.latency.model import latency_from_arguments
    from tdc_control.progress import Progress
    from tdc_control.sim.configs import load_configs
    from tdc_control.sim.simulate import Event, simulate
    from tdc_control.sim.summary import summarise
    controller, plant = load_configs(args.controller, args.plant, args.overrides)
    events = [Event.parse(text) for text in args.events]
    latency = latency_from_arguments(args)
    with Progress(args.duration, 'tdc sim', unit='s', quiet=args.json) as progress:
        result = simulate(controller, plant, args.duration, events, latency,
                          progress=progress.update_to)
    for note in result.meta.get('plant_notes', []):
        print(f'plant: {note}', file=sys.stderr)
    for note in result.meta.get('start_notes', []):
        print(f'start: {note}', file=sys.stderr)
    if args.output:
        from tdc_control.sim.bag_output import write_sim_bag
        write_sim_bag(result, args.output)
    summary = summarise(result, args.settle, args.hf_cutoff)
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
    for event in summary['events']:
        print(f'  event at {event["time_s"]:g} s: {event["name"]} = {event["value"]!r}')
    print_metrics(result.metrics(args.settle, args.hf_cutoff))
    return 0
