"""Paper 000 laws: TDC (eq. 5), TDCIM (eq. 13), iPID (eq. 32) and the Table 1 gain map."""

from __future__ import annotations

import numpy as np
import pytest

from tdc_control.laws import (
    IPid,
    Tdc,
    Tdcim,
    build_law,
    ipid_gains_from_tdcim,
    tdcim_gains_from_ipid,
)
from tdc_control.params_files import load_params_file
from tdc_control.sim.simulate import simulate

# A hand-worked example: L = 0.01 s, M̄ = 2, K_D = 10, K_P = 50, reset at θ = 0.1 rad holding
# τ = 1 N·m; samples (θ_d, θ) = (0.12, 0.1) then (0.13, 0.101).
GAINS = {'sample_period': 0.01, 'm_bar': 2.0, 'k_d': 10.0, 'k_p': 50.0}
SAMPLES = [(0.12, 0.1), (0.13, 0.101)]


def _run_hand_example(law):
    law.reset([0.1], [1.0])
    return [float(law.step([ref], [pos])[0]) for ref, pos in SAMPLES]


def test_tdcim_first_samples_by_hand():
    # k=1: e = 0.02, θ_δ = 0.1 + 0.02 = 0.12, θ̇_δ = 2, θ̈_δ = (0.12-0.1-0.1+0.1)/1e-4 = 200,
    #      θ̈(k-1) = 0, θ̇ = 0: τ = 1 + 2·(200 + 10·2 + 50·0.02) = 443.
    # k=2: e = 0.029, θ_δ = 0.149, θ̇_δ = 2.9, θ̈_δ = (0.13-0.12-0.101+0.1)/1e-4 = 90,
    #      θ̈(k-1) = (0.101-0.2+0.1)/1e-4 = 10, θ̇ = 0.1:
    #      τ = 443 - 2·10 + 2·(90 + 10·2.8 + 50·0.048) = 663.8.
    assert _run_hand_example(Tdcim(1, **GAINS)) == pytest.approx([443.0, 663.8], rel=1e-12)


def test_ipid_first_samples_by_hand():
    # K = 2·10/1e-4 = 2e5, T_D = 0.1, T_I = 0.2.
    # k=1: e* = 0.12 - 0.2 + 0.1 = 0.02, e*(0) = 0, Σe* = 0.02:
    #      L·τ_PID = 0.01·2e5·(0.1·2 + 0.02 + 5·0.01·0.02) = 442 → τ = 443.
    # k=2: e* = 0.13 - 0.202 + 0.1 = 0.028, Σe* = 0.048:
    #      L·τ_PID = 2000·(0.1·0.8 + 0.028 + 5·0.01·0.048) = 220.8 → τ = 663.8.
    law = IPid(1, **GAINS)
    assert law.k == pytest.approx([2e5]) and law.t_d == pytest.approx([0.1])
    assert law.t_i == pytest.approx([0.2])
    assert _run_hand_example(law) == pytest.approx([443.0, 663.8], rel=1e-12)


def test_tdc_first_samples_by_hand():
    # Reference derivatives by backward differences (θ_d(k-1) = θ_d(k-2) = 0.1 at reset).
    # k=1: θ̇_d = 2, θ̈_d = 200, ė = 2, e = 0.02: τ = 1 + 2·(200 + 20 + 1) = 443.
    # k=2: θ̇_d = 1, θ̈_d = (0.13-0.24+0.1)/1e-4 = -100, θ̇ = 0.1, ė = 0.9, e = 0.029,
    #      θ̈(k-1) = 10: τ = 443 - 20 + 2·(-100 + 9 + 1.45) = 243.9.
    assert _run_hand_example(Tdc(1, **GAINS)) == pytest.approx([443.0, 243.9], rel=1e-12)


def test_tdc_uses_given_reference_derivatives():
    law = Tdc(1, **GAINS)
    law.reset([0.1], [1.0])
    # θ̇_d = 1, θ̈_d = 3 given: τ = 1 + 2·(3 + 10·(1 - 0) + 50·0.02) = 29.
    assert law.step([0.12], [0.1], [1.0], [3.0])[0] == pytest.approx(29.0)


