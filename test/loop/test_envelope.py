"""The loop's input hardening, on ControlLoop in-process with a fake wall clock: the sample
envelope, faults for rejected-only and failing streams, repeats re-saturated under the present
limit, every tick exception counted."""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from support.loop_params import PERIOD_NS, default_params, make_loop, run, sample

from tdc_control.loop.control_loop import ControlLoop, Outcome
from tdc_control.loop.envelope import Envelope, Rejected, Sample
from tdc_control.loop.health import Level
from tdc_control.loop.node_specs import MAX_SAMPLE_MAGNITUDE
from tdc_control.loop.reference_source import ReferenceSource
from tdc_control.loop.supervisor import MAX_TICK_FAILURES, LoopState


def at_rest(loop: ControlLoop, clock: Any, ticks: range, skip: int | None = None
            ) -> list[np.ndarray]:
    """Samples of an arm at rest at 0 reporting the last command; ``skip``: that tick's
    sample is replaced by one at position 1e300."""
    efforts, last = [], 0.0
    for k in ticks:
        clock.now += 1e-3
        if k == skip:
            result = loop.tick(sample(k, 1e300, 0.0, last))
            assert result.outcome is Outcome.REJECTED and result.effort is None
            continue
        result = loop.tick(sample(k, 0.0, 0.0, last))
        assert result.effort is not None, result
        efforts.append(result.effort.copy())
        last = float(result.effort[0])
    return efforts


# ---------------------------------------------------------------------- envelope
def test_position_1e300_is_rejected_and_does_not_poison_the_next_1000_samples() -> None:
    loop, clock, _ = make_loop(**{'reference.generator': 'hold'})
    clean, clean_clock, _ = make_loop(**{'reference.generator': 'hold'})
    poisoned = at_rest(loop, clock, range(1100), skip=50)
    # the same stream without the absurd sample: the law never saw it
    reference = at_rest(clean, clean_clock, [k for k in range(1100) if k != 50])
    np.testing.assert_array_equal(poisoned, reference)
    assert loop.stats.rejected == {'out_of_envelope': 1}
    assert max(abs(float(e[0])) for e in poisoned[50:]) < 1e-9    # at rest: no effort
    assert loop.diagnostics_values()['rejected.out_of_envelope'] == '1'


@pytest.mark.parametrize('field, value', [('position', 1e151), ('position', -1e300),
                                          ('velocity', 1e200), ('effort', -1e151)])
def test_huge_finite_values_are_rejected_even_with_infinite_limits(field: str,
                                                                         value: float) -> None:
    loop, clock, _ = make_loop()
    run(loop, clock, range(3))
    values = {'position': 0.0, 'velocity': 0.0, 'effort': 0.0, field: value}
    result = loop.tick(sample(3, values['position'], values['velocity'], values['effort']))
    assert (result.outcome, result.detail) == (Outcome.REJECTED, 'out_of_envelope')
    ok = loop.tick(sample(4, 0.0, 0.0, 0.0, ))
    assert ok.outcome is Outcome.COMMAND


def test_non_finite_is_checked_per_value_not_by_a_sum() -> None:
    """Two finite 1e308 would sum to inf: per value they are finite, out of the envelope;
    +inf and −inf would sum to NaN; NaN alone is non_finite."""
    loop = ControlLoop(default_params(), 2)
    big = Sample(0, np.array([1e308, 1e308]), None, None)
    assert loop.tick(big).detail == 'out_of_envelope'
    assert loop.tick(Sample(1, np.array([np.inf, -np.inf]), None, None)).detail == 'non_finite'
    # (a NaN velocity is no rejection: no law reads it, test/loop/test_sample_rules.py;
    # the effort is read by the default estimate, tde_effort measured)
    assert loop.tick(Sample(2, np.zeros(2), None, np.array([0.0, np.nan]))).detail == \
        'non_finite'
    assert loop.state is LoopState.WAITING          # none of them started the law
    assert loop.stats.rejected == {'out_of_envelope': 1, 'non_finite': 2}


