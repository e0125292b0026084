"""The campaign spec: every bad case is one error naming the key and the value, raised
before any run starts; a good spec gives the same runs every time."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from support.campaign import write_spec

from tdc_control import cli
from tdc_control.campaign import SpecError, expand, load_spec


def refused(tmp_path: Path, **changes: Any) -> SpecError:
    with pytest.raises(SpecError) as caught:
        load_spec(write_spec(tmp_path / 'spec.yaml', **changes))
    return caught.value


def test_unknown_top_level_key_is_named_with_a_suggestion(tmp_path: Path) -> None:
    error = refused(tmp_path, gird={'m_bar': [[0.3]]})
    assert error.key == 'gird'
    assert 'unknown key' in str(error) and "'grid'" in str(error)


def test_unknown_parameter_in_the_grid_names_key_and_value(tmp_path: Path) -> None:
    error = refused(tmp_path, grid={'m_barr': [[0.3]]})
    assert error.key == 'grid.m_barr'
    assert "'m_barr'" in str(error) and "did you mean 'm_bar'" in str(error)


def test_unknown_parameter_in_random_names_key_and_value(tmp_path: Path) -> None:
    error = refused(tmp_path, random={'samples': 2, 'payload': {'uniform': [0.0, 2.0]}})
    # arm_1dof has a tip mass, no payload parameter
    assert error.key == 'random.payload' and "'payload'" in str(error)


def test_unknown_parameter_in_set_is_refused(tmp_path: Path) -> None:
    error = refused(tmp_path, set={'k_q': [1.0]})
    assert error.key == 'set.k_q'


@pytest.mark.parametrize(('distribution', 'key'), [
    ({'uniform': [2.0, 0.5]}, 'random.mass.uniform'),
    ({'uniform': [1.0, 1.0]}, 'random.mass.uniform'),
    ({'loguniform': [0.0, 2.0]}, 'random.mass.loguniform'),
    ({'normal': [1.0, -0.1]}, 'random.mass.normal'),
    ({'uniform': [0.5]}, 'random.mass.uniform'),
    ({'uniform': [[0.5, 1.0], [1.0]]}, 'random.mass.uniform'),
    ({'choice': []}, 'random.mass.choice'),
])
def test_distribution_with_bad_bounds_names_key_and_value(
        tmp_path: Path, distribution: dict[str, Any], key: str) -> None:
    error = refused(tmp_path, random={'samples': 2, 'mass': distribution})
    assert error.key == key
    kind, args = next(iter(distribution.items()))
    assert repr(args) in str(error)


def test_unknown_distribution_is_refused(tmp_path: Path) -> None:
    error = refused(tmp_path, random={'mass': {'gaussian': [1.0, 0.1]}})
    assert error.key == 'random.mass' and "'gaussian'" in str(error)


def test_empty_grid_is_refused(tmp_path: Path) -> None:
    error = refused(tmp_path, grid={})
    assert error.key == 'grid' and 'empty grid' in str(error)


def test_grid_parameter_without_values_is_refused(tmp_path: Path) -> None:
    error = refused(tmp_path, grid={'m_bar': [[0.3]], 'latency': []})
    assert error.key == 'grid.latency' and 'empty grid' in str(error)


def test_bad_latency_in_the_grid_is_refused_before_running(tmp_path: Path) -> None:
    error = refused(tmp_path, grid={'latency': ['uniform:0.1']})
    assert error.key == 'grid.latency' and 'uniform:0.1' in str(error)


def test_bad_spec_on_the_command_line_is_one_line_and_runs_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    spec = write_spec(tmp_path / 'spec.yaml', random={'mass': {'uniform': [2.0, 1.0]}})
    out = tmp_path / 'out'
    assert cli.main(['campaign', str(spec), '--out', str(out)]) == 2
    error = capsys.readouterr().err.strip().splitlines()
    assert len(error) == 1 and 'random.mass.uniform' in error[0] and '[2.0, 1.0]' in error[0]
    assert not out.exists()


def test_same_spec_gives_the_same_runs_and_seeds(tmp_path: Path) -> None:
    first = expand(load_spec(write_spec(tmp_path / 'a.yaml')))
    again = expand(load_spec(write_spec(tmp_path / 'b.yaml')))
    assert first == again
    assert len(first) == 8 and len({run.run_id for run in first}) == 8
    masses = [run.params['mass'] for run in first]
    assert len(set(masses)) == 8 and all(0.8 <= m <= 1.5 for m in masses)


def test_a_grid_value_added_leaves_the_other_runs_as_they_were(tmp_path: Path) -> None:
    before = expand(load_spec(write_spec(tmp_path / 'a.yaml')))
    grown = expand(load_spec(write_spec(
        tmp_path / 'b.yaml', grid={'m_bar': [[0.3], [0.5], [0.7]],
                                   'latency': [0.0, 'uniform:0.0001:0.0005']})))
    ids = {run.run_id: run.params for run in grown}
    assert all(ids.get(run.run_id) == run.params for run in before)
    assert len(grown) == 12


def test_grid_value_the_law_refuses_is_named_before_any_run(tmp_path: Path) -> None:
    from tdc_control.campaign.engines import InProcess
    from tdc_control.campaign.runner import run_campaign
    spec = load_spec(write_spec(tmp_path / 'spec.yaml', grid={'m_bar': [[0.3], 0.5]}))
    with pytest.raises(SpecError) as caught:
        run_campaign(spec, tmp_path / 'out', InProcess(), quiet=True)
    assert caught.value.key == 'grid' and 'm_bar=0.5' in str(caught.value)
    assert not (tmp_path / 'out').exists()
