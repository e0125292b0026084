"""Each law's one kernel, run on Python floats (≤ SCALAR_MAX_JOINTS joints) or once on arrays:
the same operations in the same order, so the two paths agree bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import tdc_control.laws.base as base
from tdc_control.laws import LAWS

PARAMS = {
    'tdcim': {}, 'ipid': {}, 'tdc': {}, 'lqr_integral': {},
    'filtered_tdc': {}, 'filtered_tdc/command': {'filter_placement': 'command'},
}


def build(key: str, n: int, scalar: bool, monkeypatch: pytest.MonkeyPatch) -> base.Law:
    monkeypatch.setattr(base, 'SCALAR_MAX_JOINTS', n if scalar else 0)
    params = {'sample_period': 0.002, 'effort_limit': [3.0], **PARAMS[key]}
    law = LAWS[key.split('/')[0]].from_params(params, n)
    assert law._scalar is scalar
    return law


def run(law: base.Law, seed: int) -> list[bytes]:
    rng = np.random.default_rng(seed)
    n = law.n_joints
    law.reset(rng.normal(size=n), rng.normal(size=n), previous_position=rng.normal(size=n))
    out = []
    for k in range(300):
        reference, position = rng.normal(0, 0.05, n), rng.normal(0, 0.05, n)
        given = k % 4 == 0
        effort = law.step(reference, position, rng.normal(size=n) if given else None,
                          rng.normal(size=n) if given else None,
                          rng.normal(0, 2, n) if k % 3 else None)
        if k == 150:                                   # a non-finite sample changes nothing
            with pytest.raises(ValueError, match='position'):
                law.step(reference, np.full(n, np.nan))
        if k == 100:        # a switch from another family, slow before: slew-limited ticks
            law.restore(dataclasses.replace(law.history(), law='other', family='',
                                            effort_step=np.full(n, 1e-3)))
            assert law._slew is not None
        if k == 200:                                   # bumpless restore of its own history
            law.restore(law.history())
            assert law._slew is None
        i = law.internals
        out.append(np.concatenate([effort, i.effort_unsaturated, i.time_delay_estimate,
                                   i.error_star, i.error]).tobytes())
    return out


@pytest.mark.parametrize('key', list(PARAMS))
@pytest.mark.parametrize('n', [1, 3])
def test_scalar_and_array_paths_agree_bit_for_bit(key: str, n: int,
                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    scalar = run(build(key, n, True, monkeypatch), n)
    array = run(build(key, n, False, monkeypatch), n)
    assert scalar == array
    assert any(np.frombuffer(row)[:n].max() == 3.0 for row in scalar)   # it saturated
    rows = [np.frombuffer(row).reshape(5, n) for row in scalar[101:130]]
    # the slew limit held the effort back from the clamped law output on some ticks
    assert any(not np.array_equal(r[0], np.clip(r[1], -3.0, 3.0)) for r in rows)


def test_state_reads_as_arrays_on_both_paths(monkeypatch: pytest.MonkeyPatch) -> None:
    for scalar in (True, False):
        law = build('tdcim', 2, scalar, monkeypatch)
        law.step([0.1, 0.2], [0.0, 0.0])
        history = law.history()
        assert isinstance(history.position_prev, np.ndarray)
        assert history.position_prev.tolist() == [0.0, 0.0]
        assert history.reference_prev.tolist() == [0.1, 0.2]
        assert isinstance(law.effort_unsaturated, np.ndarray)
