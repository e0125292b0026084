"""ControlLoop in-process (no DDS): every branch of the supervisor, the configuration swap,
the reference sources and the health report, with a fake wall clock."""

from __future__ import annotations

import logging
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from support.loop_params import (
    PERIOD_NS,
    default_params,
    make_loop,
    run,
    sample,
)

from tdc_control.loop.control_loop import ControlLoop, Outcome
from tdc_control.loop.envelope import JointMap, Rejected, Sample
from tdc_control.loop.health import Level, silent
from tdc_control.loop.stats import TickCounters
from tdc_control.loop.supervisor import LoopState, Supervisor, Transition
from tdc_control.reference.stream import make_knot
from tdc_control.reference.trajectory import (
    Rejection,
    Started,
    Trajectory,
    TrajectoryOptions,
    TrajectoryPoint,
)
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import simulate
from tdc_plant_sim import build_plant

CONFIG = Path(__file__).resolve().parents[2] / 'config'


# ---------------------------------------------------------------------- the plain run
@pytest.mark.parametrize('controller, plant', [('tdcim.yaml', 'arm_1dof.yaml'),
                                               ('filtered_tdc.yaml', 'azimuth_stage.yaml')])
def test_loop_on_the_plant_reproduces_tdc_sim_bit_for_bit(controller: str, plant: str
                                                          ) -> None:
    c, p = load_configs(str(CONFIG / controller), str(CONFIG / plant))
    offline = simulate(c, p, 0.5)
    model = build_plant(p)
    loop = ControlLoop(default_params(**c), model.n_joints)
    efforts = []
    for k in range(len(offline.time_s)):
        m = model.measure()
        result = loop.tick(Sample(k * PERIOD_NS, m.position, m.velocity, m.effort))
        assert result.effort is not None
        efforts.append(result.effort)
        model.step(result.effort, 1e-3)
    np.testing.assert_array_equal(np.array(efforts), offline.effort)
    assert np.abs(offline.effort).max() > 0.5                 # not a trivial run
    assert loop.stats.ticks == len(offline.time_s) and loop.state is LoopState.RUNNING


def test_waiting_until_the_first_sample_then_running() -> None:
    loop, clock, _ = make_loop()
    assert loop.state is LoopState.WAITING
    assert loop.check_timeout() is False            # nothing to time out before a start
    health = loop.health()
    assert (health.level, health.message) == (Level.WARN, 'waiting for joint_states')
    result = loop.tick(sample(0, 0.0, 0.0, 5.0))
    assert result.outcome is Outcome.COMMAND and result.effort is not None
    assert np.isfinite(result.effort).all()
    assert loop.state is LoopState.RUNNING
    health = loop.health()
    assert (health.level, health.message) == (Level.OK, 'running')
    assert health.values['state'] == 'running' and health.values['ticks'] == '1'


# ---------------------------------------------------------------------- supervisor
@pytest.mark.parametrize('state, last, stamp, gap, expected', [
    (LoopState.WAITING, 5, 6, 0, Transition.START),
    (LoopState.RUNNING, None, 6, 0, Transition.START),
    (LoopState.RUNNING, 5, 4, 0, Transition.RESTART),
    (LoopState.RUNNING, 5, 16, 10, Transition.GAP),
    (LoopState.RUNNING, 5, 15, 10, Transition.SKIP),      # exactly the gap: not above it
    (LoopState.RUNNING, 5, 200, 0, Transition.SKIP),      # gap check disabled
    (LoopState.RUNNING, 5, 7, 10, Transition.SKIP),       # 2 periods > 1.5·L
    (LoopState.RUNNING, 5, 6, 10, Transition.CONTINUE),
    (LoopState.FAULT, 5, 6, 10, Transition.RECOVER),
    (LoopState.FAULT, 5, 16, 10, Transition.GAP),
])
def test_supervisor_classifies_each_stamp_step(state: LoopState, last: int | None,
                                               stamp: int, gap: int,
                                               expected: Transition) -> None:
    supervisor = Supervisor(TickCounters(), silent)
    supervisor.state, supervisor.last_ns = state, last
    assert supervisor.classify(stamp, 1, gap) is expected


