"""Where the runs run: in this process, on a local process pool, or on a Dask cluster.

Every engine takes the tasks and hands each finished run's row to ``on_row`` as it comes
(in completion order: the results table puts them in run order). On Ctrl-C
(KeyboardInterrupt) an engine cancels what has not started, stops what is running (those
runs are lost, the rest are in the table) and re-raises.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Protocol

from tdc_control.campaign.errors import ResultsError
from tdc_control.campaign.execute import Task, execute, execute_batch
from tdc_control.params import ConfigError

Row = dict[str, Any]
OnRow = Callable[[Task, Row], None]
# Seconds to wait for a Dask scheduler to answer.
CONNECT_TIMEOUT_S = 30.0
# Dask tasks per worker slot (thread): see batches.
BATCHES_PER_SLOT = 16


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


def batches(tasks: Sequence[Task], slots: int) -> list[list[Task]]:
    """``tasks`` in consecutive batches, about :data:`BATCHES_PER_SLOT` per worker slot
    (``slots``): few enough that the scheduler's round trip per task is a small part of a
    batch, enough that the slots finish together."""
    size = max(1, math.ceil(len(tasks) / (BATCHES_PER_SLOT * max(slots, 1))))
    return [list(tasks[start:start + size]) for start in range(0, len(tasks), size)]


class DaskCluster:
    """A Dask distributed scheduler at ``address`` (``tcp://HOST:PORT``) and its workers;
    the workers need the package installed (the params files travel with the spec).

    The spec goes to every worker once (``scatter``, broadcast) and each Dask task is a
    batch of runs (:func:`batches`): a task per run pays a scheduler round trip and the
    spec's pickle for every run, about a tenth of a 2 s arm_1dof run. A batch's rows reach
    the table when the batch ends; Ctrl-C loses the batches in flight."""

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
            slots = sum(client.nthreads().values())
            # keys of this call's own: a scheduler keeps a key's result while a client
            # holds it, and a resumed campaign's batch could start at the same run
            call = uuid.uuid4().hex[:8]
            submitted: dict[str, list[Task]] = {}
            by_spec: dict[int, list[Task]] = {}
            for task in tasks:
                by_spec.setdefault(id(task.spec), []).append(task)
            for group in by_spec.values():
                shared = client.scatter(group[0].spec, broadcast=True, hash=False)
                for batch in batches(group, slots):
                    key = f'tdc-runs-{call}-{batch[0].run.run_id}-{len(batch)}'
                    submitted[key] = batch
                    futures.append(client.submit(execute_batch, shared,
                                                 [task.run for task in batch], key=key,
                                                 pure=False))
            for future in as_completed(futures, loop=client.loop):
                for task, row in zip(submitted[future.key], future.result()):
                    on_row(task, row)
                future.release()         # the rows are in the table: free them on the cluster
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


__all__ = ['DaskCluster', 'Engine', 'InProcess', 'LocalPool', 'batches', 'default_workers',
           'make_engine']
