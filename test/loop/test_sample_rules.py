"""joint_states as joint_state_broadcaster sends them: NaN in the interfaces a joint does not
have. Rejected only in a field the law reads, counted by field; the sample period checked."""

from __future__ import annotations

import numpy as np
import pytest
from support.loop_params import default_params

from tdc_control.loop.control_loop import ControlLoop, Outcome
from tdc_control.loop.envelope import Sample
from tdc_control.loop.health import Level
from tdc_control.ros.raw_cdr.decode import JointStateDecoder
from tdc_control.ros.raw_cdr.encode import JointStateEncoder

L_NS = 1_000_000
NAN = float('nan')


def _loop(n=1, **params):
    events = []
    loop = ControlLoop(default_params(**params), n,
                       log=lambda level, text, key: events.append((level, text, key)))
    return loop, events


def _sample(k, position=0.0, velocity=0.0, effort=0.0, n=1):
    def vector(value):
        return None if value is None else np.full(n, value, dtype=float)
    return Sample(k * L_NS, vector(position), vector(velocity), vector(effort))


@pytest.mark.parametrize('params', [
    {'law': 'tdcim', 'tde_effort': 'commanded'},
    {'law': 'tdcim', 'tde_effort': 'aligned', 'loop_delay': 0.001},
    {'law': 'ipid', 'tde_effort': 'aligned', 'loop_delay': 0.001},
    {'law': 'tdc', 'tde_effort': 'commanded'},
    {'law': 'filtered_tdc', 'tde_effort': 'commanded'},
    {'law': 'tdcim', 'use_measured_effort': False},
])
def test_nan_effort_is_no_rejection_when_the_estimate_does_not_read_it(params):
    loop, _ = _loop(**params)
    outcomes = [loop.tick(_sample(k, position=1e-4 * k, effort=NAN)).outcome
                for k in range(200)]
    assert outcomes == [Outcome.COMMAND] * 200
    assert loop.stats.rejected == {} and loop.stats.non_finite == {}


@pytest.mark.parametrize('law', ['tdcim', 'tdc', 'ipid', 'lqr_integral'])
def test_nan_effort_is_rejected_by_field_when_the_estimate_reads_it(law):
    loop, events = _loop(law=law, tde_effort='measured')
    assert loop.tick(_sample(0)).outcome is Outcome.COMMAND
    result = loop.tick(_sample(1, effort=NAN))
    assert result.outcome is Outcome.REJECTED and result.detail == 'non_finite'
    assert loop.stats.non_finite == {'effort': 1}
    assert loop.diagnostics_values()['non_finite.effort'] == '1'
    assert any('non_finite effort' in text for _, text, _ in events)


@pytest.mark.parametrize('tde_effort', ['commanded', 'measured', 'aligned'])
def test_nan_velocity_is_never_a_rejection(tde_effort):
    loop, _ = _loop(law='tdcim', tde_effort=tde_effort, loop_delay=0.001)
    outcomes = [loop.tick(_sample(k, velocity=NAN)).outcome for k in range(20)]
    assert outcomes == [Outcome.COMMAND] * 20 and loop.stats.non_finite == {}


@pytest.mark.parametrize('tde_effort', ['commanded', 'measured', 'aligned'])
def test_nan_position_is_always_rejected_by_field(tde_effort):
    loop, _ = _loop(law='tdcim', tde_effort=tde_effort, loop_delay=0.001)
    loop.tick(_sample(0))
    assert loop.tick(_sample(1, position=NAN, effort=NAN)).outcome is Outcome.REJECTED
    assert loop.stats.non_finite == {'position': 1}
    assert loop.diagnostics_values()['rejected.non_finite'] == '1'


def test_one_joint_without_effort_interface_among_several():
    loop, _ = _loop(n=2, law='tdcim', tde_effort='aligned', loop_delay=0.001,
                    joints=['joint1', 'joint2'])
    sample = Sample(0, np.zeros(2), np.array([0.0, NAN]), np.array([0.5, NAN]))
    assert loop.tick(sample).outcome is Outcome.COMMAND


