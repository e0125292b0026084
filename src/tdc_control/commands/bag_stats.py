"""``tdc bag stats BAG``: the run metrics of a recorded run (:mod:`tdc_control.metrics.run`).

From the joint states (stamps, θ) and the commands (τ, matched by stamp; the last command
sent for a stamp is the one applied), any bag of a loop has what the effort metrics need. The
topics are ``--joint-states`` / ``--commands``, else picked by type
(:func:`tdc_control.bag.series.select_loop_topics`). Where the bag also holds
``/tdc_controller/controller_state`` (a ``tdc demo`` or ``tdc sim --output`` bag), the
tracking error and the ticks the law clamped come from it; without it the error metrics are
NaN and saturation needs ``--effort-limit``. Where the plant recorded when each command
took effect (``/tdc_plant_sim/applied_commands``), the sample → applied latency too.
"""

from __future__ import annotations

import argparse
from typing import TYPE_CHECKING, Any

from tdc_control.commands.common import (
    add_metrics_arguments,
    add_topic_arguments,
    format_joint_values,
    print_json,
)
from tdc_control.metrics.windows import DEFAULT_CUTOFF_HZ, DEFAULT_SETTLE_S

if TYPE_CHECKING:
    import numpy as np

    from tdc_control.metrics.run import RunMetrics


def register(subparsers: Any) -> None:
    """``stats`` under ``tdc bag``."""
    parser = subparsers.add_parser('stats', help='saturation, high-frequency effort, chatter '
                                   'and error/effort maxima per joint of a recorded run')
    parser.add_argument('bag', metavar='DIR')
    parser.add_argument('--effort-limit', type=float, nargs='+', metavar='LIMIT',
                        help='|τ| limit per joint (one value: every joint), for saturation '
                        'when the bag has no controller_state')
    add_topic_arguments(parser)
    add_metrics_arguments(parser)
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.set_defaults(func=run)


def by_stamp(stamps: np.ndarray, source_stamps: np.ndarray, values: np.ndarray) -> np.ndarray:
    """``values`` (rows at ``source_stamps``) at ``stamps``; the last row of a repeated stamp
    wins, NaN where a stamp has none."""
    import numpy as np
    index = {int(s): k for k, s in enumerate(source_stamps)}
    out = np.full((len(stamps), values.shape[1]), np.nan)
    for k, stamp in enumerate(stamps):
        row = index.get(int(stamp))
        if row is not None:
            out[k] = values[row]
    return out


def bag_metrics(bag: str, settle_s: float = DEFAULT_SETTLE_S,
                cutoff_hz: float = DEFAULT_CUTOFF_HZ, effort_limit: Any = None,
                joint_states: str | None = None, commands: str | None = None) -> RunMetrics:
    """The metrics of the run recorded in ``bag`` (module docstring)."""
    import numpy as np

    from tdc_control.bag.metadata import BagError
    from tdc_control.bag.reader import BagReader
    from tdc_control.bag.series import controller_state_series, loop_series, state_topic
    from tdc_control.metrics.run import run_metrics
    reader = BagReader(bag)
    topics, states, sent = loop_series(reader, joint_states, commands)
    if sent is None:
        raise BagError(f'{bag}: no positions in {topics.joint_states} or no command topic '
                       f'(--commands)')
    effort = by_stamp(states.stamp_ns, *sent)
    error = np.full_like(effort, np.nan)
    saturated = None
    if state_topic(reader) is not None:
        joints, fields = controller_state_series(reader)
        if tuple(joints) == states.joints and 'error' in fields:
            stamps = np.rint(fields['stamp'][:, 0] * 1e9).astype(np.int64)
            error = by_stamp(states.stamp_ns, stamps, fields['error'])
            if 'effort_unsaturated' in fields:   # the law's layout (control_msgs' has none)
                clamped = (fields['effort'] != fields['effort_unsaturated']).astype(float)
                saturated = by_stamp(states.stamp_ns, stamps, clamped) == 1.0
    answered = ~np.isnan(effort).any(axis=1)
    if not answered.any():
        raise BagError(f'{bag}: no {topics.commands} message answers a {topics.joint_states} '
                       'stamp')
    return run_metrics(states.time_s[answered], error[answered], effort[answered],
                       states.joints, effort_limit,
                       None if saturated is None else saturated[answered], settle_s,
                       cutoff_hz)


def bag_marks(bag: str, joint_states: str | None = None, commands: str | None = None
              ) -> dict[str, str]:
    """Joint → CHATTER/SATURATED words for ``tdc plot`` (empty for a bag without the
    topics the metrics need)."""
    from tdc_control.bag.metadata import BagError
    try:
        return bag_metrics(bag, joint_states=joint_states, commands=commands).joint_warnings()
    except BagError:
        return {}


def run(args: argparse.Namespace) -> int:
    from tdc_control.latency.from_bag import recorded_latency_summary
    metrics = bag_metrics(args.bag, args.settle, args.hf_cutoff, args.effort_limit,
                          args.joint_states, args.commands)
    latency = recorded_latency_summary(args.bag)
    if args.json:
        print_json({'bag': args.bag, **metrics.as_dict(), 'warnings': metrics.warnings(),
                    'latency': latency})
        return 0
    print(f'{args.bag}: joints {", ".join(metrics.joints)}')
    print(f'  {"max error [rad]":<25}: {format_joint_values(metrics.max_error_rad)}')
    print(f'  {"max |effort|":<25}: {format_joint_values(metrics.max_abs_effort)}')
    from tdc_control.commands.sim import print_metrics
    print_metrics(metrics)
    if latency is not None:
        print(f'  {"sample → applied [ms]":<25}: mean {latency["mean_s"] * 1e3:.3f}, p50 '
              f'{latency["p50_s"] * 1e3:.3f}, p99 {latency["p99_s"] * 1e3:.3f}, max '
              f'{latency["max_s"] * 1e3:.3f} (the plant\'s records of '
              f'{latency["commands"]:.0f} commands)')
        print(f'  {"after the next sample":<25}: {latency["late_fraction"]:.1%}; outages '
              f'(10 periods or more, not in the mean): {latency["outages"]:.0f}')
    return 0