def test_repeated_stamp_is_answered_again_without_a_second_law_step() -> None:
    loop, clock, _ = make_loop()
    reference_loop, reference_clock, _ = make_loop()
    first = run(loop, clock, range(5))
    history = loop.law.history()
    again = loop.tick(sample(4, 0.0, 0.0, 123.0))      # same stamp, other content
    assert again.outcome is Outcome.REPEAT and again.effort is not None
    np.testing.assert_array_equal(again.effort, first[-1])
    after = loop.law.history()
    np.testing.assert_array_equal(after.position_prev, history.position_prev)
    np.testing.assert_array_equal(after.effort_prev, history.effort_prev)
    assert (loop.stats.ticks, loop.stats.repeats) == (5, 1)
    # and the run goes on exactly as one that never saw the repeat
    np.testing.assert_array_equal(run(loop, clock, range(5, 10), last=float(first[-1][0])),
                                  run(reference_loop, reference_clock, range(10))[5:])


def test_rejected_samples_give_nothing_are_counted_and_warned_once() -> None:
    loop, clock, events = make_loop()
    first = loop.tick(Rejected(0, 'missing_joint'))
    assert first.effort is None and first.outcome is Outcome.REJECTED
    assert first.detail == 'missing_joint'
    assert loop.state is LoopState.WAITING           # a bad sample does not start the law
    run(loop, clock, range(3))
    assert loop.tick(Rejected(3 * PERIOD_NS, 'non_finite')).effort is None
    assert loop.tick(Rejected(3 * PERIOD_NS, 'non_finite')).effort is None
    assert loop.stats.rejected == {'missing_joint': 1, 'non_finite': 2}
    health = loop.health()
    assert (health.level, health.message) == (Level.WARN, 'samples rejected')
    assert health.values['rejected_samples'] == '3'
    assert health.values['rejected.non_finite'] == '2'
    assert loop.health().level is Level.OK          # WARN once per new rejection
    assert all(key == 'rejected' for _, text, key in events.said if 'rejected' in text)
    run(loop, clock, range(4, 6))                   # the loop goes on (4: a skipped sample)
    assert loop.stats.skipped == 1


def test_a_rejected_sample_at_the_answered_stamp_is_a_repeat() -> None:
    loop, clock, _ = make_loop()
    efforts = run(loop, clock, range(3))
    again = loop.tick(Rejected(2 * PERIOD_NS, 'non_finite'))
    assert again.outcome is Outcome.REPEAT
    np.testing.assert_array_equal(again.effort, efforts[-1])


def test_skipped_samples_reinitialise_the_history_without_a_fault() -> None:
    loop, clock, events = make_loop()
    run(loop, clock, range(10))
    velocity = 0.25
    result = loop.tick(sample(13, 0.5, velocity, 1.0))   # 3 periods: two samples missed
    assert result.outcome is Outcome.COMMAND
    assert loop.stats.skipped == 1 and loop.stats.faults == {}
    assert loop.state is LoopState.RUNNING
    # after the step θ(k−1) is the resumed sample, θ(k−2) the history made up for it
    history = loop.law.history()
    np.testing.assert_array_equal(history.position_prev, [0.5])
    np.testing.assert_allclose(history.position_prev2, [0.5 - velocity * 1e-3], rtol=0,
                               atol=1e-15)
    assert not events.texts(logging.ERROR)


def test_stamp_gap_faults_reinitialises_and_resumes() -> None:
    loop, clock, events = make_loop(max_stamp_gap=0.05)
    before = run(loop, clock, range(40))
    steps = np.abs(np.diff(before, axis=0)).max()
    after = run(loop, clock, range(1040, 1045), last=float(before[-1][0]))   # 1 s missing
    assert loop.stats.faults == {'stamp_gap': 1}
    assert loop.state is LoopState.RUNNING               # the resumed sample clears it
    jumps = np.abs(np.diff(np.vstack([before[-1:], after]), axis=0)).max()
    assert jumps <= 3.0 * steps + 1e-9, (jumps, steps)
    errors = events.texts(logging.ERROR)
    assert errors == ['fault: stamp gap of 1.001 s']
    assert 'samples resumed after fault (stamp gap of 1.001 s)' in events.texts(logging.INFO)
    health = loop.health()                               # latched until reported
    assert health.level is Level.ERROR and health.message == 'fault: stamp gap of 1.001 s'
    assert health.values['fault.stamp_gap'] == '1'
    assert health.values['last_fault'] == 'stamp gap of 1.001 s'
    assert loop.health().level is Level.OK


def test_with_the_gap_check_disabled_a_long_step_is_a_skip() -> None:
    """max_stamp_gap = 0: the same 1 s step re-initialises the history but is no fault."""
    loop, clock, _ = make_loop(max_stamp_gap=0.0)
    run(loop, clock, range(40))
    run(loop, clock, range(1040, 1045))
    assert loop.stats.faults == {} and loop.stats.skipped == 1


