"""What ``tdc`` does with an exception: the user's errors (the UserError family: a bad config,
a bad bag, a bad argument) are one line and exit 2; anything else is a bug and keeps its
traceback (a bare ValueError included)."""

from __future__ import annotations

import argparse
from pathlib import Path

import pytest

from tdc_control import cli
from tdc_control.bag.metadata import BagError
from tdc_control.commands import gains
from tdc_control.params import UserError


def test_a_bare_value_error_is_a_bug_and_keeps_its_traceback(
        monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(args: argparse.Namespace) -> int:
        raise ValueError('index arithmetic went wrong')
    monkeypatch.setattr(gains, 'run', broken)
    with pytest.raises(ValueError, match='index arithmetic'):
        cli.main(['gains', '--m-bar', '0.5', '--k-d', '20', '--k-p', '100'])


def test_a_bad_bag_is_one_line_and_exit_2(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    assert issubclass(BagError, UserError) and issubclass(BagError, ValueError)
    (tmp_path / 'bag').mkdir()
    assert cli.main(['bag', 'info', str(tmp_path / 'bag')]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith('tdc bag: error: ') and 'bag' in err[0]


@pytest.mark.parametrize('argv, field', [
    (['bag', 'play', 'x', '--rate', '0'], '--rate'),
    (['tune', '--plant', 'config/arm_2link.yaml', '--margin', '-1'], 'margin'),
    (['tune', '--plant', 'config/arm_2link.yaml', '--payload', '3:1'], '--payload'),
])
def test_bad_arguments_of_the_migrated_modules_are_one_line(
        argv: list[str], field: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and field in err[0], err