def test_explicit_limits_per_joint_reject_and_count() -> None:
    params = default_params(**{'envelope.position_limits': [-1.0, 1.0, -2.0, 0.5],
                               'envelope.velocity_limit': [3.0],
                               'envelope.effort_limit': [10.0, 20.0]})
    loop = ControlLoop(params, 2)
    inside = Sample(0, np.array([-0.99, 0.49]), np.array([2.9, -2.9]), np.array([9.0, -19.0]))
    assert loop.tick(inside).outcome is Outcome.COMMAND
    outside = [Sample(1, np.array([-1.01, 0.0]), None, None),        # joint 1 below
               Sample(1, np.array([0.0, 0.51]), None, None),         # joint 2 above
               Sample(1, np.zeros(2), np.array([0.0, 3.1]), None),   # |velocity|
               Sample(1, np.zeros(2), None, np.array([-10.5, 0.0]))]  # |effort| joint 1
    for bad in outside:
        assert loop.tick(bad).detail == 'out_of_envelope', bad
    assert loop.stats.rejected == {'out_of_envelope': 4} and loop.stats.ticks == 1
    # the same effort is inside for joint 2 (limit 20)
    assert loop.tick(Sample(1, np.zeros(2), None, np.array([0.0, -15.0]))).outcome is \
        Outcome.COMMAND


@pytest.mark.parametrize('changes, match', [
    ({'envelope.position_limits': [1.0, -1.0]}, 'envelope.position_limits.*low < high'),
    ({'envelope.position_limits': [-1.0, 1.0, 2.0]}, 'envelope.position_limits.*3 values'),
    ({'envelope.position_limits': [float('nan'), 1.0]}, 'envelope.position_limits'),
    ({'envelope.velocity_limit': [0.0]}, 'envelope.velocity_limit.*> 0'),
    ({'envelope.effort_limit': [1.0, 2.0, 3.0]}, 'envelope.effort_limit.*3 values'),
])
def test_invalid_envelopes_are_refused_naming_the_field(changes: dict[str, Any],
                                                              match: str) -> None:
    loop, _, _ = make_loop()
    with pytest.raises(ValueError, match=match):
        loop.propose(changes)


def test_envelope_clips_its_limits_to_the_magnitude_the_law_can_take() -> None:
    envelope = Envelope.from_params(default_params(), 1)
    assert envelope.position_high[0] == MAX_SAMPLE_MAGNITUDE
    assert envelope.velocity_limit[0] == MAX_SAMPLE_MAGNITUDE


finite_or_not = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                          st.sampled_from([0.0, 1e300, -1e300, 1e150, 1e149, 5e-324]))


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(-3, 6), finite_or_not, finite_or_not, finite_or_not,
                          st.booleans()), min_size=1, max_size=80))
def test_envelope_holds_for_any_sample_sequence(
        steps: list[tuple[int, float, float, float, bool]]) -> None:
    """Whatever comes in (stamps back, repeated, skipped; any float): every effort is
    finite and within effort_limit, every sample has exactly one counted outcome, and
    the law never sees a sample outside the envelope."""
    params = default_params(**{'effort_limit': [7.0], 'envelope.position_limits': [-2.0, 2.0],
                               'envelope.velocity_limit': [50.0]})
    loop = ControlLoop(params, 1)
    seen: list[np.ndarray] = []
    step = loop.law.step

    def watched(reference: Any, position: np.ndarray, *args: Any) -> np.ndarray:
        seen.append(position.copy())
        return step(reference, position, *args)
    loop.law.step = watched  # type: ignore[method-assign]
    stamp = 0
    for delta, position, velocity, effort, with_effort in steps:
        stamp = max(0, stamp + delta * PERIOD_NS)
        result = loop.tick(Sample(stamp, np.array([position]), np.array([velocity]),
                                  np.array([effort]) if with_effort else None))
        if result.effort is not None:
            assert np.isfinite(result.effort).all() and (np.abs(result.effort) <= 7.0).all()
    assert all(np.isfinite(p).all() and (np.abs(p) <= 2.0).all() for p in seen)
    stats = loop.stats
    assert stats.samples == len(steps) == (stats.ticks + stats.repeats
                                           + sum(stats.rejected.values())
                                           + sum(stats.errors.values())
                                           + stats.faults.get('non_finite_effort', 0))


