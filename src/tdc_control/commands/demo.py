"""``tdc demo``: the live system, plant and controller as separate ROS 2 processes.

Runs the paper's section-4 experiment in lockstep over DDS
(:func:`tdc_control.commands.live_run.run_live`:
the nodes started with ``--ros-args --params-file`` as ``ros2 run`` would, on a private
ROS_DOMAIN_ID unless one is set), records it with ``tdc bag record`` (``DEMO_TOPICS``), prints
its tracking summary next to the in-process ``tdc sim`` of the same configuration (and the
largest effort difference between them) and writes a PNG from the bag (reference and
position, error, effort; the in-process run overlaid).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tdc_control.commands.common import format_joint_values
from tdc_control.commands.demo_realtime import add_arguments as add_realtime_arguments
from tdc_control.commands.summaries import SUMMARIES
from tdc_control.commands.view import add_demo_arguments, view_beside
from tdc_control.params import ConfigError

if TYPE_CHECKING:
    from tdc_control.sim.simulate import SimResult


def plot_from_bag(bag: str | Path, offline: SimResult, path: str | Path) -> None:
    """The plot of ``tdc plot``: the recorded live run, the in-process run overlaid."""
    from tdc_control.commands.plot import Trace, load_trace
    from tdc_control.commands.plot import plot as plot_traces
    inprocess = Trace('in-process (tdc sim)', offline.joint_names, offline.time_s,
                      offline.reference, offline.position, offline.effort)
    plot_traces([load_trace(str(bag)), inprocess], str(path))


def default_bag(config: str) -> Path:
    stamp = time.strftime('%Y%m%d_%H%M%S', time.gmtime())
    return Path('out') / 'bags' / f'{Path(config).stem}_{stamp}'


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        'demo', help=SUMMARIES['demo'])
    parser.add_argument('--config', default='config/tdcim.yaml', metavar='CONFIG',
                        help='controller params file (default config/tdcim.yaml)')
    parser.add_argument('--plant', default=None, metavar='CONFIG',
                        help='plant params file (default: config/azimuth_stage.yaml for '
                        'filtered_tdc configs, else config/arm_1dof.yaml)')
    parser.add_argument('--duration', type=float, default=10.0, metavar='S',
                        help='simulated time in seconds (default 10)')
    parser.add_argument('--plot', default='out/tdc_demo.png', metavar='FILE.png',
                        help='where to write the plot (default out/tdc_demo.png)')
    parser.add_argument('--logs', default=None, metavar='DIR',
                        help='keep the node logs in DIR')
    parser.add_argument('--bag', default=None, metavar='DIR',
                        help='record the run to this new bag directory (default '
                        'out/bags/<config>_<UTC time>); the plot is drawn from it')
    add_demo_arguments(parser)
    add_realtime_arguments(parser)
    parser.set_defaults(func=run)


def default_plant(config: str) -> str:
    from tdc_control.sim.configs import load_configs
    controller, _ = load_configs(config, str(Path(config).with_name('arm_1dof.yaml')))
    name = 'azimuth_stage.yaml' if controller.get('law') == 'filtered_tdc' else 'arm_1dof.yaml'
    return str(Path(config).with_name(name))


def run(args: argparse.Namespace) -> int:
    from tdc_control.commands.demo_realtime import run_realtime
    from tdc_control.commands.live_run import compare, run_live
    from tdc_control.progress import Progress
    from tdc_control.sim.configs import check_duration, load_configs
    from tdc_control.sim.simulate import simulate
    plant_file = args.plant or default_plant(args.config)
    controller, plant = load_configs(args.config, plant_file)
    check_duration(controller, args.duration)
    print(f'tdc demo: {args.config} on {plant_file}, {args.duration:g} s in lockstep over '
          'DDS (tdc_plant_sim + tdc_controller) ...', flush=True)
    bag = Path(args.bag) if args.bag else default_bag(args.config)
    if bag.exists():
        raise ConfigError(f'--bag: {str(bag)!r} exists; a bag is never overwritten')
    bag.parent.mkdir(parents=True, exist_ok=True)
    ticks = round(args.duration / float(controller.get('sample_period', 0.001)))
    with view_beside(args.view, args.view_host, args.view_port) as env, \
            Progress(ticks, 'tdc demo', unit='tick') as progress:
        # the view is one more joint_states subscriber: wait for it as well as the recorder's
        live = run_live(args.config, plant_file, args.duration, env=env, log_dir=args.logs,
                        bag=bag, plant_overrides={'wait_for_subscribers': 4} if env else None,
                        prepare=progress.follow_collector())
    offline = simulate(controller, plant, args.duration)
    delta = compare(live.result, offline)
    a, b = live.result.summary(), offline.summary()
    rows = (('', 'live (DDS, lockstep)', 'in-process (tdc sim)'),
            ('ticks', str(len(live.result.time_s)), str(len(offline.time_s))),
            ('RMS error [rad]', format_joint_values(a['rms_error_rad']),
             format_joint_values(b['rms_error_rad'])),
            ('max |error| [rad]', format_joint_values(a['max_error_rad']),
             format_joint_values(b['max_error_rad'])),
            ('max |effort|', format_joint_values(a['max_abs_effort']),
             format_joint_values(b['max_abs_effort'])))
    print(f'law {a["law"]}, L = {a["sample_period"] * 1e3:g} ms, joints '
          f'{", ".join(a["joints"])}; wall time {live.wall_time_s:.1f} s '
          f'({len(live.result.time_s) / live.wall_time_s:.0f} periods/s incl. start-up)')
    for label, left, right in rows:
        print(f'  {label:<20} {left:>24} {right:>24}')
    print(f'  max |Δτ| live − in-process: {delta:.3g}')
    print(f'bag written to {bag}/ (tdc bag info {bag})')
    Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
    plot_from_bag(bag, offline, args.plot)
    print(f'plot (from the bag) written to {args.plot}')
    if args.realtime:
        run_realtime(args, plant_file, live, offline, bag)
    return 0
