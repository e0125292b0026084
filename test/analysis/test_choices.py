"""The names the CLI's parsers offer (analysis.choices) are the ones the laws and the
analysis accept: the plain tuples a parser reads cannot drift from them."""

from __future__ import annotations

import dataclasses
import inspect

import pytest

from tdc_control.analysis.choices import EFFORT_CHOICES, INERTIA_LAWS, INERTIA_SWEEPS, LOOP_SWEEPS
from tdc_control.analysis.stability import FilteredTdcLoop, analyze_inertia_loop
from tdc_control.analysis.tde_model import with_effort_argument
from tdc_control.laws import LAWS
from tdc_control.laws.tde_effort import TDE_EFFORTS
from tdc_control.params import ConfigError


def test_the_effort_choices_are_the_laws_estimates_and_reported_for_measured() -> None:
    assert EFFORT_CHOICES == ('reported', *TDE_EFFORTS)
    assert with_effort_argument({}, 'reported', None, 0.0)['tde_effort'] == 'measured'


@pytest.mark.parametrize('law', INERTIA_LAWS)
def test_each_inertia_law_is_a_law_the_pure_inertia_analysis_models(law: str) -> None:
    assert law in LAWS
    result = analyze_inertia_loop(law, 0.5, 1.0, 20.0, 100.0, 0.001)
    assert result.law == law and result.stable


def test_a_law_outside_the_inertia_laws_is_refused_by_the_analysis() -> None:
    with pytest.raises(ConfigError, match='filtered_tdc'):
        analyze_inertia_loop('filtered_tdc', 0.5, 1.0, 20.0, 100.0, 0.001)


def test_the_sweep_names_are_the_analysed_loops_parameters() -> None:
    assert set(LOOP_SWEEPS) <= {f.name for f in dataclasses.fields(FilteredTdcLoop)}
    assert set(INERTIA_SWEEPS) <= set(inspect.signature(analyze_inertia_loop).parameters)
