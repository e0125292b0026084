"""``tdc``: the package's command-line tool (``ros2 run tdc_control tdc …`` on a ROS install).

Each sub-command lives in ``tdc_control.commands.<name>`` and offers ``register(subparsers)``
(adds its parser, sets ``func``) so this module stays a thin dispatcher. Registering is
cheap: a commands module imports at its top only what its parser needs, from the standard
library and the package's light modules, none of which imports numpy
(:mod:`tdc_control.commands.common` with the shared argument groups,
:mod:`tdc_control.params`, :mod:`tdc_control.analysis.choices`,
:mod:`tdc_control.metrics.windows`); what the command runs (numpy, the laws, the plant models,
the analysis, scipy, matplotlib, rclpy, MuJoCo, numba) is imported inside the function that
runs it, or lives in a sibling module that function imports (``analyze_figures``), with
``if TYPE_CHECKING:`` imports for the annotations. So ``tdc --help`` and ``tdc <cmd> --help``
answer at once (``test/commands/test_cli_imports.py`` checks every command). Errors that the
user can fix (bad config, bad file, bad value) print one line and exit 2; no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, NoReturn

from tdc_control.commands.summaries import SUMMARIES

if TYPE_CHECKING:
    from tdc_control.params import ConfigError, UserError

COMMANDS = ('sim', 'campaign', 'gains', 'bag', 'plot', 'rerun', 'analyze', 'tune', 'demo',
            'view')


class _OneLineParser(argparse.ArgumentParser):
    """argparse, but a usage error is one line (``tdc sim: error: …``), exit 2: the usage
    text is what ``--help`` is for."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f'{self.prog}: error: {" ".join(message.split())}\n')


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser of ``tdc``. Given the command line ``argv``, only the command it names
    is registered in full (its module imported); the others are listed with their summary
    (:mod:`tdc_control.commands.summaries`), enough for ``tdc --help`` and for argparse's
    choice check. Without ``argv``: every command in full."""
    parser = _OneLineParser(
        prog='tdc', description='Time-delay control (TDC, TDCIM, iPID, ...): simulate, '
        'analyse, record and replay.')
    subparsers = parser.add_subparsers(dest='command', required=True, metavar='COMMAND',
                                       parser_class=_OneLineParser)
    named = None if argv is None else next((a for a in argv if not a.startswith('-')), '')
    for name in COMMANDS:
        if named is None or name == named:
            importlib.import_module(f'tdc_control.commands.{name}').register(subparsers)
        else:
            subparsers.add_parser(name, help=SUMMARIES[name])
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args_in = list(sys.argv[1:] if argv is None else argv)
    # `ros2 run` appends --ros-args …; the offline tool takes none of them (but the recorder
    # node of `tdc bag record` and the view's node do: namespace and remapping rules).
    if '--ros-args' in args_in and args_in[:2] != ['bag', 'record'] and args_in[:1] != [
            'view']:
        args_in = args_in[:args_in.index('--ros-args')]
    args = build_parser(args_in).parse_args(args_in)
    from tdc_control.params import UserError
    try:
        return int(args.func(args) or 0)
    except (UserError, OSError) as exc:
        print(f'tdc {args.command}: error: {one_line(exc)}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


def one_line(exc: BaseException) -> str:
    """An exception's message on one line (an OSError with its path)."""
    if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        text = f'{exc.filename}: {exc.strerror}'
    else:
        text = str(exc) or type(exc).__name__
    return ' '.join(text.split())


def __getattr__(name: str) -> object:
    # the error classes stay importable from here without loading params (and yaml) up front
    if name in ('ConfigError', 'UserError'):
        from tdc_control import params
        return getattr(params, name)
    raise AttributeError(f'module {__name__!r} has no attribute {name!r}')


__all__ = ['ConfigError', 'UserError', 'build_parser', 'main']


if __name__ == '__main__':
    sys.exit(main())
