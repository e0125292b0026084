"""``tdc plot BAG [BAG …] -o FILE.png``: reference and position, tracking error and effort per
joint from bags, overlaid (paper 000's Fig. 7 from a TDCIM and an iPID bag).

Each bag's ``/tdc_controller/controller_state`` gives θ_d, θ, e and τ on the controller's own
ticks; a bag without it falls back to ``/joint_states`` (θ) and ``/effort_commands`` (τ).
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        'plot', help='plot reference/position, tracking error and effort from one or more bags')
    parser.add_argument('bags', nargs='+', metavar='BAG', help='bag directories')
    parser.add_argument('-o', '--output', required=True, metavar='FILE.png',
                        help='image to write (png, pdf or svg by extension)')
    parser.add_argument('--degrees', action='store_true', help='angles in degrees')
    parser.set_defaults(func=run)


@dataclass
class Trace:
    label: str
    joints: tuple[str, ...]
    time_s: np.ndarray
    reference: np.ndarray | None
    position: np.ndarray
    effort: np.ndarray
    marks: dict[str, str] = field(default_factory=dict)   # joint → CHATTER/SATURATED words


def load_trace(bag: str) -> Trace:
    from tdc_control.bag.reader import BagReader
    from tdc_control.bag.series import (
        CONTROLLER_STATE,
        EFFORT_COMMANDS,
        JOINT_STATES,
        controller_state_series,
        joint_series,
    )
    reader = BagReader(bag)
    label = Path(bag).resolve().name
    if CONTROLLER_STATE in reader.topics and reader.topics[CONTROLLER_STATE].message_count:
        joints, fields = controller_state_series(reader)
        stamp = fields['stamp'][:, 0]
        return Trace(label, joints, stamp - stamp[0], fields['reference'], fields['position'],
                     fields['effort'])
    states = joint_series(reader, JOINT_STATES)
    commands = joint_series(reader, EFFORT_COMMANDS, states.joints)
    if states.position is None or commands.effort is None:
        raise ValueError(f'{bag}: neither {CONTROLLER_STATE} nor positions in {JOINT_STATES} '
                         f'and efforts in {EFFORT_COMMANDS}')
    effort = np.full_like(states.position, np.nan)
    index = {int(s): k for k, s in enumerate(states.stamp_ns)}
    for s, e in zip(commands.stamp_ns, commands.effort):
        if int(s) in index:
            effort[index[int(s)]] = e
    return Trace(label, states.joints, states.time_s, None, states.position, effort)


def plot(traces: list[Trace], output: str, degrees: bool = False) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    joints = list(dict.fromkeys(j for t in traces for j in t.joints))
    scale, unit = (180.0 / np.pi, 'deg') if degrees else (1.0, 'rad')
    fig, axes = plt.subplots(3, len(joints), figsize=(6.0 * len(joints), 8.0), sharex=True,
                             squeeze=False)
    for c, joint in enumerate(joints):
        top, middle, bottom = axes[0][c], axes[1][c], axes[2][c]
        reference_drawn = False
        for trace in traces:
            if joint not in trace.joints:
                continue
            j = trace.joints.index(joint)
            if trace.reference is not None and not reference_drawn:
                top.plot(trace.time_s, trace.reference[:, j] * scale, 'k--', lw=1.0,
                         label='reference θ_d')
                reference_drawn = True
            top.plot(trace.time_s, trace.position[:, j] * scale, lw=1.0,
                     label=f'θ ({trace.label})')
            if trace.reference is not None:
                middle.plot(trace.time_s, (trace.reference[:, j] - trace.position[:, j]) * scale,
                            lw=1.0, label=trace.label)
            bottom.plot(trace.time_s, trace.effort[:, j], lw=1.0, label=trace.label)
        top.set_title('\n'.join([joint] + [f'{t.label}: {t.marks[joint]}' for t in traces
                                            if joint in t.marks]), fontsize='small')
        top.set_ylabel(f'θ_d, θ [{unit}]')
        middle.set_ylabel(f'e = θ_d − θ [{unit}]')
        bottom.set_ylabel('τ [N·m]')
        bottom.set_xlabel('t [s]')
        for ax in (top, middle, bottom):
            ax.grid(True, alpha=0.3)
            if ax.lines:
                ax.legend(fontsize='small')
    fig.tight_layout()
    fig.savefig(output, dpi=110)
    plt.close(fig)


def run(args: argparse.Namespace) -> int:
    suffix = Path(args.output).suffix.lower()
    if suffix not in ('.png', '.pdf', '.svg'):
        raise ValueError(f'--output: {args.output!r} must end in .png, .pdf or .svg')
    traces = [load_trace(bag) for bag in args.bags]
    from tdc_control.commands.bag_stats import bag_marks
    for trace, bag in zip(traces, args.bags):
        trace.marks = bag_marks(bag)
        for joint, words in trace.marks.items():
            print(f'{bag}: {joint}: {words}')
    plot(traces, args.output, args.degrees)
    print(f'wrote {args.output}')
    return 0
