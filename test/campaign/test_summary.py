"""The summary of a campaign's table (worst runs first, counts per grid point) and its
picture."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from support.campaign import write_spec

from tdc_control import cli
from tdc_control.campaign import load_spec
from tdc_control.campaign.engines import InProcess
from tdc_control.campaign.results import read_results
from tdc_control.campaign.runner import run_campaign
from tdc_control.campaign.summary import outcomes


def test_summary_lists_worst_runs_first_and_counts_per_grid_point(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = load_spec(write_spec(tmp_path / 'spec.yaml'))
    run_campaign(spec, tmp_path / 'out', InProcess(), quiet=True)
    runs = outcomes(read_results(tmp_path / 'out'))
    capsys.readouterr()
    assert cli.main(['campaign', '--summary', str(tmp_path / 'out')]) == 0
    lines = capsys.readouterr().out.splitlines()
    chatter = sum(r.chatter for r in runs)
    assert lines[0].startswith(f'8 runs: 0 failed, 0 diverged, {chatter} chatter')
    listed = [line.split()[0] for line in lines if re.match(r'  [0-9a-f]{16} ', line)]
    worst_first = sorted(runs, key=lambda r: -r.worst_rms_rad)
    assert listed == [r.run_id for r in worst_first]
    start = lines.index(next(line for line in lines if line.startswith('per grid point')))
    points = lines[start + 1:start + 5]
    # in grid order (the spec file's keys: latency, then m_bar), the first varying slowest
    assert [line.split(': ')[0] for line in points] == [
        '  latency=0 m_bar=[0.3]', '  latency=0 m_bar=[0.7]',
        '  latency=uniform:0.0001:0.0005 m_bar=[0.3]',
        '  latency=uniform:0.0001:0.0005 m_bar=[0.7]']
    assert all(line.split(': ')[1].startswith('2, 0, 0, ') for line in points)
    picture = tmp_path / 'out' / 'campaign.png'
    assert picture.is_file() and picture.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