def test_stamp_going_back_resets_as_at_start_up() -> None:
    loop, clock, events = make_loop()
    fresh, fresh_clock, _ = make_loop()
    run(loop, clock, range(50), base_ns=10 * 10**9)
    restarted = run(loop, clock, range(20))              # a simulator restart at t = 0
    assert loop.stats.resets == 1 and loop.stats.faults == {}
    np.testing.assert_array_equal(restarted, run(fresh, fresh_clock, range(20)))
    loop.record_tick()                    # the last command's statistics (the node's call)
    assert loop.stats.run.ticks == 20                    # run statistics restart too
    assert any('stamp went back 10.049 s' in text for text in events.texts(logging.WARNING))


def test_state_timeout_is_a_fault_until_samples_resume() -> None:
    loop, clock, events = make_loop()
    run(loop, clock, range(5))
    clock.now += 0.29
    assert loop.check_timeout() is False and loop.state is LoopState.RUNNING
    clock.now += 0.02
    assert loop.check_timeout() is True                  # entered now: report at once
    assert loop.state is LoopState.FAULT
    assert loop.check_timeout() is False                 # already in it
    assert loop.stats.faults == {'state_timeout': 1}
    health = loop.health()
    assert health.level is Level.ERROR and health.values['state'] == 'fault'
    assert health.values['last_fault'] == 'no joint_states for 0.3 s'
    assert loop.health().level is Level.ERROR            # still in it
    # samples resume with the next stamp: no gap, the history is valid, running again
    run(loop, clock, range(5, 8))
    assert loop.state is LoopState.RUNNING and loop.stats.skipped == 0
    assert loop.health().level is Level.ERROR            # the fault since the last report
    assert loop.health().level is Level.OK
    assert events.texts(logging.ERROR) == ['fault: no joint_states for 0.3 s']


def test_non_finite_effort_is_a_fault_and_the_law_restarts(monkeypatch: pytest.MonkeyPatch
                                                           ) -> None:
    loop, clock, _ = make_loop()
    run(loop, clock, range(5))
    monkeypatch.setattr(loop.law, 'step', lambda *args: np.array([math.nan]))
    result = loop.tick(sample(5))          # a law that does not check its own output
    monkeypatch.undo()
    assert result.effort is None and result.outcome is Outcome.FAULT
    assert loop.state is LoopState.FAULT and loop.stats.faults == {'non_finite_effort': 1}
    assert loop.stats.ticks == 5
    recovered = loop.tick(sample(6, 0.0, 0.0, 0.0))
    assert recovered.effort is not None and np.isfinite(recovered.effort).all()
    assert loop.state is LoopState.RUNNING


def test_law_error_is_counted_and_gives_no_effort(monkeypatch: pytest.MonkeyPatch) -> None:
    """A law that refuses a step (ValueError) is counted in error.law_error."""
    loop, clock, events = make_loop()
    run(loop, clock, range(2))

    def refuse(*args: Any) -> np.ndarray:
        raise ValueError('theta: array([1e+308]) gives a non-finite step')
    monkeypatch.setattr(loop.law, 'step', refuse)
    result = loop.tick(sample(2))
    monkeypatch.undo()
    assert result.effort is None and result.outcome is Outcome.LAW_ERROR
    assert 'non-finite' in result.detail
    assert loop.stats.errors == {'law_error': 1} and loop.stats.rejected == {}
    assert events.texts(logging.ERROR) == [f'tick failed (law_error): {result.detail}']
    assert loop.tick(sample(3)).effort is not None


# ---------------------------------------------------------------------- configuration
def test_propose_checks_everything_and_queues_for_the_next_tick() -> None:
    loop, clock, events = make_loop()
    run(loop, clock, range(5))
    with pytest.raises(ValueError, match='k_p'):
        loop.propose({'k_p': [-1.0]})
    with pytest.raises(ValueError, match='no_such_law'):
        loop.propose({'law': 'no_such_law'})
    law = loop.law
    loop.propose({'k_p': [150.0]})
    loop.propose({'law': 'ipid'})               # on top of the pending one: both apply
    assert loop.law is law and loop.stats.configs_applied == 0
    run(loop, clock, range(5, 6))
    assert loop.law.name == 'ipid' and loop.stats.configs_applied == 1
    assert loop.config.params['k_p'] == [150.0]
    assert any(text.startswith('configuration applied at stamp 0.005000000 s: k_p, law')
               for text in events.texts(logging.INFO))


