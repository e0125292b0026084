"""``tdc campaign``: many ``tdc sim`` runs over a grid and seeded random samples, on a local
process pool or a Dask cluster (:mod:`tdc_control.campaign`).

- ``tdc campaign SPEC.yaml --out DIR [--workers N | --scheduler tcp://HOST:PORT]``: run
  (or resume) the campaign into ``DIR/results.parquet``, then print the summary and write
  ``DIR/campaign.png``;
- ``tdc campaign --summary DIR``: the summary and the picture of a campaign's table;
- ``tdc campaign --rerun DIR RUN_ID --output BAG``: replay one run into a bag (``tdc plot``).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from tdc_control.commands.summaries import SUMMARIES
from tdc_control.params import ConfigError

PICTURE = 'campaign.png'


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        'campaign', help=SUMMARIES['campaign'])
    parser.add_argument('spec', nargs='?', metavar='SPEC.yaml',
                        help='campaign spec (e.g. config/campaign_arm_1dof.yaml)')
    parser.add_argument('--out', metavar='DIR', help='results directory (resumed when it '
                        'holds finished runs of the spec)')
    engine = parser.add_mutually_exclusive_group()
    engine.add_argument('--workers', type=int, metavar='N',
                        help='local worker processes (default: the cores; 1: in this process)')
    engine.add_argument('--scheduler', metavar='tcp://HOST:PORT',
                        help='run on the Dask distributed cluster of this scheduler')
    parser.add_argument('--summary', metavar='DIR', help="print a campaign's summary and "
                        f'write DIR/{PICTURE}')
    parser.add_argument('--rerun', nargs=2, metavar=('DIR', 'RUN_ID'),
                        help='replay one run of a campaign (into a bag with --output)')
    parser.add_argument('--output', metavar='BAG', help='with --rerun: the new bag directory')
    parser.add_argument('--quiet', action='store_true', help='no progress bar, no summary')
    parser.set_defaults(func=run)


def show_summary(directory: str | Path) -> list[str]:
    """Print the summary of ``directory``'s table and write its picture; the lines."""
    from tdc_control.campaign.plot import write_plot
    from tdc_control.campaign.results import read_results
    from tdc_control.campaign.runner import stored_spec
    from tdc_control.campaign.summary import outcomes, summary_lines
    directory = Path(directory)
    table = read_results(directory)
    try:
        spec = stored_spec(directory)
        grid, title = list(spec.grid), Path(spec.path).name
    except ConfigError:
        grid, title = [], ''
    lines = summary_lines(table, grid)
    for line in lines:
        print(line)
    runs = outcomes(table)
    if runs:
        picture = write_plot(runs, directory / PICTURE, title, grid)
        print(f'picture: {picture}')
    return lines


def rerun(directory: str, run_id: str, output: str | None) -> int:
    from tdc_control.campaign.execute import simulate_overrides
    from tdc_control.campaign.results import read_results
    from tdc_control.campaign.runner import stored_spec
    from tdc_control.commands.common import print_json
    from tdc_control.sim.summary import summarise
    spec = stored_spec(directory)
    table = read_results(directory)
    rows = [row for row in table.to_pylist() if row['run_id'].startswith(run_id)]
    if len(rows) != 1:
        raise ConfigError(f'--rerun {directory} {run_id}: '
                          + ('no such run' if not rows else f'{len(rows)} runs start so'))
    row = rows[0]
    result = simulate_overrides(spec, row['overrides'], row['latency'],
                                row['latency_seed'] or 0)
    if output:
        from tdc_control.sim.bag_output import write_sim_bag
        write_sim_bag(result, output)
        print(f'run {row["run_id"]} written to {output}', file=sys.stderr)
    print_json(summarise(result, spec.settle_s, spec.hf_cutoff_hz))
    return 0


def run(args: argparse.Namespace) -> int:
    if args.rerun:
        return rerun(args.rerun[0], args.rerun[1], args.output)
    if args.summary:
        show_summary(args.summary)
        return 0
    if not args.spec or not args.out:
        raise ConfigError('expected SPEC.yaml --out DIR, or --summary DIR, or --rerun DIR '
                          'RUN_ID')
    from tdc_control.campaign.engines import make_engine
    from tdc_control.campaign.runner import run_campaign
    from tdc_control.campaign.spec import load_spec
    spec = load_spec(args.spec)
    engine = make_engine(args.workers, args.scheduler)
    print(f'{spec.run_count} runs ({spec.grid_points} grid points x {spec.samples} samples) '
          f'on {engine.name}', file=sys.stderr)
    outcome = run_campaign(spec, args.out, engine, quiet=args.quiet)
    print(f'{outcome.done} runs done ({outcome.failed} failed), {outcome.skipped} already in '
          f'{args.out}, {outcome.wall_s:.1f} s', file=sys.stderr)
    if outcome.interrupted:
        print('interrupted: the table holds the finished runs; run the same command again '
              'to resume', file=sys.stderr)
        return 130
    if not args.quiet:
        show_summary(args.out)
    return 0
