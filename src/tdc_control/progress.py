"""Progress bars of the long commands (``tdc demo``, ``tune``, ``analyze --sweep``, ``sim``).

A bar (tqdm: done/total, rate, elapsed and the estimate of what is left) goes to stderr, and
only when stderr is a terminal and the command was not asked for ``--json``: piped or
machine-read output gets nothing extra. A bar appears only once the work has taken
``DELAY_S`` (environment ``TDC_PROGRESS_DELAY_S``, default 0.5 s), so short runs stay as
quiet as before.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable, Iterable, Iterator
from typing import IO, Any, TypeVar

DELAY_S = float(os.environ.get('TDC_PROGRESS_DELAY_S', '0.5'))
T = TypeVar('T')
R = TypeVar('R')


def wanted(quiet: bool = False, stream: IO[str] | None = None) -> bool:
    """Whether to draw: not ``quiet`` (``--json``), and ``stream`` (stderr) a terminal."""
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, 'isatty', None)
    return (not quiet and isatty is not None and bool(isatty())
            and os.environ.get('TERM') != 'dumb')


class Progress:
    """One bar of ``total`` steps, or nothing at all when not :func:`wanted`."""

    def __init__(self, total: float, description: str, unit: str = 'it', quiet: bool = False,
                 stream: IO[str] | None = None, delay_s: float | None = None) -> None:
        self.done = 0.0
        self._bar: Any = None
        if wanted(quiet, stream):
            from tqdm import tqdm
            whole = float(total).is_integer()
            self._bar = tqdm(total=int(total) if whole else total, desc=description, unit=unit,
                             delay=DELAY_S if delay_s is None else delay_s,
                             file=sys.stderr if stream is None else stream, leave=False)

    @property
    def shown(self) -> bool:
        return self._bar is not None

    def update_to(self, done: float) -> None:
        """``done`` steps of the total are finished."""
        if self._bar is not None and done > self.done:
            step = done - self.done      # whole steps as integers: "4/10", not "4.0/10"
            self._bar.update(int(step) if float(step).is_integer() else step)
        self.done = max(self.done, done)

    def counting(self, function: Callable[..., R]) -> Callable[..., R]:
        """``function``, advancing the bar by one step per call."""
        def counted(*args: Any, **kwargs: Any) -> R:
            result = function(*args, **kwargs)
            self.update_to(self.done + 1)
            return result
        return counted

    def follow_collector(self) -> Callable[[Any], None]:
        """A ``prepare`` for :func:`tdc_control.commands.demo.run_live`: advances the bar
        to the count of collected ticks, from a 10 Hz timer on the collector's node."""
        def prepare(collector: Any) -> None:
            collector.node.create_timer(0.1, lambda: self.update_to(len(collector.states)))
        return prepare

    def note(self, text: str) -> None:
        """A short status after the bar's counts (e.g. ``failed 2``)."""
        if self._bar is not None:
            self._bar.set_postfix_str(text, refresh=False)

    def close(self) -> None:
        """Ends the bar (its last line stays); a second call does nothing."""
        bar, self._bar = self._bar, None
        if bar is not None:
            bar.close()

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def track(items: Iterable[T], total: int, description: str, quiet: bool = False
          ) -> Iterator[T]:
    """``items``, with a bar of ``total`` steps advancing as each is taken."""
    with Progress(total, description, quiet=quiet) as progress:
        for done, item in enumerate(items, 1):
            yield item
            progress.update_to(done)