def test_an_effort_outside_the_envelope_is_still_refused_when_finite():
    loop, _ = _loop(law='tdcim', tde_effort='commanded', **{'envelope.effort_limit': [10.0]})
    assert loop.tick(_sample(0, effort=50.0)).detail == 'out_of_envelope'
    assert loop.tick(_sample(1, effort=NAN)).outcome is Outcome.COMMAND


def test_the_decoder_passes_nan_for_the_loop_to_judge():
    encoder = JointStateEncoder(['joint1'])
    data = encoder.encode(5 * L_NS, [0.1], [NAN], [NAN])
    assert JointStateDecoder(['joint1']).decode(data) == 'non_finite'
    decoded = JointStateDecoder(['joint1'], finite_only=False).decode(data)
    assert decoded.position.tolist() == [0.1] and np.isnan(decoded.effort).all()
    loop, _ = _loop(law='tdcim', tde_effort='commanded')
    assert loop.tick(Sample(*decoded)).outcome is Outcome.COMMAND


# ------------------------------------------------------------------ the sample period
def _run_stamps(loop, step_ns, seconds, jitter_ns=0, seed=0):
    rng = np.random.default_rng(seed)
    first_report = None
    count = int(seconds * 1e9 / step_ns)
    for k in range(count):
        stamp = k * step_ns + int(rng.integers(-jitter_ns, jitter_ns + 1)) if jitter_ns else (
            k * step_ns)
        before = loop.period_monitor.reported
        loop.tick(Sample(max(stamp, 0), np.zeros(1), np.zeros(1), np.zeros(1)))
        if loop.period_monitor.reported and not before:
            first_report = stamp * 1e-9
    return first_report


def test_a_broadcaster_at_500_hz_is_reported_once_within_a_second():
    loop, events = _loop(law='tdcim')
    detected_at = _run_stamps(loop, 2 * L_NS, 3.0)
    assert detected_at is not None and detected_at < 1.0
    reports = [text for _, text, key in events if key == 'sample_period']
    assert len(reports) == 1 and 'every 2 ms (500 Hz)' in reports[0]
    values = loop.diagnostics_values()
    assert float(values['sample_period_measured_s']) == pytest.approx(0.002)
    assert 'sample_period_mismatch' in values
    assert loop.health().level is Level.WARN


def test_a_mismatch_after_the_stamps_went_back_is_still_found():
    """A restarted simulator's stamps start over, earlier than those seen: the span counts
    from the restart, not from the first stamp of the earlier run."""
    loop, events = _loop(law='tdcim')
    for k in range(2000):                                   # 2 s at L
        loop.tick(Sample(10**12 + k * L_NS, np.zeros(1), np.zeros(1), np.zeros(1)))
    assert not [e for e in events if e[2] == 'sample_period']
    detected_at = _run_stamps(loop, 2 * L_NS, 1.0)          # from stamp 0, at 500 Hz
    assert detected_at is not None and detected_at < 1.0
    assert 'sample_period_mismatch' in loop.diagnostics_values()


@pytest.mark.parametrize('jitter_ns', [0, 300_000])
def test_samples_at_the_period_are_not_reported(jitter_ns):
    loop, events = _loop(law='tdcim')
    _run_stamps(loop, L_NS, 1.5, jitter_ns)
    assert not [e for e in events if e[2] == 'sample_period']
    assert float(loop.diagnostics_values()['sample_period_measured_s']) == pytest.approx(
        0.001, rel=0.05)
    assert 'sample_period_mismatch' not in loop.diagnostics_values()


def test_repeated_stamps_of_a_lockstep_plant_do_not_count_as_a_period():
    loop, events = _loop(law='tdcim')
    for k in range(600):
        for _ in range(2):                  # every state sent twice
            loop.tick(Sample(k * L_NS, np.zeros(1), np.zeros(1), np.zeros(1)))
    assert not [e for e in events if e[2] == 'sample_period']
