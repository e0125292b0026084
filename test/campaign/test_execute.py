"""A campaign's row is the ``tdc sim --json`` of its run; a run that raises is a row with
its error, not a dead campaign."""

from __future__ import annotations

import json
import shlex
from pathlib import Path

import pytest
from support.campaign import same_value, write_spec

from tdc_control import cli
from tdc_control.campaign import expand, load_spec
from tdc_control.campaign.engines import InProcess
from tdc_control.campaign.execute import METRIC_LISTS
from tdc_control.campaign.results import read_results
from tdc_control.campaign.runner import run_campaign


def test_each_row_equals_tdc_sim_json_of_its_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = load_spec(write_spec(tmp_path / 'spec.yaml'))
    outcome = run_campaign(spec, tmp_path / 'out', InProcess(), quiet=True)
    assert outcome.done == 8 and outcome.failed == 0
    rows = read_results(tmp_path / 'out').to_pylist()
    capsys.readouterr()
    # one run without latency and one with a random latency (seeded by the run's seed)
    for row in (rows[0], rows[-1]):
        argv = shlex.split(row['command'])
        assert argv[:2] == ['tdc', 'sim'] and '--json' in argv
        assert cli.main(argv[1:]) == 0
        summary = json.loads(capsys.readouterr().out)
        for name in ('law', 'sample_period', 'duration', 'joints', 'diverged',
                     'rms_error_rad', 'max_error_rad', 'max_abs_effort', 'warnings'):
            assert same_value(row[name], summary[name]), name
        for name in (*METRIC_LISTS, 'chatter'):
            assert same_value(row[name], summary['metrics'][name]), name
        assert row['error'] is None
    assert rows[-1]['latency'] == 'uniform:0.0001:0.0005'
    assert rows[0]['rms_error_rad'] != rows[-1]['rms_error_rad']


def test_a_run_that_raises_is_a_row_with_its_error(tmp_path: Path) -> None:
    # a negative K_D drawn at random: the spec's names are right, the run's own check
    # refuses the value
    spec = load_spec(write_spec(tmp_path / 'spec.yaml', grid={'m_bar': [[0.5]]}, random={
        'samples': 6, 'seed': 2, 'k_d': {'choice': [[20.0], [-5.0]]}}))
    drawn = [run.params['k_d'][0] for run in expand(spec)]
    assert set(drawn) == {20.0, -5.0}
    outcome = run_campaign(spec, tmp_path / 'out', InProcess(), quiet=True)
    assert (outcome.done, outcome.failed) == (6, drawn.count(-5.0))
    for row in read_results(tmp_path / 'out').to_pylist():
        if json.loads(row['p.k_d']) == [-5.0]:
            assert 'k_d' in row['error'] and row['rms_error_rad'] is None
        else:
            assert row['error'] is None and row['rms_error_rad']


def test_rerun_replays_a_row_into_a_bag(tmp_path: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    spec = load_spec(write_spec(tmp_path / 'spec.yaml', random={'samples': 1}))
    run_campaign(spec, tmp_path / 'out', InProcess(), quiet=True)
    row = read_results(tmp_path / 'out').to_pylist()[-1]
    capsys.readouterr()
    bag = tmp_path / 'run.bag'
    assert cli.main(['campaign', '--rerun', str(tmp_path / 'out'), row['run_id'][:8],
                     '--output', str(bag)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary['rms_error_rad'] == row['rms_error_rad']
    assert (bag / 'metadata.yaml').is_file() and list(bag.glob('*.mcap'))
