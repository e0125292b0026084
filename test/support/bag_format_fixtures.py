"""Fixtures of the bag-format tests, a pytest plugin (``pytest_plugins`` in the modules)."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from support.bag_formats import FORMATS, Msg, build

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope='module')
def sim_bag(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """1 s of paper 000's section-4 loop (TDCIM, config/tdcim.yaml) from ``tdc sim``."""
    from support.live_load import TDC
    bag = tmp_path_factory.mktemp('sim') / 'tdcim'
    subprocess.run([TDC, 'sim', '--controller', str(REPO / 'config' / 'tdcim.yaml'),
                    '--plant', str(REPO / 'config' / 'arm_1dof.yaml'), '--duration', '1',
                    '--output', str(bag)], check=True, capture_output=True, timeout=120)
    return bag


@pytest.fixture(scope='module')
def formats(sim_bag: Path, tmp_path_factory: pytest.TempPathFactory
            ) -> dict[str, tuple[Path, list[Msg]]]:
    root = tmp_path_factory.mktemp('formats')
    return {name: build(name, root, sim_bag) for name in FORMATS}