# ---------------------------------------------------------------------- faults in time
def test_a_rejected_only_stream_faults_within_state_timeout() -> None:
    """540 NaN messages over 2.5 s after a good start: no_valid_samples within
    state_timeout (0.3 s here) of the last accepted sample, not 'running' for ever."""
    loop, clock, events = make_loop()
    run(loop, clock, range(5))
    last_accepted = clock.now
    faulted_at = None
    for i in range(540):
        clock.now += 2.5 / 540
        assert loop.tick(sample(5 + i, float('nan'))).effort is None
        if loop.check_timeout():
            faulted_at = clock.now if faulted_at is None else faulted_at
    assert faulted_at is not None
    assert 0.3 < faulted_at - last_accepted <= 0.3 + 2.5 / 540 + 1e-9
    assert loop.state is LoopState.FAULT and loop.stats.faults == {'no_valid_samples': 1}
    assert loop.stats.rejected == {'non_finite': 540}
    assert any('no valid joint_states for 0.3 s' in t for t in events.texts(logging.ERROR))
    # a good sample afterwards is answered and leaves the fault (a stamp gap: re-initialised)
    clock.now += 1e-3
    assert loop.tick(sample(545)).outcome is Outcome.COMMAND
    assert loop.state is LoopState.RUNNING


def test_repeats_of_a_rejected_sample_do_not_keep_the_loop_alive() -> None:
    loop, clock, _ = make_loop()
    run(loop, clock, range(3))
    for _ in range(100):
        clock.now += 0.005
        assert loop.tick(Rejected(2 * PERIOD_NS, 'non_finite')).outcome is Outcome.REPEAT
        loop.check_timeout()
    assert loop.stats.faults == {'no_valid_samples': 1}


def test_failing_ticks_fault_after_max_tick_failures_in_a_row(
        monkeypatch: pytest.MonkeyPatch) -> None:
    loop, clock, events = make_loop()
    run(loop, clock, range(5))

    def overflow(*args: Any) -> np.ndarray:
        raise ValueError('m_bar: the step overflows')
    monkeypatch.setattr(loop.law, 'step', overflow)
    for k in range(5, 5 + MAX_TICK_FAILURES - 1):
        clock.now += 1e-3
        assert loop.tick(sample(k)).outcome is Outcome.LAW_ERROR
    assert loop.state is LoopState.RUNNING and loop.stats.faults == {}
    clock.now += 1e-3
    loop.tick(sample(4 + MAX_TICK_FAILURES))
    assert loop.state is LoopState.FAULT and loop.stats.faults == {'tick_failures': 1}
    assert loop.stats.errors == {'law_error': MAX_TICK_FAILURES}
    assert f'fault: {MAX_TICK_FAILURES} failed ticks in a row' in events.texts(logging.ERROR)
    monkeypatch.undo()
    clock.now += 1e-3
    assert loop.tick(sample(5 + MAX_TICK_FAILURES)).outcome is Outcome.COMMAND
    assert loop.state is LoopState.RUNNING


