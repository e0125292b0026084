"""ParamSpec: one rule per parameter, for Python's and numpy's numbers alike."""

from __future__ import annotations

import numpy as np
import pytest

from tdc_control.params import ConfigError, ParamSpec, positive_int


@pytest.mark.parametrize('value', [0.5, 2, np.float64(0.5), np.float32(0.5), np.int64(2),
                                   np.uint8(2)])
def test_python_and_numpy_numbers_are_doubles_to_a_spec(value) -> None:
    assert ParamSpec('x', 1.0, 'double', 'x.').check(value) == float(value)


@pytest.mark.parametrize('value', [True, np.bool_(True), '0.5', 1 + 0j, None])
def test_bools_strings_and_complex_numbers_are_not_doubles(value) -> None:
    with pytest.raises(ConfigError, match='is not a number'):
        ParamSpec('x', 1.0, 'double', 'x.').check(value)


def test_an_integer_spec_takes_python_and_numpy_integers_only() -> None:
    spec = ParamSpec('n', 1, 'integer', 'n.')
    assert spec.check(np.int64(3)) == 3 and spec.check(3) == 3
    for value in (np.float64(3.0), 3.0, True):
        with pytest.raises(ConfigError, match='is not (an integer|a number)'):
            spec.check(value)
    assert positive_int('n', np.int32(4)) == 4
    for value in (True, 4.0, 0):
        with pytest.raises(ConfigError, match='must be an integer >= 1'):
            positive_int('n', value)