def on_the_arm(changes: dict[int, dict[str, Any]], ticks: int) -> np.ndarray:
    """Efforts of the loop on the 1-DOF arm, proposing ``changes[k]`` before tick k."""
    c, p = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    model, loop = build_plant(p), ControlLoop(default_params(**c), 1)
    efforts = []
    for k in range(ticks):
        if k in changes:
            loop.propose(changes[k])
        m = model.measure()
        result = loop.tick(Sample(k * PERIOD_NS, m.position, m.velocity, m.effort))
        assert result.effort is not None
        efforts.append(result.effort)
        model.step(result.effort, 1e-3)
    return np.array(efforts)


def test_law_swap_is_bumpless() -> None:
    """TDCIM → iPID (Table-1 gains from the same M̄, K_D, K_P) changes nothing (shared
    Σe*); new gains: no effort step beyond 3× the run's own (the DDS test's criterion)."""
    plain = on_the_arm({}, 600)
    swapped = on_the_arm({200: {'law': 'ipid'}}, 400)
    np.testing.assert_allclose(swapped, plain[:400], rtol=0, atol=1e-9)
    effort = on_the_arm({300: {'k_p': [150.0], 'k_d': [25.0]}}, 600)
    steps = np.abs(np.diff(effort, axis=0))[:, 0]
    assert steps[299] <= 3.0 * steps[199:299].max(), steps[299]
    assert np.abs(effort[300:] - plain[300:]).max() > 1e-3      # the new gains act


def test_swap_before_the_start_does_not_restore_a_history() -> None:
    loop, clock, _ = make_loop()
    loop.propose({'law': 'tdc'})
    fresh, fresh_clock, _ = make_loop(law='tdc')
    np.testing.assert_array_equal(run(loop, clock, range(10)),
                                  run(fresh, fresh_clock, range(10)))


def test_reference_timeout_change_reaches_the_stream() -> None:
    loop, clock, _ = make_loop(**{'reference.mode': 'topic'})
    loop.propose({'reference.timeout': 2.5})
    run(loop, clock, range(1))
    assert loop.reference.stream.timeout == 2.5


# ---------------------------------------------------------------------- references
def test_topic_reference_is_interpolated_at_the_tick_and_held_when_stale() -> None:
    loop, clock, _ = make_loop(**{'reference.mode': 'topic', 'reference.timeout': 0.002})
    held = loop.tick(sample(0, 0.1))                     # no knot yet: hold the position
    assert held.effort is not None
    assert loop.stats.reference == {'empty': 2}          # θ_d(k−1) and θ_d(k)
    loop.add_reference(make_knot(0.0, 1, [0.0]))
    loop.add_reference(make_knot(0.010, 1, [1.0]))
    loop.tick(sample(5, 0.1))
    np.testing.assert_allclose(loop.law.internals.reference, [0.5], rtol=0, atol=1e-12)
    loop.tick(sample(15, 0.1))                           # 5 ms after the last knot: stale
    assert loop.stats.reference['stale'] == 3            # θ_d(k−2), θ_d(k−1) of the skip, θ_d(k)
    np.testing.assert_array_equal(loop.law.internals.reference, [1.0])
    loop.count_reference('rejected')
    assert loop.health().values['reference.rejected'] == '1'


def one_joint_trajectory(*points: tuple[int, float], stamp_ns: int = 0) -> Trajectory:
    """A trajectory of ``joint1``: (time_from_start ns, position rad) points."""
    return Trajectory(('joint1',), tuple(TrajectoryPoint(t, (p,)) for t, p in points), stamp_ns)


def test_trajectory_starts_at_the_next_tick_from_the_measured_state() -> None:
    loop, clock, events = make_loop(**{'reference.mode': 'trajectory'})
    loop.tick(sample(0, 0.2))                            # start-up: hold the position
    np.testing.assert_array_equal(loop.law.internals.reference, [0.2])
    assert loop.stats.reference == {}
    # checked at the last tick's stamp, started at the next: a line from (1 ms, 0.2 rad) to
    # the point at 1 ms + 4 ms (no velocities: linear, as JTC)
    assert loop.receive_trajectory(one_joint_trajectory((4 * PERIOD_NS, 1.2))) is None
    assert loop.stats.reference == {}
    loop.tick(sample(1, 0.2))
    assert loop.stats.reference == {'trajectories': 1}
    np.testing.assert_allclose(loop.law.internals.reference, [0.2], rtol=0, atol=1e-12)
    loop.tick(sample(3, 0.2))
    np.testing.assert_allclose(loop.law.internals.reference, [0.7], rtol=0, atol=1e-12)
    loop.tick(sample(6, 0.2))                            # after its last point: held there
    np.testing.assert_array_equal(loop.law.internals.reference, [1.2])
    assert events.texts(logging.WARNING) == []