def test_failing_ticks_do_not_refresh_the_timeout(monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    """Slowly failing ticks (fewer than MAX_TICK_FAILURES in state_timeout) fault too."""
    loop, clock, _ = make_loop()
    run(loop, clock, range(5))
    monkeypatch.setattr(loop.law, 'step', lambda *a: (_ for _ in ()).throw(ValueError('x')))
    for k in range(5, 9):
        clock.now += 0.1
        loop.tick(sample(k))
        loop.check_timeout()
    assert loop.stats.faults == {'no_valid_samples': 1}


# ---------------------------------------------------------------------- repeats
@pytest.mark.parametrize('applied', [False, True])
def test_a_repeat_is_resaturated_under_the_present_effort_limit(applied: bool) -> None:
    """20 N·m stored, effort_limit lowered to 5: the re-sent state is answered with 5 —
    whether the new limit is still queued or already in the law."""
    loop, clock, _ = make_loop(effort_limit=[20.0])
    run(loop, clock, range(3))
    far = loop.tick(sample(3, -5.0, 0.0, 0.0))         # far from θ_d: saturated at the limit
    assert far.effort is not None and abs(float(far.effort[0])) == 20.0
    loop.propose({'effort_limit': [5.0]})
    if applied:       # the change applied at a tick that was then rejected still counts
        loop._apply_pending(3 * PERIOD_NS)
    again = loop.tick(sample(3, -5.0, 0.0, 0.0))
    assert again.outcome is Outcome.REPEAT and again.effort is not None
    assert float(again.effort[0]) == 5.0 * np.sign(float(far.effort[0]))


# ---------------------------------------------------------------------- counted
@pytest.mark.parametrize('exc, kind', [
    (ValueError('position_prev2: array([-inf]) must be finite'), 'law_error'),
    (ZeroDivisionError('float division by zero'), 'ZeroDivisionError'),
])
def test_an_exception_in_the_tick_is_counted_never_uncounted(
        monkeypatch: pytest.MonkeyPatch, exc: Exception, kind: str) -> None:
    """The skipped-stamp path (history re-initialised) raising, 25 times: 25 counted in
    error.<kind> and in /diagnostics tick_errors; the loop answers the next good sample."""
    loop, clock, _ = make_loop(max_stamp_gap=0.0)
    run(loop, clock, range(5))

    def broken(history: Any) -> None:
        raise exc
    monkeypatch.setattr(loop.law, 'restore', broken)
    stamp = 5
    for _ in range(25):
        stamp += 3                                      # skipped samples: _resume → restore
        clock.now += 1e-3
        assert loop.tick(sample(stamp, 0.0, 1e6)).outcome is Outcome.LAW_ERROR
    monkeypatch.undo()
    assert loop.stats.errors == {kind: 25}
    values = loop.health().values
    assert values['tick_errors'] == '25' and values[f'error.{kind}'] == '25'
    clock.now += 1e-3
    assert loop.tick(sample(stamp + 1)).outcome is Outcome.COMMAND


@pytest.mark.filterwarnings('ignore:overflow encountered:RuntimeWarning')
def test_a_law_that_fails_every_tick_stays_in_the_fault() -> None:
    """m_bar = [1e308]: every step overflows (law_error), each tick restarting the law; the
    tick_failures fault holds (not cleared by the restarts) until a tick succeeds."""
    loop, clock, _ = make_loop(m_bar=[1e308])
    states = []
    for k in range(30):
        clock.now += 1e-3
        assert loop.tick(sample(k, 0.01 * k)).outcome is Outcome.LAW_ERROR
        states.append(loop.state)
    assert states[MAX_TICK_FAILURES - 1:] == [LoopState.FAULT] * (31 - MAX_TICK_FAILURES)
    assert loop.stats.faults == {'tick_failures': 1}
    assert loop.stats.errors == {'law_error': 30}
    assert loop.health().level is Level.ERROR


def test_the_reported_extreme_velocity_after_a_skip_is_rejected_not_raised() -> None:
    """The issue's case: a skipped stamp, then |velocity| so large that θ(k−2) = θ − 2·v·L
    overflowed to −inf inside the tick. Now rejected by the envelope (counted); at the
    largest accepted magnitude the re-initialised history stays finite."""
    loop, clock, _ = make_loop(max_stamp_gap=0.0)
    run(loop, clock, range(5))
    assert loop.tick(sample(8, 0.0, 1e308, 0.0)).detail == 'out_of_envelope'
    result = loop.tick(sample(11, 0.0, -MAX_SAMPLE_MAGNITUDE, 0.0))
    assert result.outcome is Outcome.COMMAND and loop.stats.errors == {}
    assert np.isfinite(loop.law.history().position_prev2).all()
    assert loop.stats.rejected == {'out_of_envelope': 1}


def test_a_late_reordered_sample_is_rejected_not_a_restart() -> None:
    """A sample behind the last answered one by at most max_stamp_gap (a reordering
    network) is rejected as out_of_order — never answered, never a reset; further back it
    is a simulator restart as before."""
    loop, clock, _ = make_loop(max_stamp_gap=0.05)
    clean, clean_clock, _ = make_loop(max_stamp_gap=0.05)
    efforts = run(loop, clock, range(10))
    late = loop.tick(sample(8))
    assert (late.outcome, late.detail) == (Outcome.REJECTED, 'out_of_order')
    assert loop.stats.resets == 0 and loop.stats.rejected == {'out_of_order': 1}
    np.testing.assert_array_equal(run(loop, clock, range(10, 20), last=float(efforts[-1][0])),
                                  run(clean, clean_clock, range(20))[10:])
    run(loop, clock, range(0, 5), base_ns=-10**9 + 20 * PERIOD_NS)  # 1 s back: a restart
    assert loop.stats.resets == 1


# ---------------------------------------------------------------------- the fast paths
@pytest.mark.parametrize('n', [1, 6, 8, 9])
def test_envelope_float_path_gives_the_array_path_verdict(n: int) -> None:
    """Up to SCALAR_MAX_JOINTS joints the envelope compares Python floats (numpy's call cost
    on tiny arrays was most of the check): on limits, just outside, NaN, ±inf and missing
    velocity or effort it gives the array test's verdict, for every sample."""
    rng = np.random.default_rng(n)
    low = rng.uniform(-2.0, -0.5, n)
    high = rng.uniform(0.5, 2.0, n)
    params = default_params(**{
        'envelope.position_limits': np.column_stack((low, high)).reshape(-1).tolist(),
        'envelope.velocity_limit': rng.uniform(1.0, 3.0, n).tolist(),
        'envelope.effort_limit': rng.uniform(5.0, 20.0, n).tolist()})
    envelope = ControlLoop(params, n).config.envelope
    assert (envelope._scalar_bounds is not None) is (n <= 8)
    arrays = Envelope(envelope.position_low, envelope.position_high, envelope.velocity_limit,
                      envelope.effort_limit)
    object.__setattr__(arrays, '_scalar_bounds', None)          # the array test alone
    limits = [(envelope.position_low, envelope.position_high),
              (-envelope.velocity_limit, envelope.velocity_limit),
              (-envelope.effort_limit, envelope.effort_limit)]
    specials = [np.nan, np.inf, -np.inf, 0.0, -0.0]
    verdicts = set()
    for trial in range(3000):
        values = []
        for lo, hi in limits:
            v = rng.uniform(lo * 1.2, hi * 1.2)
            pick = rng.integers(0, 4, n)
            v = np.where(pick == 0, lo, np.where(pick == 1, hi, v))   # exactly on a limit
            if trial % 7 == 0:
                v[rng.integers(n)] = specials[trial % len(specials)]
            if trial % 11 == 0:                                       # just outside
                j = rng.integers(n)
                v[j] = np.nextafter(hi[j], np.inf)
            values.append(v)
        velocity = None if trial % 13 == 0 else values[1]
        effort = None if trial % 17 == 0 else values[2]
        s = Sample(trial, values[0], velocity, effort)
        verdict = envelope.violation(s)
        assert verdict == arrays.violation(s), s
        verdicts.add(verdict)
    assert verdicts == {'', 'out_of_envelope', 'non_finite'}      # every branch was taken


def test_the_prepared_reference_gives_the_same_commands_through_swaps_and_restarts(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The generator's θ_d for the next stamp is made after the command (record_tick); a
    tick finds it ready only for that stamp, configuration and run origin. Through a
    reference change, a law swap, a skipped sample and a restart (stamps going back) the
    commands equal those of a loop that never prepares, and the prepared value served."""
    def drive(loop: ControlLoop) -> list[float]:
        efforts, last = [], 0.0
        stamps = list(range(0, 300)) + list(range(302, 400)) + list(range(50, 200))
        for i, k in enumerate(stamps):
            if i == 120:
                loop.propose({'reference.amplitude': [0.3]})
            if i == 250:
                loop.propose({'law': 'ipid'})
            result = loop.tick(Sample(k * PERIOD_NS, np.array([1e-4 * math.sin(k / 30)]),
                                      np.zeros(1), np.array([last])))
            assert result.effort is not None
            last = float(result.effort[0])
            efforts.append(last)
            loop.record_tick()
        return efforts

    served = []
    real_sample = ReferenceSource.sample

    def counting_sample(self: ReferenceSource, config: Any, stamp_ns: int, sample: Sample
                        ) -> Any:
        served.append(self._ready(config, stamp_ns) is not None)
        return real_sample(self, config, stamp_ns, sample)
    monkeypatch.setattr(ReferenceSource, 'sample', counting_sample)
    prepared = drive(ControlLoop(default_params(**{'reference.generator': 'eq33'}), 1))
    monkeypatch.setattr(ReferenceSource, 'prepare', lambda *args: None)
    fresh = drive(ControlLoop(default_params(**{'reference.generator': 'eq33'}), 1))
    assert prepared == fresh and max(map(abs, fresh)) > 0.0
    taken = served[:len(prepared)]
    # every tick but the first of each run, the swaps and the skip found it ready
    assert taken.count(False) <= 6 and taken.count(True) >= len(prepared) - 6
