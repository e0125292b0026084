"""Per-joint inputs of a law: checked, broadcast, in the representation of the path."""

from __future__ import annotations

import numpy as np
import pytest

from tdc_control.laws.vectors import PathVectors, reject_non_finite


@pytest.mark.parametrize('scalar', [True, False])
def test_input_is_a_copy_in_the_paths_representation(scalar: bool) -> None:
    vectors = PathVectors(3, scalar)
    given = np.array([0.1, -0.2, 0.3])
    value = vectors.input('position', given)
    assert isinstance(value, list if scalar else np.ndarray)
    assert np.array_equal(np.asarray(value), given)
    given[0] = 9.0                                    # the law's copy does not follow
    assert np.asarray(value)[0] == 0.1


def test_one_number_broadcasts_to_every_joint() -> None:
    assert PathVectors(3, True).input('reference', 0.5) == [0.5, 0.5, 0.5]
    assert PathVectors(3, False).array('reference', [2]).tolist() == [2.0, 2.0, 2.0]
    assert PathVectors(2, False).constant(np.inf).tolist() == [np.inf, np.inf]


def test_wrong_length_or_not_numbers_is_refused_naming_the_input() -> None:
    vectors = PathVectors(3, True)
    with pytest.raises(ValueError, match=r'position: \[1.0, 2.0\] has 2 values; expected 3'):
        vectors.input('position', [1.0, 2.0])
    with pytest.raises(ValueError, match="reference: 'a' is not a list of numbers"):
        vectors.input('reference', 'a')


def test_finite_refuses_nan_and_inf_naming_the_input() -> None:
    vectors = PathVectors(2, False)
    assert vectors.finite('effort', [1.0, 2.0]).tolist() == [1.0, 2.0]
    for bad in ([np.nan, 0.0], [0.0, -np.inf]):
        with pytest.raises(ValueError, match='effort: .* must be finite'):
            vectors.finite('effort', bad)


def test_optional_input_is_none_per_joint_when_not_given() -> None:
    assert PathVectors(2, True).optional('velocity_ref', None) == [None, None]
    assert PathVectors(2, False).optional('velocity_ref', None) is None
    assert PathVectors(2, True).optional('velocity_ref', [1.0, 2.0]) == [1.0, 2.0]


def test_non_finite_effort_names_the_bad_input_or_the_blow_up() -> None:
    with pytest.raises(ValueError, match='position: .* must be finite'):
        reject_non_finite([np.nan], reference=[0.0], position=[np.nan], velocity_ref=None)
    with pytest.raises(ValueError, match='the loop has blown up'):
        reject_non_finite([np.inf], reference=[0.0], position=[1.0], velocity_ref=None)
