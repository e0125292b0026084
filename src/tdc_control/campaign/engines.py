"""Where the runs run: in this process, on a local process pool, or on a Dask cluster.

Every engine takes the tasks and hands each finished run's row to ``on_row`` as it comes
(in completion order: the results table puts them in run order). On Ctrl-C
(KeyboardInterrupt) an engine cancels what has not started, stops what is running (those
runs are lost, the rest are in the table) and re-raises.
"""

from __future__ import annotations

import multiprocessing
import os
import signal
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from tdc_control.campaign.errors import ResultsError
from tdc_control.campaign.execute import Task, execute
from tdc_control.params import ConfigError

Row = dict[str, Any]
OnRow = Callable[[Task, Row], None]
# Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT_S = 30.0


class Engine(Protocol):
    name: str

    def run(self, tasks: Sequence[Task], on_row: OnRow) -> None: ...


def default_workers() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:                      # not Linux
        return os.cpu_count() or 1


class InProcess:
    """One worker: the runs one after the other in this process (no pickling, no IPC)."""

    name = 'in-process'

    def run(self, tasks: Sequence[Task], on_row: OnRow) -> None:
        for task in tasks:
            on_row(task, execute(task))


def _ignore_sigint() -> None:
    # Ctrl-C reaches the whole process group: the parent alone decides what stops.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class LocalPool:
    """``workers`` processes of this machine (concurrent.futures, forked from this one)."""

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ConfigError(f'--workers: {workers} must be >= 1')
        self.workers = workers
        self.name = f'local pool of {workers}'

    def run(self, tasks: Sequence[Task], on_row: OnRow) -> None:
        method = 'fork' if 'fork' in multiprocessing.get_all_start_methods() else 'spawn'
        pool = ProcessPoolExecutor(self.workers, mp_context=multiprocessing.get_context(method),
                                   initializer=_ignore_sigint)
        futures: dict[Future[Row], Task] = {}
        try:
            futures = {pool.submit(execute, task): task for task in tasks}
            pending = set(futures)
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    on_row(futures[future], future.result())
        except BrokenProcessPool:
            raise ResultsError('a worker process died (killed, or crashed in a run): the '
                               'finished runs are in the table; run again to resume') from None
        except BaseException:
            for future in futures:
                future.cancel()
            # the runs in flight are lost: stop their processes rather than wait for them
            for process in list(getattr(pool, '_processes', {}).values()):
                process.terminate()
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        pool.shutdown(wait=True)


class DaskCluster:
    """A Dask distributed scheduler at ``address`` (``tcp://HOST:PORT``) and its workers;
    the workers need the package installed (the params files travel with the tasks)."""

    def __init__(self, address: str) -> None:
        self.address = address
        self.name = f'Dask scheduler {address}'

    def run(self, tasks: Sequence[Task], on_row: OnRow) -> None:
        from distributed import Client, as_completed
        try:
            client = Client(self.address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except OSError as exc:
            raise ConfigError(f'--scheduler {self.address}: cannot connect ({exc})') from None
        futures = []
        try:
            keys = [f'tdc-run-{task.run.run_id}' for task in tasks]
            futures = client.map(execute, list(tasks), key=keys, pure=False)
            by_key = {future.key: task for future, task in zip(futures, tasks)}
            for future in as_completed(futures, loop=client.loop):
                on_row(by_key[future.key], future.result())
                future.release()         # the row is in the table: free it on the cluster
        except BaseException:
            client.cancel(futures, force=True)
            raise
        finally:
            client.close()


def make_engine(workers: int | None, scheduler: str | None) -> Engine:
    """``--scheduler``: Dask; else ``--workers`` (default: the cores), 1 in this process."""
    if scheduler is not None:
        return DaskCluster(scheduler)
    count = default_workers() if workers is None else workers
    return InProcess() if count == 1 else LocalPool(count)


__all__ = ['DaskCluster', 'Engine', 'InProcess', 'LocalPool', 'default_workers',
           'make_engine']
