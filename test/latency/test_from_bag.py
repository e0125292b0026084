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
    first = int(np.argmax(took_effect))       # ticks before it take its latency (a live run
    took_effect[:first] = True                # starts braked, at its first command)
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