def test_a_refused_trajectory_is_counted_by_reason_and_the_previous_goes_on() -> None:
    loop, clock, events = make_loop(**{'reference.mode': 'trajectory'})
    loop.tick(sample(0, 0.2))
    loop.receive_trajectory(one_joint_trajectory((4 * PERIOD_NS, 1.2)))
    loop.tick(sample(1, 0.2))
    loop.tick(sample(3, 0.2))
    # stamped 1 ms, over at 2 ms: before the last answered stamp (3 ms), so JTC refuses it
    rejection = loop.receive_trajectory(one_joint_trajectory((PERIOD_NS, -1.0),
                                                             stamp_ns=PERIOD_NS))
    assert rejection is not None and rejection.reason == 'ended_in_past'
    loop.tick(sample(4, 0.2))
    np.testing.assert_allclose(loop.law.internals.reference, [0.95], rtol=0, atol=1e-12)
    values = loop.health().values
    assert values['reference.trajectory_rejected'] == '1'
    assert values['reference.trajectory_rejected.ended_in_past'] == '1'
    assert values['reference.trajectories'] == '1'
    assert events.texts(logging.WARNING) == [
        f'~/joint_trajectory rejected (ended_in_past): {rejection.message}; the previous '
        'trajectory goes on']
    # one naming a joint the loop does not control
    unknown = Trajectory(('elbow',), (TrajectoryPoint(PERIOD_NS, (0.0,)),))
    assert loop.receive_trajectory(unknown) == Rejection(
        'unknown_joint', "joint_trajectory.joint_names: ['elbow'] not controller joints "
        "['joint1']")
    assert loop.stats.reference['trajectory_rejected'] == 2


def test_a_trajectory_received_before_the_first_tick_starts_at_it() -> None:
    loop, clock, _ = make_loop(**{'reference.mode': 'trajectory'})
    assert loop.receive_trajectory(one_joint_trajectory((2 * PERIOD_NS, 1.0))) is None
    loop.tick(sample(0, 0.4))
    assert loop.stats.reference == {'trajectories': 1}
    np.testing.assert_array_equal(loop.law.internals.reference, [0.4])
    loop.tick(sample(1, 0.4))
    np.testing.assert_allclose(loop.law.internals.reference, [0.7], rtol=0, atol=1e-12)


