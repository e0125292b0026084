"""A campaign killed half-way (SIGKILL, or Ctrl-C) leaves a readable table; the same command
again resumes it: no finished run computed again, no row twice."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from support.campaign import REPO, write_spec

from tdc_control.campaign import load_spec
from tdc_control.campaign.engines import InProcess
from tdc_control.campaign.results import RESULTS, finished_ids, read_results
from tdc_control.campaign.runner import run_campaign

TDC = str(Path(sys.executable).parent / 'tdc')
RUNS = 24
WAIT_S = 180.0


def start_campaign(spec: Path, out: Path) -> subprocess.Popen[bytes]:
    env = {**os.environ, 'PYTHONPATH': str(REPO / 'src')}
    return subprocess.Popen([TDC, 'campaign', str(spec), '--out', str(out), '--workers', '2',
                             '--quiet'], env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE, start_new_session=True)


def wait_for_half(process: subprocess.Popen[bytes], out: Path) -> None:
    deadline = time.monotonic() + WAIT_S
    while len(finished_ids(out)) < RUNS // 2:
        assert process.poll() is None, process.stderr.read() if process.stderr else ''
        assert time.monotonic() < deadline, 'half the runs did not finish in time'
        time.sleep(0.05)


def resume_and_check(spec_path: Path, out: Path) -> None:
    before = finished_ids(out)
    assert 0 < len(before) < RUNS
    recomputed: list[str] = []
    outcome = run_campaign(load_spec(spec_path), out, InProcess(), quiet=True,
                           on_row=lambda run, row: recomputed.append(run.run_id))
    assert outcome.skipped == len(before)
    assert not set(recomputed) & before, 'finished runs computed again'
    assert len(recomputed) == RUNS - len(before)
    table = pq.read_table(out / RESULTS)
    ids = table.column('run_id').to_pylist()
    assert len(ids) == RUNS and len(set(ids)) == RUNS


@pytest.fixture
def spec_path(tmp_path: Path) -> Path:
    # 24 runs of 1 s: long enough to stop half-way, short enough for a test
    return write_spec(tmp_path / 'spec.yaml', duration=1.0,
                      random={'samples': RUNS // 4, 'seed': 3, 'mass': {'uniform': [0.8, 1.5]}})


def test_killed_campaign_keeps_a_readable_table_and_resumes_without_recomputing(
        tmp_path: Path, spec_path: Path) -> None:
    out = tmp_path / 'out'
    process = start_campaign(spec_path, out)
    try:
        wait_for_half(process, out)
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=30)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=30)
    table = read_results(out)           # the parts and the folded table, all readable
    assert table.num_rows == len(set(table.column('run_id').to_pylist()))
    if (out / RESULTS).exists():
        pq.read_table(out / RESULTS)
    resume_and_check(spec_path, out)


def test_ctrl_c_stops_cleanly_with_the_table_valid_and_resumes(
        tmp_path: Path, spec_path: Path) -> None:
    out = tmp_path / 'out'
    process = start_campaign(spec_path, out)
    try:
        wait_for_half(process, out)
        os.killpg(process.pid, signal.SIGINT)      # Ctrl-C: the whole process group
        assert process.wait(timeout=60) == 130
        assert process.stderr is not None
        assert b'interrupted' in process.stderr.read()
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait(timeout=30)
    # folded on the way out: the table holds every finished run, no parts left over
    assert not list((out / 'results.parts').glob('part-*'))
    assert pq.read_table(out / RESULTS).num_rows == len(finished_ids(out))
    resume_and_check(spec_path, out)