def test_saturation_feeds_the_applied_effort_back():
    law = Tdcim(1, effort_limit=500.0, **GAINS)
    efforts = _run_hand_example(law)
    assert efforts == pytest.approx([443.0, 500.0])
    assert law.internals.effort_unsaturated[0] == pytest.approx(663.8)
    # Next sample starts from the applied 500, not the unsaturated 663.8: at rest, e = 0 at
    # θ_d = θ = 0.101 the increment is -M̄·θ̈(k-1) + M̄·(θ̈_δ + K_D(θ̇_δ-θ̇) + K_P(θ_δ-θ)).
    unclamped = Tdcim(1, **GAINS)
    _run_hand_example(unclamped)
    a = law.step([0.101], [0.101])[0]
    b = unclamped.step([0.101], [0.101])[0]
    assert b - a == pytest.approx(663.8 - 500.0)


def test_caller_supplied_applied_effort_is_used():
    law = Tdcim(1, **GAINS)
    law.reset([0.1], [1.0])
    first = law.step([0.12], [0.1], applied_effort=[5.0])[0]
    assert first == pytest.approx(447.0)     # 443 with τ(k-1) = 1, so +4


def test_table1_round_trip_and_paper_values():
    k, t_d, t_i = ipid_gains_from_tdcim(0.5, 20.0, 100.0, 0.001)
    assert (k[0], t_d[0], t_i[0]) == pytest.approx((1e7, 0.05, 0.2))   # section 4
    m_bar, k_d, k_p = tdcim_gains_from_ipid(k, t_d, t_i, 0.001)
    assert (m_bar[0], k_d[0], k_p[0]) == pytest.approx((0.5, 20.0, 100.0))


def _paper_run(law: str, overrides: dict, duration: float = 10.0):
    controller = load_params_file('config/tdcim.yaml')
    controller.update(law=law, effort_limit=[float('inf')], **overrides)
    plant = load_params_file('config/arm_1dof.yaml')
    if 'sample_period' in overrides:
        plant['sample_period'] = overrides['sample_period']
    return simulate(controller, plant, duration)


@pytest.mark.parametrize('overrides', [
    {},                                                          # section 4: L = 1 ms
    {'sample_period': 0.0005},
    {'sample_period': 0.002},
    {'m_bar': [0.3], 'k_d': [35.0], 'k_p': [300.0]},
    {'m_bar': [0.4], 'k_d': [10.0], 'k_p': [25.0], 'sample_period': 0.002},
])
def test_tdcim_and_ipid_agree_to_round_off_on_the_coulomb_arm(overrides):
    """Paper 000 Fig. 7: TDCIM and iPID with Table 1 gains give the same torques and errors."""
    tdcim = _paper_run('tdcim', overrides)
    ipid = _paper_run('ipid', overrides)
    assert np.max(np.abs(tdcim.effort - ipid.effort)) < 1e-6
    assert np.max(np.abs(tdcim.error - ipid.error)) < 1e-9
    assert np.max(np.abs(tdcim.error)) < 2e-3        # and the loop really tracks


def test_tdcim_beats_tdc_on_the_coulomb_arm():
    tdcim = _paper_run('tdcim', {}).summary()
    tdc = _paper_run('tdc', {}).summary()
    assert tdcim['max_error_rad'][0] < 0.5 * tdc['max_error_rad'][0]
    assert tdcim['rms_error_rad'][0] < tdc['rms_error_rad'][0]


def test_eq30_taken_literally_diverges():
    """Eq. (30) as printed (outer L·Σ with τ† = (M̄/L)(…)) is eq. (32) with K = M̄·K_D/L:
    a factor L too small. Used that way the loop diverges; Table 1's K = M̄·K_D/L² tracks."""
    k_literal = 0.5 * 20.0 / 0.001
    literal = _paper_run('ipid', {'ipid.k': [k_literal], 'ipid.t_d': [0.05],
                                  'ipid.t_i': [0.2]})
    assert literal.diverged and np.max(np.abs(literal.error)) > 1.0
    assert np.max(np.abs(_paper_run('ipid', {}).error)) < 1e-3


