"""One params file for both nodes (a launch setup's ``/**`` file): the offline tools read it
for the controller and for the plant as the nodes do — the other node's names under the
wildcard skipped, a name of no node warned about, a typo in a node's own section refused."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
import yaml

from tdc_control import cli
from tdc_control.params import ConfigError

CONFIG = Path(__file__).resolve().parents[2] / 'config'


def shared(tmp_path: Path, wildcard_extra: dict[str, Any] | None = None,
           sections: dict[str, dict[str, Any]] | None = None) -> Path:
    """config/tdcim.yaml and config/arm_1dof.yaml in one file under ``/**``, plus
    ``wildcard_extra`` there and ``sections`` (node → parameters) beside it."""
    merged: dict[str, Any] = {}
    for name in ('tdcim.yaml', 'arm_1dof.yaml'):
        merged.update(yaml.safe_load((CONFIG / name).read_text())['/**']['ros__parameters'])
    merged.update(wildcard_extra or {})
    document: dict[str, Any] = {'/**': {'ros__parameters': merged}}
    for node, params in (sections or {}).items():
        document[node] = {'ros__parameters': params}
    path = tmp_path / 'both.yaml'
    path.write_text(yaml.safe_dump(document))
    return path


def sim(path: Path, capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = cli.main(['sim', '--controller', str(path), '--plant', str(path),
                     '--duration', '0.05', '--json'])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_one_file_for_both_nodes_runs_without_a_word(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = sim(shared(tmp_path), capsys)
    assert code == 0, err
    assert '"law": "tdcim"' in out
    assert err == ''


@pytest.mark.parametrize('command', [['analyze'], ['tune']])
def test_the_other_offline_tools_take_the_file_for_both_too(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], command: list[str]) -> None:
    path = shared(tmp_path)
    code = cli.main([*command, '--controller', str(path), '--plant', str(path), '--json'])
    err = capsys.readouterr().err
    assert code == 0, err
    assert 'unknown' not in err and 'warning' not in err, err


def test_a_name_of_no_node_under_the_wildcard_is_a_warning_with_its_did_you_mean(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = sim(shared(tmp_path, {'k_dd': [3.0]}), capsys)
    assert code == 0, err
    lines = [line for line in err.splitlines() if 'k_dd' in line]
    # once for each node that reads the file
    assert len(lines) == 2 and all("did you mean 'k_d'" in line for line in lines), err
    assert all(line.startswith('warning: ') for line in lines)


def test_a_typo_in_the_node_s_own_section_is_an_error_with_its_did_you_mean(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = shared(tmp_path, sections={'tdc_controller': {'m_barr': [0.4]}})
    code, _, err = sim(path, capsys)
    assert code == 2
    assert "'m_barr' (did you mean 'm_bar'?)" in err and len(err.splitlines()) == 1


def test_the_other_node_s_name_in_this_node_s_own_section_is_an_error(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = shared(tmp_path, sections={'/tdc_plant_sim': {'k_p': [50.0]}})
    code, _, err = sim(path, capsys)
    assert code == 2 and "unknown parameter 'k_p'" in err, err


@pytest.mark.parametrize(('key', 'name', 'matches'), [
    ('/**', '/tdc_controller', True), ('/**', '/robot/tdc_controller', True),
    ('tdc_controller', '/tdc_controller', True), ('/tdc_controller', '/robot/tdc_controller',
                                                  False),
    ('/robot/*', '/robot/tdc_controller', True), ('/*', '/robot/tdc_controller', False),
    ('/**/tdc_controller', '/a/b/tdc_controller', True),
    ('/**/tdc_controller', '/tdc_plant_sim', False)])
def test_sections_match_node_names_as_rcl_does(key: str, name: str, matches: bool) -> None:
    from tdc_control.param_sections import section_matches
    assert section_matches(key, name) is matches


def test_an_unknown_name_given_by_no_file_is_an_error() -> None:
    from tdc_control.param_sections import NameOrigins, sort_unknown
    origins = NameOrigins(own=frozenset(), wildcard=frozenset({'gravity'}))
    with pytest.raises(ConfigError, match="'m_barr'"):
        sort_unknown(['m_barr', 'gravity'], {'m_bar'}, {'gravity'}, origins, '-p')
    assert sort_unknown(['gravity'], {'m_bar'}, {'gravity'}, origins, '-p') == (
        {'gravity'}, [])
