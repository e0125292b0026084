"""What the benchmark scripts share: the best-of-N wall time of a callable."""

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
