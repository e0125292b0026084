"""``tdc rerun BAG --params-file CONFIG [-o DIR]``: what a law would have commanded on a recording.

The recorded joint states (θ, stamps and the applied effort; ``/joint_states`` or the topic
``--joint-states`` names or the one JointState topic, see
:func:`~tdc_control.bag.series.select_loop_topics`) are fed, in order, through
the law CONFIG builds, exactly as the controller node feeds them: the law is reset from the
first sample (θ, applied effort), the reference generator runs on stamp − first stamp, and
every step gets the recorded applied effort τ(k−1). The efforts it computes are set beside the
recorded commands (matched by stamp; ``--commands``); with the recording's own config a
lockstep bag is reproduced to round-off. Where nothing matched, the difference is null in
``--json`` (never NaN: the output is valid JSON).
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path
from typing import Any

from tdc_control.commands.common import add_topic_arguments, print_json
from tdc_control.commands.summaries import SUMMARIES
from tdc_control.params import ConfigError


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        'rerun', help=SUMMARIES['rerun'])
    parser.add_argument('bag', metavar='BAG', help='bag directory')
    parser.add_argument('--params-file', required=True, metavar='CONFIG',
                        help='controller params file (e.g. config/ipid.yaml)')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        dest='overrides', help='override a controller parameter')
    parser.add_argument('-o', '--output', metavar='DIR',
                        help='write DIR/rerun.csv: time, recorded and re-run effort per joint')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    add_topic_arguments(parser)
    parser.set_defaults(func=run)


def rerun_bag(bag: str, params: dict[str, Any], joint_states: str | None = None,
              commands: str | None = None) -> dict[str, Any]:
    """Re-run the law of ``params`` on ``bag``; arrays and the max difference per joint
    (None for a joint without a single recorded command matched)."""
    import numpy as np

    from tdc_control.bag.metadata import BagError
    from tdc_control.bag.reader import BagReader
    from tdc_control.bag.series import command_series, joint_series, select_loop_topics
    from tdc_control.laws import build_law
    from tdc_control.metrics.run import run_metrics
    from tdc_control.reference.generators import Reference, tick_time_s

    reader = BagReader(bag)
    topics = select_loop_topics(reader, joint_states, commands)
    states = joint_series(reader, topics.joint_states, params.get('joints'))
    if states.position is None:
        raise BagError(f'{bag}: {topics.joint_states} carries no positions')
    joints = states.joints
    n = len(joints)
    law = build_law(params, n)
    reference = Reference.from_params(params, n)
    # The generator's time of each tick exactly as the controller node computes it.
    ref_pos, ref_vel, ref_acc = reference.sample_many(
        tick_time_s(states.stamp_ns - states.stamp_ns[0], law.sample_period))
    use_effort = bool(params.get('use_measured_effort', True)) and states.effort is not None
    applied = states.effort if use_effort else None
    law.reset(states.position[0],
              applied[0] if applied is not None else np.zeros(n))
    efforts = np.empty((len(states.stamp_ns), n))
    for k in range(len(states.stamp_ns)):
        try:
            efforts[k] = law.step(ref_pos[k], states.position[k],
                                  None if ref_vel is None else ref_vel[k],
                                  None if ref_acc is None else ref_acc[k],
                                  None if applied is None else applied[k])
        except ValueError as exc:     # the recording, not the code: a non-finite sample
            raise BagError(f'{bag}: {topics.joint_states} sample {k} (t = '
                           f'{states.time_s[k]:.9g} s): {exc}') from None
    recorded = np.full_like(efforts, np.nan)
    sent = command_series(reader, topics, states)
    if sent is not None:
        # The last command sent for a stamp is the one that was applied.
        by_stamp = {int(s): e for s, e in zip(*sent)}
        for k, stamp in enumerate(states.stamp_ns):
            if int(stamp) in by_stamp:
                recorded[k] = by_stamp[int(stamp)]
    matched = ~np.isnan(recorded).any(axis=1)
    diff = np.abs(efforts - recorded)[matched]
    metrics = run_metrics(states.time_s, ref_pos - states.position, efforts, joints,
                          law.effort_limit)
    return {
        'bag': bag, 'law': law.name, 'joints': list(joints), 'samples': int(len(efforts)),
        'joint_states_topic': topics.joint_states, 'commands_topic': topics.commands,
        'matched': int(matched.sum()),
        'max_abs_difference': ([float(d) for d in diff.max(axis=0)] if diff.size
                               else [None] * n),
        'metrics': metrics.as_dict(), 'warnings': metrics.warnings(),
        'time_s': states.time_s, 'rerun_effort': efforts, 'recorded_effort': recorded,
    }


def _write_csv(directory: str, result: dict[str, Any]) -> Path:
    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    path = out / 'rerun.csv'
    if path.exists():
        raise ConfigError(f'--output: {path} exists; not overwritten')
    with open(path, 'x', newline='') as handle:
        writer = csv.writer(handle)
        header = ['time_s']
        for joint in result['joints']:
            header += [f'recorded_effort_{joint}', f'rerun_effort_{joint}']
        writer.writerow(header)
        for k, t in enumerate(result['time_s']):
            row = [repr(float(t))]
            for j in range(len(result['joints'])):
                row += [repr(float(result['recorded_effort'][k, j])),
                        repr(float(result['rerun_effort'][k, j]))]
            writer.writerow(row)
    return path


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from tdc_control.sim.configs import load_controller
    params = load_controller(args.params_file, args.overrides)
    result = rerun_bag(args.bag, params, args.joint_states, args.commands)
    path = _write_csv(args.output, result) if args.output else None
    summary = {k: v for k, v in result.items() if not isinstance(v, np.ndarray)}
    if path is not None:
        summary['csv'] = str(path)
    if args.json:
        print_json(summary)
        return 0
    diffs = ', '.join(f'{j}: {"n/a" if d is None else format(d, ".3g")}'
                      for j, d in zip(summary['joints'], summary['max_abs_difference']))
    print(f'rerun of {args.bag} with law {summary["law"]}: {summary["samples"]} samples of '
          f'{summary["joint_states_topic"]}, {summary["matched"]} matched to recorded '
          f'{summary["commands_topic"] or "commands (none in the bag)"}')
    print(f'  max |τ_rerun − τ_recorded|: {diffs}')
    for line in summary['warnings']:           # the re-run's CHATTER / SATURATED joints
        print(f'  {line}')
    if path is not None:
        print(f'  wrote {path}')
    return 0
