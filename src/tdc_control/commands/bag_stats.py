"""``tdc bag stats BAG``: the run metrics of a recorded run (:mod:`tdc_control.run_metrics`).

From ``/joint_states`` (stamps, θ) and ``/effort_commands`` (τ, matched by stamp; the last
command sent for a stamp is the one applied), any bag of a loop has what the effort metrics
need. Where the bag also holds ``/tdc_controller/controller_state`` (a ``tdc demo`` or
``tdc sim --output`` bag), the tracking error and the ticks the law clamped come from it;
without it the error metrics are NaN and saturation needs ``--effort-limit``.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from tdc_control.commands.common import format_joint_values, print_json
from tdc_control.run_metrics import DEFAULT_CUTOFF_HZ, DEFAULT_SETTLE_S, RunMetrics, run_metrics


def register(subparsers: Any) -> None:
    """``stats`` under ``tdc bag``."""
    from tdc_control.commands.sim import add_metrics_arguments
    parser = subparsers.add_parser('stats', help='saturation, high-frequency effort, chatter '
                                   'and error/effort maxima per joint of a recorded run')
    parser.add_argument('bag', metavar='DIR')
    parser.add_argument('--effort-limit', type=float, nargs='+', metavar='LIMIT',
                        help='|τ| limit per joint (one value: every joint), for saturation '
                        'when the bag has no controller_state')
    add_metrics_arguments(parser)
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.set_defaults(func=run)


def by_stamp(stamps: np.ndarray, source_stamps: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` (rows at ``source_stamps``) at ``stamps``; the last row of a repeated stamp
    wins, NaN where a stamp has none."""
    index = {int(s): k for k, s in enumerate(source_stamps)}
    out = np.full((len(stamps), values.shape[1]), np.nan)
    for k, stamp in enumerate(stamps):
        row = index.get(int(stamp))
        if row is not None:
            out[k] = values[row]
    return out


def bag_metrics(bag: str, settle_s: float = DEFAULT_SETTLE_S,
                cutoff_hz: float = DEFAULT_CUTOFF_HZ, effort_limit: Any = None) -> RunMetrics:
    """The metrics of the run recorded in ``bag`` (module docstring)."""
    from tdc_control.bag.metadata import BagError
    from tdc_control.bag.reader import BagReader
    from tdc_control.bag.series import (
        CONTROLLER_STATE,
        EFFORT_COMMANDS,
        JOINT_STATES,
        controller_state_series,
        joint_series,
    )
    reader = BagReader(bag)
    states = joint_series(reader, JOINT_STATES)
    commands = joint_series(reader, EFFORT_COMMANDS, states.joints, unique_stamps=False)
    if states.position is None or commands.effort is None:
        raise BagError(f'{bag}: no positions in {JOINT_STATES} or no efforts in '
                       f'{EFFORT_COMMANDS}')
    effort = by_stamp(states.stamp_ns, commands.stamp_ns, commands.effort)
    error = np.full_like(effort, np.nan)
    saturated = None
    if CONTROLLER_STATE in reader.topics and reader.topics[CONTROLLER_STATE].message_count:
        joints, fields = controller_state_series(reader)
        if tuple(joints) == states.joints:
            stamps = np.rint(fields['stamp'][:, 0] * 1e9).astype(np.int64)
            error = by_stamp(states.stamp_ns, stamps, fields['error'])
            clamped = (fields['effort'] != fields['effort_unsaturated']).astype(float)
            saturated = by_stamp(states.stamp_ns, stamps, clamped) == 1.0
    answered = ~np.isnan(effort).any(axis=1)
    if not answered.any():
        raise BagError(f'{bag}: no {EFFORT_COMMANDS} message answers a {JOINT_STATES} stamp')
    return run_metrics(states.time_s[answered], error[answered], effort[answered],
                       states.joints, effort_limit,
                       None if saturated is None else saturated[answered], settle_s,
                       cutoff_hz)


def bag_marks(bag: str) -> dict[str, str]:
    """Joint → CHATTER/SATURATED words for ``tdc plot`` (empty for a bag without the
    topics the metrics need)."""
    from tdc_control.bag.metadata import BagError
    try:
        return bag_metrics(bag).joint_warnings()
    except BagError:
        return {}


def run(args: argparse.Namespace) -> int:
    metrics = bag_metrics(args.bag, args.settle, args.hf_cutoff, args.effort_limit)
    if args.json:
        print_json({'bag': args.bag, **metrics.as_dict(), 'warnings': metrics.warnings()})
        return 0
    print(f'{args.bag}: joints {", ".join(metrics.joints)}')
    print(f'  {"max error [rad]":<25}: {format_joint_values(metrics.max_error_rad)}')
    print(f'  {"max |effort|":<25}: {format_joint_values(metrics.max_abs_effort)}')
    from tdc_control.commands.sim import print_metrics
    print_metrics(metrics)
    return 0
