"""``tdc plot BAG [BAG …] -o FILE.png``: reference and position, tracking error and effort per
joint from bags, overlaid (paper 000's Fig. 7 from a TDCIM and an iPID bag).

Each bag's ``/tdc_controller/controller_state`` gives θ_d, θ, e and τ on the controller's own
ticks; a bag without it (or with ``--joint-states``/``--commands`` given) falls back to the
joint states (θ) and the commands (τ; else the efforts the joint states report), picked by
type when not named (:func:`~tdc_control.bag.series.select_loop_topics`).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tdc_control.commands.common import add_topic_arguments
from tdc_control.commands.summaries import SUMMARIES
from tdc_control.params import ConfigError

if TYPE_CHECKING:
    import numpy as np


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        'plot', help=SUMMARIES['plot'])
    parser.add_argument('bags', nargs='+', metavar='BAG', help='bag directories')
    parser.add_argument('-o', '--output', required=True, metavar='FILE.png',
                        help='image to write (png, pdf or svg by extension)')
    parser.add_argument('--degrees', action='store_true', help='angles in degrees')
    add_topic_arguments(parser)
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


def load_trace(bag: str, joint_states: str | None = None, commands: str | None = None
               ) -> Trace:
    import numpy as np

    from tdc_control.bag.metadata import BagError
    from tdc_control.bag.reader import BagReader
    from tdc_control.bag.series import controller_state_series, loop_series, state_topic
    reader = BagReader(bag)
    label = Path(bag).resolve().name
    if state_topic(reader) is not None and joint_states is None and commands is None:
        joints, fields = controller_state_series(reader)
        stamp = fields['stamp'][:, 0]
        return Trace(label, joints, stamp - stamp[0], fields['reference'], fields['position'],
                     fields['effort'])
    topics, states, sent = loop_series(reader, joint_states, commands)
    if states.position is None:
        raise BagError(f'{bag}: {topics.joint_states} carries no positions')
    if sent is None:
        if states.effort is None:
            raise BagError(f'{bag}: no command topic and {topics.joint_states} reports no '
                           'efforts; name the commands with --commands')
        return Trace(label, states.joints, states.time_s, None, states.position, states.effort)
    effort = np.full_like(states.position, np.nan)
    index = {int(s): k for k, s in enumerate(states.stamp_ns)}
    for s, e in zip(*sent):
        if int(s) in index:
            effort[index[int(s)]] = e
    return Trace(label, states.joints, states.time_s, None, states.position, effort)


def plot(traces: list[Trace], output: str, degrees: bool = False) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    joints = list(dict.fromkeys(j for t in traces for j in t.joints))
    scale, unit = (180.0 / math.pi, 'deg') if degrees else (1.0, 'rad')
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
        raise ConfigError(f'--output: {args.output!r} must end in .png, .pdf or .svg')
    traces = [load_trace(bag, args.joint_states, args.commands) for bag in args.bags]
    from tdc_control.commands.bag_stats import bag_marks
    for trace, bag in zip(traces, args.bags):
        trace.marks = bag_marks(bag, args.joint_states, args.commands)
        for joint, words in trace.marks.items():
            print(f'{bag}: {joint}: {words}')
    plot(traces, args.output, args.degrees)
    print(f'wrote {args.output}')
    return 0
