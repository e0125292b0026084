"""tde_effort and loop_delay: the effort the time-delay estimate pairs with θ̈(k−1)."""

from __future__ import annotations

import numpy as np
import pytest

from tdc_control.laws import FilteredTdc, IPid, Tdc, Tdcim, build_law, law_specs
from tdc_control.laws.tde_effort import (
    TdeEffort,
    aligned_weights,
    older_commands,
    resolve_tde_effort,
)
from tdc_control.laws.vectors import PathVectors
from tdc_control.params import ConfigError

L = 0.001
LIMIT = 100.0


def _closed_loop(law, ticks=400, delay_periods=1, seed=0):
    """The law on a unit inertia (semi-implicit Euler per period) whose command takes effect
    ``delay_periods`` periods after its sample, tracking a random-step reference; (τ(k),
    Ĥ(k)) per tick. Deterministic: the same law parameters give the same bits."""
    rng = np.random.default_rng(seed)
    n = law.n_joints
    theta, omega = np.zeros(n), np.zeros(n)
    queue = [np.zeros(n)] * delay_periods       # commands sent, not yet in effect
    reported = np.zeros(n)                        # the effort applied over the last period
    law.reset(theta, np.zeros(n))
    targets = rng.uniform(-0.2, 0.2, (ticks // 100 + 1, n))
    efforts, estimates = [], []
    for k in range(ticks):
        tau = law.step(targets[k // 100], theta, applied_effort=reported)
        efforts.append(tau.copy())
        estimates.append(law.time_delay_estimate)
        queue.append(tau.copy())
        reported = queue.pop(0)
        omega = omega + L * reported
        theta = theta + L * omega
    return np.array(efforts), np.array(estimates)


def test_aligned_weights_follow_from_the_delay():
    assert aligned_weights(0.0, L) == (1.0,)
    assert aligned_weights(0.5 * L, L) == pytest.approx((1 / 3, 2 / 3))
    assert aligned_weights(L, L) == (0.0, 0.5, 0.5)
    assert aligned_weights(1.5 * L, L) == pytest.approx((0.0, 0.25, 0.5, 0.25))
    assert aligned_weights(2 * L, L) == (0.0, 0.0, 0.5, 0.5)
    for delay in np.linspace(0.0, 2 * L, 41):
        assert sum(aligned_weights(delay, L)) == pytest.approx(1.0, abs=1e-15)


def test_aligned_weights_are_continuous_in_the_delay():
    grid = np.linspace(0.0, 2 * L, 401)
    table = np.array([(aligned_weights(d, L) + (0.0,) * 4)[:4] for d in grid])
    assert np.max(np.abs(np.diff(table, axis=0))) < 0.02


def test_delay_beyond_two_periods_is_refused_naming_the_field():
    with pytest.raises(ConfigError, match='loop_delay: 0.0025 s is 2.5 periods'):
        Tdcim(1, L, tde_effort='aligned', loop_delay=0.0025)
    with pytest.raises(ConfigError, match='loop_delay: -0.001.*>= 0'):
        Tdcim(1, L, tde_effort='aligned', loop_delay=-0.001)
    with pytest.raises(ConfigError, match="tde_effort: 'mean'.*commanded, measured, aligned"):
        Tdc(1, L, tde_effort='mean')


@pytest.mark.parametrize('n_joints', [1, 12])          # the float and the array path
@pytest.mark.parametrize('law_class', [Tdc, Tdcim, IPid, FilteredTdc])
def test_aligned_at_zero_delay_is_todays_law_bit_for_bit(law_class, n_joints):
    kwargs = {} if law_class is FilteredTdc else {'m_bar': 0.3}
    today = law_class(n_joints, L, effort_limit=LIMIT, **kwargs)
    aligned = law_class(n_joints, L, effort_limit=LIMIT, tde_effort='aligned', loop_delay=0.0,
                        **kwargs)
    # today's law fed its own output (use_measured_effort false): applied_effort omitted
    today_run = _closed_loop(_OwnOutput(today), delay_periods=0)
    aligned_run = _closed_loop(aligned, delay_periods=0)
    assert np.array_equal(today_run[0], aligned_run[0])
    assert np.array_equal(today_run[1], aligned_run[1], equal_nan=True)


class _OwnOutput:
    """A law whose applied_effort is never passed: today's law with use_measured_effort
    false."""

    def __init__(self, law):
        self.law = law
        self.n_joints = law.n_joints

    def reset(self, *args):
        self.law.reset(*args)

    def step(self, reference, position, applied_effort=None):
        return self.law.step(reference, position)

    @property
    def time_delay_estimate(self):
        return self.law.time_delay_estimate


@pytest.mark.parametrize('choice', [('commanded', 0.0), ('measured', 0.0), ('aligned', 0.0),
                                    ('aligned', 0.5 * L), ('aligned', L), ('aligned', 1.5 * L),
                                    ('aligned', 2 * L)])
def test_tdcim_and_ipid_stay_equal_under_every_choice(choice):
    kind, delay = choice
    runs = [_closed_loop(law_class(2, L, m_bar=[0.3, 0.2], effort_limit=LIMIT,
                                   tde_effort=kind, loop_delay=delay))[0]
            for law_class in (Tdcim, IPid)]
    assert np.max(np.abs(runs[0])) > 1.0                 # the loop does work
    np.testing.assert_allclose(runs[0], runs[1], rtol=0, atol=1e-9 * np.max(np.abs(runs[0])))


def test_aligned_estimate_reads_the_commands_of_the_acceleration_window():
    law = Tdc(1, L, m_bar=0.3, tde_effort='aligned', loop_delay=L)
    law.reset([0.0], [0.0])
    commands, positions = [], [0.0, 0.0]
    for k, theta in enumerate([0.0, 1e-4, 3e-4, 6e-4, 8e-4, 9e-4]):
        tau = float(law.step([0.01], [theta])[0])
        acceleration = (theta - 2 * positions[-1] + positions[-2]) / L**2
        history = [0.0, 0.0, 0.0] + commands
        expected = 0.5 * (history[-2] + history[-3]) - 0.3 * acceleration
        assert float(law.time_delay_estimate[0]) == pytest.approx(expected, rel=1e-12,
                                                                    abs=1e-9), k
        commands.append(tau)
        positions.append(theta)


def test_aligned_and_commanded_ignore_the_reported_effort():
    for kind in ('commanded', 'aligned'):
        law = Tdcim(1, L, tde_effort=kind, loop_delay=L if kind == 'aligned' else 0.0)
        law.reset([0.0], [0.0])
        assert np.isfinite(law.step([0.01], [0.0], applied_effort=[np.nan])).all()
    measured = Tdcim(1, L)
    measured.reset([0.0], [0.0])
    with pytest.raises(ValueError, match='applied_effort'):
        measured.step([0.01], [0.0], applied_effort=[np.nan])


def test_use_measured_effort_maps_onto_commanded_with_a_note():
    assert resolve_tde_effort({}) == ('measured', '')
    assert resolve_tde_effort({'use_measured_effort': True}) == ('measured', '')
    kind, note = resolve_tde_effort({'use_measured_effort': False})
    assert kind == 'commanded' and 'deprecated' in note
    kind, note = resolve_tde_effort({'use_measured_effort': False, 'tde_effort': 'aligned'})
    assert kind == 'aligned' and 'ignored' in note
    assert build_law({'law': 'tdcim', 'use_measured_effort': False}, 1).tde.kind == 'commanded'
    with pytest.raises(ConfigError, match="use_measured_effort: 'no'"):
        resolve_tde_effort({'use_measured_effort': 'no'})


def test_parameters_declared_once_for_the_laws_with_an_estimate():
    names = [spec.name for spec in law_specs()]
    assert names.count('tde_effort') == 1 and names.count('loop_delay') == 1
    for law_class in (Tdc, Tdcim, IPid, FilteredTdc):
        assert {'tde_effort', 'loop_delay'} <= {spec.name for spec in law_class.SPECS}


def test_filtered_tdc_aligns_only_inside_the_estimate():
    FilteredTdc(1, L, tde_effort='aligned', loop_delay=L)
    with pytest.raises(ConfigError, match='tde_effort: aligned with filter_placement'):
        FilteredTdc(1, L, tde_effort='aligned', loop_delay=L, filter_placement='command')


def test_switching_the_estimate_at_run_time_carries_the_commands():
    law = Tdcim(1, L, m_bar=0.3, effort_limit=LIMIT)
    law.reset([0.0], [0.0])
    commands = [float(law.step([0.01], [1e-5 * k * k])[0]) for k in range(8)]
    aligned = Tdcim(1, L, m_bar=0.3, effort_limit=LIMIT, tde_effort='aligned', loop_delay=L)
    aligned.restore(law.history())
    theta = 1e-5 * 64
    aligned.step([0.01], [theta])
    acceleration = (theta - 2 * 1e-5 * 49 + 1e-5 * 36) / L**2
    expected = 0.5 * (commands[-2] + commands[-3]) - 0.3 * acceleration
    assert float(aligned.time_delay_estimate[0]) == pytest.approx(expected, rel=1e-12)


@pytest.mark.parametrize('scalar', [True, False])
def test_estimate_is_the_weighted_sum_of_the_commands(scalar):
    tde = TdeEffort('aligned', 0.0015, L)
    commands = tuple([float(k), 10.0 * k] for k in (1, 2, 3, 4))
    if not scalar:
        commands = tuple(np.array(u) for u in commands)
    expected = sum(w * np.asarray(commands[lag - 1]) for lag, w in tde.terms)
    assert np.allclose(tde.estimate(commands, scalar), expected)
    assert isinstance(tde.estimate(commands, scalar), list if scalar else np.ndarray)


def test_older_commands_repeat_the_oldest_known():
    vectors = PathVectors(2, True)
    effort_prev = np.array([1.0, 1.0])
    assert older_commands(effort_prev, None, 4, vectors) == ([1.0, 1.0],) * 3
    rows = np.array([[2.0, 2.0]])
    assert older_commands(effort_prev, rows, 4, vectors) == ([2.0, 2.0],) * 3
    with pytest.raises(ValueError, match='recent_commands'):
        older_commands(effort_prev, np.array([[np.nan, 0.0]]), 4, vectors)