def test_a_trajectory_joined_after_its_first_point_is_reported() -> None:
    loop, clock, events = make_loop(**{'reference.mode': 'trajectory'})
    loop.tick(sample(0, 0.0))
    loop.tick(sample(1, 0.0))
    # stamped 0.5 ms, first point at 1.5 ms: past when it starts at the tick of 2 ms
    loop.receive_trajectory(one_joint_trajectory((PERIOD_NS, 1.0), (9 * PERIOD_NS, 1.0),
                                                 stamp_ns=PERIOD_NS // 2))
    loop.tick(sample(2, 0.0))
    np.testing.assert_array_equal(loop.law.internals.reference, [1.0])   # the step, as JTC
    assert loop.stats.reference['trajectory_joined_late'] == 1
    assert events.texts(logging.WARNING) == [
        "~/joint_trajectory started 0.0005 s after its first point's time: θ_d joins it there "
        '(a step, as joint_trajectory_controller)']


def test_trajectory_options_follow_the_configuration() -> None:
    loop, clock, _ = make_loop(**{'reference.mode': 'trajectory'})
    loop.tick(sample(0, 0.0))
    moving_end = Trajectory(('joint1',), (TrajectoryPoint(PERIOD_NS, (1.0,), (0.5,)),))
    rejection = loop.receive_trajectory(moving_end)
    assert rejection is not None and rejection.reason == 'nonzero_end_velocity'
    loop.propose({'allow_nonzero_velocity_at_trajectory_end': True,
                  'sample_period': 0.002})
    assert loop.receive_trajectory(moving_end) is not None       # at the next tick only
    loop.tick(sample(1, 0.0))
    assert loop.reference.trajectory.options == TrajectoryOptions(
        allow_nonzero_velocity_at_trajectory_end=True)
    assert loop.reference.trajectory.update_period_ns == 2 * PERIOD_NS
    assert loop.receive_trajectory(moving_end) is None


def test_a_trajectory_received_while_one_starts_is_kept(monkeypatch: pytest.MonkeyPatch
                                                       ) -> None:
    """The received trajectory is taken before it is started: one received meanwhile (n1's
    race: the node's callbacks and ticks are serialised by a lock, but the order inside a
    start must not lose it) starts at the next tick."""
    loop, clock, _ = make_loop(**{'reference.mode': 'trajectory'})
    loop.tick(sample(0, 0.0))
    trajectory = loop.reference.trajectory
    start = trajectory._start

    def start_while_another_arrives(*args: Any) -> Started:
        monkeypatch.setattr(trajectory, '_start', start)   # once
        assert loop.receive_trajectory(one_joint_trajectory((0, -1.0))) is None
        return start(*args)
    monkeypatch.setattr(trajectory, '_start', start_while_another_arrives)
    loop.receive_trajectory(one_joint_trajectory((0, 1.0)))   # a first point at 0: at once
    loop.tick(sample(1))
    np.testing.assert_array_equal(loop.law.internals.reference, [1.0])
    loop.tick(sample(2))
    np.testing.assert_array_equal(loop.law.internals.reference, [-1.0])
    assert loop.stats.reference['trajectories'] == 2


# ---------------------------------------------------------------------- statistics
def test_health_reports_the_run_and_the_timing_window() -> None:
    loop, clock, _ = make_loop()
    run(loop, clock, range(20))
    values = loop.health().values
    assert values['run_ticks'] == '20' and float(values['run_rms_error_rad']) >= 0.0
    assert math.isclose(float(values['tick_rate_hz']), 1000.0, rel_tol=1e-6)
    assert float(values['period_jitter_ms']) < 1e-6
    assert 'tick_rate_hz' not in loop.health().values       # a new window
    assert values['law'] == 'tdcim' and values['reference_mode'] == 'generator'


def test_joint_map_matches_by_name_and_explains_failures() -> None:
    joints = JointMap(('a', 'b'))
    index, error = joints.lookup(['x', 'b', 'a'])
    assert error == '' and index is not None and list(index) == [2, 1]
    assert joints.lookup(['a', 'a', 'b']) == (None, 'duplicate_names')
    assert joints.lookup(['a']) == (None, 'missing_joint')


def test_staged_changes_reach_the_law_together_at_commit() -> None:
    loop, clock, events = make_loop()
    run(loop, clock, range(3))
    loop.stage({'law': 'filtered_tdc'})
    loop.stage({'b_hat': [2.0]})                 # checked on top of the staged law
    run(loop, clock, range(3, 4))
    assert loop.law.name == 'tdcim' and loop.stats.configs_applied == 0   # not committed
    loop.commit()
    loop.commit()                                # nothing more staged: no second change
    run(loop, clock, range(4, 6))
    assert loop.law.name == 'filtered_tdc' and loop.stats.configs_applied == 1
    assert loop.config.params['b_hat'] == [2.0]
    with pytest.raises(ValueError, match='b_hat'):
        loop.stage({'b_hat': [-1.0]})
    loop.commit()
    run(loop, clock, range(6, 7))
    assert loop.stats.configs_applied == 1       # a rejected change stages nothing


def test_supervisor_takes_a_gap_or_skip_after_activate_as_activate_once() -> None:
    stats = TickCounters()
    supervisor = Supervisor(stats, silent)
    supervisor.activate(5.0)                      # before any sample: starts as at start-up
    assert not supervisor.activating and supervisor.last_wall is None
    supervisor.state, supervisor.last_ns = LoopState.RUNNING, 5
    supervisor.accepted(1.0)
    supervisor.accepted(1.25)
    assert stats.periods.count == 1 and supervisor.last_wall == 1.25
    supervisor.unaccepted = 3
    supervisor.activate(9.0)                      # the timeout clock starts now
    assert supervisor.activating and supervisor.last_wall == 9.0 and supervisor.unaccepted == 0
    assert supervisor.transition(16, 1, 10) is Transition.ACTIVATE     # a gap, once
    assert supervisor.transition(16, 1, 10) is Transition.GAP
    supervisor.activate(9.5)
    assert supervisor.transition(6, 1, 10) is Transition.CONTINUE      # stamps that continue
    assert not supervisor.activating
