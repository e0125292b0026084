"""What the benchmark scripts share: best-of-N wall times of callables."""

from __future__ import annotations

import time
from collections.abc import Callable


def best_of(fn: Callable[[], None], repeats: int) -> float:
    """The shortest of ``repeats`` runs of ``fn`` in seconds (the least disturbed one)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def best_of_each(fns: list[Callable[[], object]], repeats: int) -> list[float]:
    """The shortest of ``repeats`` runs of each of ``fns``, run in alternation (one of each
    per round), so that a busy spell of a shared host disturbs all of them alike."""
    best = [float('inf')] * len(fns)
    for _ in range(repeats):
        for index, fn in enumerate(fns):
            start = time.perf_counter()
            fn()
            best[index] = min(best[index], time.perf_counter() - start)
    return best
