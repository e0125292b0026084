"""The engines give the same table: in this process, a local pool of 2, and a real Dask
cluster (a ``dask scheduler`` and two ``dask worker`` processes on localhost)."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from support.campaign import REPO, free_port, rows_without_timing, write_spec
from support.process_group import stop_group

from tdc_control.campaign import load_spec
from tdc_control.campaign.engines import (
    BATCHES_PER_SLOT,
    DaskCluster,
    InProcess,
    LocalPool,
    batches,
)
from tdc_control.campaign.results import read_results
from tdc_control.campaign.runner import run_campaign

DASK = str(Path(sys.executable).parent / 'dask')
START_TIMEOUT_S = 120.0


@pytest.fixture
def dask_cluster(tmp_path: Path) -> Iterator[str]:
    """A scheduler and two single-threaded workers, separate processes; the address."""
    from distributed import Client
    port = free_port()
    address = f'tcp://127.0.0.1:{port}'
    env = {**os.environ, 'PYTHONPATH': str(REPO / 'src')}
    logs = [open(tmp_path / f'dask-{name}.log', 'wb') for name in ('s', 'w1', 'w2')]
    processes: list[subprocess.Popen[bytes]] = []
    try:
        processes.append(subprocess.Popen(
            [DASK, 'scheduler', '--host', '127.0.0.1', '--port', str(port), '--no-dashboard'],
            env=env, stdout=logs[0], stderr=subprocess.STDOUT, start_new_session=True))
        for log in logs[1:]:
            processes.append(subprocess.Popen(
                [DASK, 'worker', address, '--nthreads', '1', '--no-nanny', '--no-dashboard',
                 '--host', '127.0.0.1', '--local-directory', str(tmp_path / 'dask')],
                env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True))
        with Client(address, timeout=START_TIMEOUT_S, set_as_default=False) as client:
            client.wait_for_workers(2, timeout=START_TIMEOUT_S)
            assert len(client.scheduler_info()['workers']) == 2
        yield address
    finally:
        for process in reversed(processes):
            stop_group(process)
        for log in logs:
            log.close()


def test_dask_cluster_gives_the_local_pools_table_row_for_row(
        tmp_path: Path, dask_cluster: str) -> None:
    # 40 runs on 2 worker threads: Dask tasks of 2 runs (engines.batches)
    spec = load_spec(write_spec(tmp_path / 'spec.yaml',
                                random={'samples': 10, 'seed': 7,
                                        'mass': {'uniform': [0.8, 1.5]}}))
    local = run_campaign(spec, tmp_path / 'local', LocalPool(2), quiet=True)
    remote = run_campaign(spec, tmp_path / 'dask', DaskCluster(dask_cluster), quiet=True)
    assert (local.done, remote.done, local.failed, remote.failed) == (40, 40, 0, 0)
    local_rows = rows_without_timing(read_results(tmp_path / 'local'))
    dask_rows = rows_without_timing(read_results(tmp_path / 'dask'))
    assert len(local_rows) == 40
    for ours, theirs in zip(local_rows, dask_rows, strict=True):
        assert ours == theirs


def test_in_process_gives_the_local_pools_table(tmp_path: Path) -> None:
    spec = load_spec(write_spec(tmp_path / 'spec.yaml', random={'samples': 1}))
    run_campaign(spec, tmp_path / 'one', InProcess(), quiet=True)
    run_campaign(spec, tmp_path / 'pool', LocalPool(2), quiet=True)
    assert (rows_without_timing(read_results(tmp_path / 'one'))
            == rows_without_timing(read_results(tmp_path / 'pool')))


@pytest.mark.parametrize('count, slots', [(1, 2), (7, 2), (8, 2), (200, 2), (200, 16), (3, 0)])
def test_batches_take_every_run_once_in_order_a_few_per_slot(count: int, slots: int) -> None:
    tasks = list(range(count))
    split = batches(tasks, slots)  # type: ignore[arg-type]
    assert [task for batch in split for task in batch] == tasks
    assert len(split) <= BATCHES_PER_SLOT * max(slots, 1)
    assert len({len(batch) for batch in split[:-1]}) <= 1           # one size, the last
    assert 0 < len(split[-1]) <= len(split[0])                       # the rest
