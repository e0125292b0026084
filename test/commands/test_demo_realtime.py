"""``tdc demo --realtime``: the wall-clock loop after the lockstep one, both recorded and
plotted, the plant's answered fraction and round trips printed."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import pytest

from tdc_control.bag.reader import BagReader
from tdc_control.commands.demo_realtime import parse_plant_summary, realtime_overrides
from tdc_control.interface import APPLIED_COMMANDS_TOPIC
from tdc_control.latency.from_bag import bag_round_trips
from tdc_control.ros.processes import executable

REPO = Path(__file__).resolve().parents[2]
DONE = ('[INFO] [1.0] [tdc_plant_sim]: done: 2000 periods (2 s), answered 1853/1997 '
        '(92.79 %), republished 0, final position [-0.09], tick_late_p50_us 57, '
        'tick_late_p99_us 231, tick_late_max_us 5.2e+04, answer_p50_us 366, answer_p99_us '
        '921, answer_max_us 2524')


def test_plant_summary_is_read_from_its_final_log_line() -> None:
    figures = parse_plant_summary('[INFO] starting\n' + DONE + '\n')
    assert (figures.periods, figures.answered, figures.states) == (2000, 1853, 1997)
    assert (figures.answer_p50_us, figures.answer_p99_us, figures.answer_max_us) == (
        366.0, 921.0, 2524.0)
    assert figures.answered_fraction == pytest.approx(1853 / 1997)
    with pytest.raises(ValueError, match='done: .* answered'):
        parse_plant_summary('[INFO] model arm_1dof (joint1), realtime\n')   # killed early


def test_realtime_settings_keep_the_nodes_apart() -> None:
    controller, plant = realtime_overrides()
    assert controller['cpu_dma_latency'] == plant['cpu_dma_latency'] == 0
    assert controller['thread_priority'] > 0
    if 'cpu_affinity' in controller:
        assert set(controller['cpu_affinity']).isdisjoint(plant['cpu_affinity'])


@pytest.mark.ros
def test_demo_realtime_runs_records_and_plots_both(ros_env: dict[str, str],
                                                  tmp_path: Path) -> None:
    done = subprocess.run([executable('tdc'), 'demo', '--duration', '1', '--realtime',
                           '--bag', str(tmp_path / 'run'), '--plot', str(tmp_path / 'p.png')],
                          env=ros_env, cwd=REPO, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stdout + done.stderr
    out = done.stdout
    assert 'max |Δτ| live − in-process: 0\n' in out                  # lockstep as before
    answered = re.search(r'answered before next tick +all \(waits\) (\d+)/(\d+)', out)
    assert answered is not None, out
    assert 0 < int(answered.group(1)) <= int(answered.group(2)) <= 1000
    timing = re.search(
        r'state → command \[µs\] +- p50 ([0-9.e+]+), p99 ([0-9.e+]+), max ([0-9.e+]+)', out)
    assert timing is not None, out
    p50, p99, peak = map(float, timing.groups())
    assert 0 < p50 <= p99 <= peak
    # the samples the controller answered (fewer where it fell behind and skipped ahead)
    samples = re.search(r'samples answered +1000 +(\d+)\n', out)
    assert samples is not None and 500 < int(samples.group(1)) <= 1000, out
    for bag in ('run', 'run_realtime'):
        assert (tmp_path / bag / 'metadata.yaml').exists()
    # the real-time bag holds the plant's record of when each command took effect (the
    # latencies a replay needs); lockstep, where each one takes effect at its sample, none
    assert APPLIED_COMMANDS_TOPIC in BagReader(str(tmp_path / 'run_realtime')).topics
    assert APPLIED_COMMANDS_TOPIC not in BagReader(str(tmp_path / 'run')).topics
    delays = bag_round_trips(str(tmp_path / 'run_realtime'))
    assert delays.size > 500 and (delays > 0).all()
    # the real-time run's RMS (the second table's, after the lockstep one) and its replay
    live_rms = re.findall(r'RMS error \[rad\] +\S+ +(\S+)\n', out)[-1]
    replay_rms = re.search(r'RMS error, replayed \[rad\] +- +(\S+) \(tdc sim --latency '
                           r'bag-sequence:', out)
    assert replay_rms is not None, out
    # (the replay has the run's latencies, skipped samples and watchdog trips tick by tick,
    # its RMS over the samples the controller answered as the live one's: the same run but
    # for the float rounding of the records' nanoseconds; measured within 0.05 % on a loaded
    # host, watchdog trips included)
    assert abs(float(replay_rms.group(1)) / float(live_rms) - 1.0) <= 0.05, out
    assert (tmp_path / 'p.png').stat().st_size > 10_000
    assert 'plot (lockstep, real time, in-process)' in out
