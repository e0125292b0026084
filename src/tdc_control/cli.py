"""``tdc``: the package's command-line tool (``ros2 run tdc_control tdc …`` on a ROS install).

Each sub-command lives in ``tdc_control.commands.<name>`` and offers ``register(subparsers)``
(adds its parser, sets ``func``) so this module stays a thin dispatcher. Errors that the user
can fix (bad config, bad file, bad value) print one line and exit 2; no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

COMMANDS = ('sim', 'gains', 'bag', 'plot', 'rerun', 'analyze', 'tune', 'demo', 'view')


class UserError(Exception):
    """An error caused by the input; printed as one line, exit code 2."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='tdc', description='Time-delay control (TDC, TDCIM, iPID, ...): simulate, '
        'analyse, record and replay.')
    subparsers = parser.add_subparsers(dest='command', required=True, metavar='COMMAND')
    for name in COMMANDS:
        importlib.import_module(f'tdc_control.commands.{name}').register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args_in = list(sys.argv[1:] if argv is None else argv)
    # `ros2 run` appends --ros-args …; the offline tool takes none of them (but the recorder
    # node of `tdc bag record` does: namespace and remapping rules, as rosbag2's).
    if '--ros-args' in args_in and args_in[:2] != ['bag', 'record']:
        args_in = args_in[:args_in.index('--ros-args')]
    args = build_parser().parse_args(args_in)
    try:
        return int(args.func(args) or 0)
    except (UserError, ValueError, OSError) as exc:
        print(f'tdc {args.command}: error: {exc}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