def test_switch_between_tdcim_and_ipid_is_exact():
    """History carries Σe* = θ_δ − θ, so a switch mid-run changes nothing at all."""
    rng = np.random.default_rng(3)
    refs = np.cumsum(rng.normal(0, 1e-3, (60, 2)), axis=0)
    pos = np.cumsum(rng.normal(0, 1e-3, (60, 2)), axis=0)
    gains = dict(sample_period=0.001, m_bar=[0.5, 1.0], k_d=[20.0, 30.0], k_p=[100.0, 200.0])
    reference_law = Tdcim(2, **gains)
    reference_law.reset(pos[0], [1.0, -2.0])
    expected = [reference_law.step(r, p) for r, p in zip(refs, pos)]
    law = Tdcim(2, **gains)
    law.reset(pos[0], [1.0, -2.0])
    got = []
    for k, (r, p) in enumerate(zip(refs, pos)):
        if k in (20, 40):
            successor = IPid(2, **gains) if isinstance(law, Tdcim) else Tdcim(2, **gains)
            successor.restore(law.history())
            law = successor
        got.append(law.step(r, p))
    assert np.max(np.abs(np.array(got) - np.array(expected))) < 1e-6


@pytest.mark.parametrize('field,value,message', [
    ('m_bar', 0.0, 'm_bar: 0.0 must be > 0'),
    ('m_bar', -1.0, 'm_bar'),
    ('k_d', float('nan'), 'k_d: nan must be finite'),
    ('k_p', [1.0, 2.0, 3.0], 'k_p: [1.0, 2.0, 3.0] has 3 values; expected 1 or 2'),
    ('sample_period', 0.0, 'sample_period: 0.0 must be >= 1e-06'),
    ('effort_limit', -5.0, 'effort_limit: -5.0 must be > 0'),
    ('k_d', 'fast', "k_d: 'fast' is not a list (type double_array)"),
])
def test_invalid_gains_raise_value_error_naming_the_field(field, value, message):
    params = {'law': 'tdcim', 'sample_period': 0.001, 'm_bar': 0.5, 'k_d': 20.0,
              'k_p': 100.0, field: value}
    with pytest.raises(ValueError) as info:
        build_law(params, 2)
    assert message in str(info.value)


def test_invalid_ipid_gains_and_unknown_law():
    with pytest.raises(ValueError, match='ipid.k, ipid.t_d, ipid.t_i: give all three'):
        build_law({'law': 'ipid', 'ipid.k': [1e7]}, 1)
    with pytest.raises(ValueError, match='ipid.t_i: \\[0.0\\] must be >= 1e-12'):
        build_law({'law': 'ipid', 'ipid.k': [1e7], 'ipid.t_d': [0.05], 'ipid.t_i': [0.0]}, 1)
    with pytest.raises(ValueError, match="law: 'pid' is not one of"):
        build_law({'law': 'pid'}, 1)


def test_non_finite_sample_is_rejected_and_state_kept():
    law = Tdcim(1, **GAINS)
    law.reset([0.1], [1.0])
    with pytest.raises(ValueError, match='position: .* must be finite'):
        law.step([0.12], [float('nan')])
    assert _run_hand_example_without_reset(law) == pytest.approx([443.0, 663.8])


def _run_hand_example_without_reset(law):
    return [float(law.step([ref], [pos])[0]) for ref, pos in SAMPLES]


def test_length_one_gains_broadcast_to_n_joints():
    law = Tdcim(3, sample_period=0.001, m_bar=[0.5], k_d=20.0, k_p=[100.0])
    assert law.gains.m_bar.shape == (3,)
    law.reset(np.zeros(3), np.zeros(3))
    assert law.step([0.0, 1e-3, 0.0], np.zeros(3)).shape == (3,)
