"""A recorded run's latencies (latency.from_bag): from the plant's records, late and stale
commands too, and from the efforts where a bag has no records."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from support.loop_validation import (
    CONFIG,
    PERIOD,
)

from tdc_control.latency.model import LatencyModel


def test_latency_from_a_bags_round_trips() -> None:
    """bag:DIR resamples the latencies of a recorded run (seeded). The repository's bag is a
    lockstep run: there each command takes effect at its sample in simulated time, so the
    plant's reported efforts give a latency of 0 on (nearly) every tick."""
    model = LatencyModel.parse(f'bag:{CONFIG.parent / "bags" / "tdcim"}', seed=1)
    trips = np.array(model.samples_s)
    assert trips.size > 1000 and (trips >= 0).all()
    assert model.low_s == 0.0 and np.mean(trips == 0.0) > 0.9
    draws = [model.generator()() for _ in range(50)]
    assert set(draws) <= set(model.samples_s)
    with pytest.raises(ValueError, match='bag'):
        LatencyModel.parse(f'bag:{CONFIG}')


def test_bag_sequence_is_the_plants_record_late_and_stale_commands_too(tmp_path) -> None:
    """A run with a known latency per tick, uniform 0.1–2.5 ms (commands one and two periods
    late, some overtaken by a newer one and dropped), written as a bag: the plant's records
    (/tdc_plant_sim/applied_commands, as the plant node publishes them) give back each
    latency to the nanosecond, a dropped command as never arrived, and the replay is the run.
    """
    from tdc_control.bag.reader import BagReader
    from tdc_control.latency.from_bag import APPLIED_TOPIC
    from tdc_control.latency.model import NEVER_ARRIVED_S
    from tdc_control.sim.bag_output import write_sim_bag
    from tdc_control.sim.configs import load_configs
    from tdc_control.sim.simulate import simulate
    controller, plant = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    known = LatencyModel.parse('uniform:0.0001:0.0025', seed=4)
    run = simulate(controller, plant, 1.0, latency=known)
    write_sim_bag(run, tmp_path / 'bag')
    assert BagReader(str(tmp_path / 'bag')).topics[APPLIED_TOPIC].type == (
        'sensor_msgs/msg/TimeReference')
    draw = known.generator()
    truth = np.array([draw() for _ in range(len(run.time_s))])
    recovered = np.array(LatencyModel.parse(f'bag-sequence:{tmp_path / "bag"}').samples_s)
    assert run.command_applied_s is not None
    took_effect = np.isfinite(run.command_applied_s)[:recovered.size]
    first = int(np.argmax(took_effect))       # ticks before it take its latency (their
    took_effect[:first] = True                # records may be missing: a late recorder)
    truth[:first] = truth[first]
    assert 10 < np.count_nonzero(~took_effect) < 0.5 * recovered.size      # some dropped
    assert np.count_nonzero(truth[:recovered.size][took_effect] > PERIOD) > 0.3 * recovered.size
    assert np.abs(recovered[took_effect] - truth[:recovered.size][took_effect]).max() < 1e-9
    assert (recovered[~took_effect] == NEVER_ARRIVED_S).all()
    again = simulate(controller, plant, 1.0,
                     latency=LatencyModel.parse(f'bag-sequence:{tmp_path / "bag"}'))
    # (the records are in ns: each latency within 0.5 ns of the run's)
    assert np.abs(again.position - run.position).max() < 1e-7
    # tick by tick means at the recorded L: another L is refused, not replayed on the
    # wrong instants
    with pytest.raises(ValueError, match=r'recorded at L = 1 ms, this one has L = 2 ms'):
        simulate({**controller, 'sample_period': 0.002}, {**plant, 'sample_period': 0.002},
                 0.1,
                 latency=LatencyModel.parse(f'bag-sequence:{tmp_path / "bag"}'))


