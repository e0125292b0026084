"""Optional dependencies: a feature whose package is missing says so in one line (what is
missing, for what, how to get it); the rest runs without it."""

from __future__ import annotations

import logging
import sys

import pytest

from tdc_control import optional
from tdc_control.params import UserError


def test_require_returns_the_module_when_installed() -> None:
    assert optional.require(optional.OptionalDependency('math', 'x', 'y')) is sys.modules['math']


@pytest.mark.parametrize('dependency', optional.ALL, ids=lambda d: d.module)
def test_a_missing_dependency_is_one_user_error_line(monkeypatch, dependency) -> None:
    monkeypatch.setitem(sys.modules, dependency.module, None)      # `import x` fails
    with pytest.raises(UserError) as raised:
        optional.require(dependency)
    text = str(raised.value)
    assert '\n' not in text
    assert dependency.feature in text and dependency.module in text
    assert dependency.install in text


def test_the_1dof_arm_steps_in_python_without_numba(monkeypatch) -> None:
    from tdc_plant_sim import arm_1dof
    monkeypatch.setitem(sys.modules, 'numba', None)
    arm_1dof.compiled_substeps.cache_clear()
    # The module's logger itself is watched: libraries that configured logging earlier in
    # the process (dictConfig, propagation, logging.disable) must not hide the warning.
    records: list[logging.LogRecord] = []
    handler = logging.Handler(logging.WARNING)
    handler.emit = records.append  # type: ignore[method-assign]
    logger = logging.getLogger(arm_1dof.__name__)
    monkeypatch.setattr(logger, 'disabled', False)
    disabled_at = logging.root.manager.disable
    logging.disable(logging.NOTSET)
    logger.addHandler(handler)
    try:
        assert arm_1dof.compiled_substeps() is arm_1dof.substeps
        assert [r.getMessage() for r in records if 'numba' in r.getMessage()] == [
            f'{optional.message(optional.NUMBA)}; stepping in Python (slower)']
    finally:
        logger.removeHandler(handler)
        logging.disable(disabled_at)
        arm_1dof.compiled_substeps.cache_clear()


def test_the_live_view_without_foxglove_says_what_is_missing(monkeypatch) -> None:
    from tdc_control.commands import view
    monkeypatch.setitem(sys.modules, 'foxglove', None)
    with pytest.raises(UserError, match='tdc view.*foxglove-sdk'):
        view.serve('127.0.0.1', 0)