def test_bag_latency_without_the_plants_record_is_read_from_its_efforts(tmp_path) -> None:
    """A run with a known latency per tick (uniform 0.1–0.9 ms), written as a bag without the
    plant's records (another plant, a drive) whose joint_states report the period's mean
    applied effort (as the real-time plant node's do) and whose log times say nothing (all
    equal to the stamps): bag-sequence:DIR gives back each tick's latency, and replaying it
    gives the same run."""
    from tdc_control.bag.reader import BagReader
    from tdc_control.latency.from_bag import APPLIED_TOPIC
    from tdc_control.sim.bag_output import write_sim_bag
    from tdc_control.sim.configs import load_configs
    from tdc_control.sim.simulate import simulate
    controller, plant = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    known = LatencyModel.parse('uniform:0.0001:0.0009', seed=4)
    run = simulate(controller, plant, 1.0, latency=known)
    write_sim_bag(replace(run, command_applied_s=None), tmp_path / 'bag')
    assert APPLIED_TOPIC not in BagReader(str(tmp_path / 'bag')).topics
    draw = known.generator()
    truth = np.array([draw() for _ in range(len(run.time_s))])
    replayed = LatencyModel.parse(f'bag-sequence:{tmp_path / "bag"}')
    recovered = np.array(replayed.samples_s)
    changed = np.abs(np.diff(run.effort[:, 0])) > 1e-6       # ticks 1.. whose τ moved
    ticks = np.flatnonzero(changed[:len(recovered) - 2]) + 1
    assert ticks.size > 0.9 * len(run.time_s)
    assert np.abs(recovered[ticks] - truth[ticks]).max() < 1e-9
    assert abs(replayed.low_s - np.median(truth)) < 2e-5
    again = simulate(controller, plant, 1.0, latency=replayed)
    assert np.abs(again.position - run.position).max() < 1e-6


def test_a_replay_skips_the_samples_the_live_controller_skipped(tmp_path) -> None:
    """The live controller's input keeps only the newest sample: one that fell behind skips
    samples, and its loop re-initialises the law's history on the next (a SKIP). The live
    loop (ControlLoop behind a delay line, its input missing samples 100–101, 250 and 400)
    and ``tdc sim`` with that latency sequence and those ticks skipped are the same run; the
    bag of the run tells which ticks were skipped, and its replay is the run again."""
    from support.loop_params import default_params

    from tdc_control.latency.delay_line import DelayLine
    from tdc_control.loop.control_loop import ControlLoop
    from tdc_control.loop.envelope import Sample
    from tdc_control.sim.bag_output import write_sim_bag
    from tdc_control.sim.configs import load_configs
    from tdc_control.sim.simulate import simulate
    from tdc_plant_sim import build_plant
    controller, plant_config = load_configs(str(CONFIG / 'tdcim.yaml'),
                                            str(CONFIG / 'arm_1dof.yaml'))
    ticks, skipped = 500, (100, 101, 250, 400)
    sequence = tuple(0.0002 + 0.0001 * ((k * 7) % 6) for k in range(ticks))   # 0.2–0.7 ms
    model = LatencyModel('bag_sequence', 0.0005, 0.0007, samples_s=sequence,
                         period_s=PERIOD, unanswered_ticks=skipped)
    replay = simulate(controller, plant_config, ticks * PERIOD, latency=model)

    plant = build_plant(plant_config)
    loop = ControlLoop(default_params(**controller), plant.n_joints)
    line = DelayLine(model, PERIOD, plant)
    reported, live = None, []
    for k in range(ticks):
        m = plant.measure()
        live.append(m.position.copy())
        effort = m.effort if reported is None else reported
        answer = None
        if k not in skipped:
            answer = loop.tick(Sample(k * 1_000_000, m.position, m.velocity, effort)).effort
            assert answer is not None
        reported = line.step(answer)
    assert loop.stats.skipped == 3
    np.testing.assert_allclose(replay.position, np.array(live), rtol=0, atol=1e-12)
    assert replay.answered is not None
    assert list(np.flatnonzero(~replay.answered)) == list(skipped)
    # the skips matter: the same latencies with every sample answered are another run
    every = simulate(controller, plant_config, ticks * PERIOD,
                     latency=LatencyModel('bag_sequence', 0.0005, 0.0007, samples_s=sequence,
                                          period_s=PERIOD))
    assert np.abs(every.position - replay.position).max() > 1e-6

    write_sim_bag(replay, tmp_path / 'bag')
    again = LatencyModel.parse(f'bag-sequence:{tmp_path / "bag"}')
    assert again.unanswered_ticks == skipped
    rerun = simulate(controller, plant_config, ticks * PERIOD, latency=again)
    assert np.abs(rerun.position - replay.position).max() < 1e-7
