"""The live loop's latency, recorded and replayed: real-time runs over DDS.

tdc_plant_sim in ``mode: realtime`` at 1 kHz with tdc_controller (config/tdcim.yaml on
config/arm_1dof.yaml, the real-time settings of test_ros_realtime), recorded by ``tdc bag
record``, at M̄ = 0.3, at the paper's M̄ = 0.5 and at M̄ = 0.7 (beyond the loop's edge even
without latency, M̄/M < 0.6253: it chatters on any host). The bag's latency must be the
plant's (:func:`tdc_control.latency.from_bag.bag_delays`: the plant's records on
/tdc_plant_sim/applied_commands, which must agree with what its reported efforts resolve), a
replay with ``latency = bag-sequence:<bag>`` must give each run's live RMS error within 25 %,
chattering or not, and ``tdc analyze --latency bag:<bag>`` (the mean of those latencies) must
predict which M̄ chatters.

Why the bag's latency comes from the plant and not from the recorder's log times: the plant
samples at its tick, then steps its model and publishes (~0.15 ms here), and the recorder
sees both topics through its own wake-ups. Measured here (M̄ = 0.3, 4 s): the log times gave
a median 0.19 ms, the plant's own state → command timer 0.33 ms, the latency it applied from
its tick 0.47 ms; a replay with the log times at M̄ = 0.5 ran like lockstep (0.27× the live
RMS) where the live loop chattered. Why the plant's records and not only its efforts: the
efforts resolve a command that takes effect within its own period exactly, but a later one
only approximately; replays by the efforts gave 0.38–1.07× a chattering run's live RMS (0.70×
in runs with 13 % of the commands late), by the records 0.98–1.07× (9 runs, 0.5 and 0.7).
"""

from __future__ import annotations

import re
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
from support.cli import run_analyze
from support.live_load import kill, start_recorder, stop, wait_recording
from support.ros import CONFIG, Processes
from support.ros_env import isolated_ros_env

from tdc_control import interface
from tdc_control.bag.cdr import deserialize
from tdc_control.bag.reader import BagReader
from tdc_control.bag.series import controller_state_series
from tdc_control.commands.demo_realtime import WATCHDOG_TRIP, answered_rms
from tdc_control.latency.from_bag import bag_delays, bag_round_trips
from tdc_control.latency.model import LatencyModel
from tdc_control.ros.stamps import stamp_to_ns
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import SimResult, simulate

pytestmark = pytest.mark.ros

DURATION_S = 4.0
PERIOD_S = 0.001
STATE_TOPIC = '/tdc_controller/controller_state'
TOPICS = ('/joint_states', '/effort_commands', STATE_TOPIC, '/diagnostics',
          interface.APPLIED_COMMANDS_TOPIC)
NO_IDLE = {'cpu_dma_latency': 0}
PLANT = {'mode': 'realtime', 'command_timeout': 0.1, 'duration': DURATION_S,
         'wait_for_subscribers': 2,                      # the controller and the recorder
         'thread_priority': 50, 'cpu_affinity': [0], **NO_IDLE}
CONTROLLER = {'thread_priority': 50, 'cpu_affinity': [1], **NO_IDLE}
PAPER_M_BAR, SAFE_M_BAR = 0.5, 0.3
CHATTERING_M_BAR = 0.7                 # beyond the zero-latency edge, 0.6253 (config/tdcim.yaml)
# a replay of a run with its own latencies: the live RMS error within this fraction
REPLAY_RMS_TOLERANCE = 0.25
# |latency / critical latency − 1| within which a run is at the edge (measured: +0.6 % to
# +3.4 % chattered mildly or tracked; +5.6 %, a fresh-clone CI run: tracked, RMS < 1.25×
# lockstep, with a faint 106 Hz ripple where 111 Hz was predicted)
EDGE_BAND = 0.10
# Below the critical latency the edge reaches further: the mean latency is the latencies'
# first-order model, and their spread, which it leaves out, takes stability margin away (it
# does not add any). Measured on this VM with nothing else running (the hypervisor's steal
# only): an M̄ = 0.3 run at a mean 0.58 ms (−11 %; 11 % of its commands later than their
# period, p99 2.2 ms) chattered at 72 Hz, others at 0.585 and 0.604 ms (−10 %, −7.5 %; 8–9 %
# late) tracked as in lockstep.
STABLE_SIDE_EDGE_BAND = 0.20
# A loop that chatters: RMS error this many times the lockstep run's or more (measured live
# at M̄ = 0.5: 2.7–6.5×; at 0.3: 1.00× in three runs, 1.26–1.52× in three on a loaded host)
CHATTER_RMS_RATIO = 1.25

RECORD_ATTEMPTS = 3


@dataclass
class LiveRun:
    m_bar: float
    bag: Path
    plant_log: str
    rms_rad: float
    ticks: int
    effort: np.ndarray

    def answered(self) -> tuple[int, int]:
        """(states answered before the next one, states sent), from the plant's log."""
        done = re.search(r'answered (\d+)/(\d+)', self.plant_log)
        assert done is not None, self.plant_log
        return int(done.group(1)), int(done.group(2))

    def braked(self) -> bool:
        return WATCHDOG_TRIP in self.plant_log

    def check_replayable(self) -> None:
        """No command timeout: the drive's watchdog braking the arm after a controller stall
        of 0.1 s (a loaded 2-core host gives one now and then) is an event no latency model
        replays. Late commands are not refused: however many there are (a loaded host has
        given 44 % of the states answered in time), the plant records when each took effect,
        the replay takes exactly those latencies, and the analysis their mean."""
        answered, sent = self.answered()
        assert not self.braked(), (
            f'M̄ = {self.m_bar}: the watchdog braked the arm '
            f'{self.plant_log.count(WATCHDOG_TRIP)} times ({answered}/{sent} states '
            'answered in time)')

    def chatter_hz(self) -> float:
        """The effort's spectral peak above 5 Hz (the 0.2 s moving mean removed)."""
        window = int(0.2 / PERIOD_S)
        fast = self.effort - np.convolve(self.effort, np.ones(window) / window, 'same')
        spectrum = np.abs(np.fft.rfft(fast * np.hanning(fast.size)))
        frequency = np.fft.rfftfreq(fast.size, PERIOD_S)
        above = frequency > 5.0
        return float(frequency[above][np.argmax(spectrum[above])])


def record_realtime_run(env: dict[str, str], directory: Path, m_bar: float) -> LiveRun:
    directory.mkdir()
    bag = directory / 'bag'
    procs = Processes(env, directory)
    recorder = start_recorder(env, bag, *TOPICS)
    try:
        procs.start('controller', 'tdc_controller', [CONFIG / 'tdcim.yaml'],
                    {'m_bar': [m_bar], **CONTROLLER})
        wait_recording(recorder, ['/effort_commands', STATE_TOPIC], 60.0)
        procs.start('plant', 'tdc_plant_sim', [CONFIG / 'arm_1dof.yaml'], PLANT)
        assert procs.wait('plant', 60.0 + DURATION_S) == 0, procs.log('plant')
        time.sleep(0.5)                               # the recorder's last messages
        stop(recorder)
        assert recorder.returncode == 0
    finally:
        kill(recorder)
        procs.kill_all()
    _, fields = controller_state_series(BagReader(str(bag)))
    error = fields['reference'][:, 0] - fields['position'][:, 0]
    return LiveRun(m_bar, bag, procs.log('plant'), float(np.sqrt(np.mean(error**2))),
                   len(error), fields['effort'][:, 0])


@pytest.fixture(scope='module')
def live_runs(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[float, LiveRun]]:
    root = tmp_path_factory.mktemp('latency_replay')
    runs: dict[float, LiveRun] = {}
    with isolated_ros_env() as env:
        for m in (SAFE_M_BAR, PAPER_M_BAR, CHATTERING_M_BAR):
            # A run the watchdog braked is no measurement of the loop (check_replayable): it
            # is recorded again, at most RECORD_ATTEMPTS times; every verdict below is on the
            # first run that was not braked, and none is retried.
            for attempt in range(RECORD_ATTEMPTS):
                runs[m] = record_realtime_run(env, root / f'm_bar_{m}_{attempt}', m)
                print(f'M̄ = {m}: run {attempt + 1}, '
                      f'{"/".join(map(str, runs[m].answered()))} states answered in time, '
                      f'{runs[m].plant_log.count(WATCHDOG_TRIP)} watchdog trips')
                if not runs[m].braked():
                    break
    for run in runs.values():
        run.check_replayable()
    yield runs


def offline(m_bar: float, latency: LatencyModel | None) -> SimResult:
    controller, plant = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'),
                                     [f'm_bar=[{m_bar}]'])
    return simulate(controller, plant, DURATION_S, latency=latency)


def rms(result: SimResult) -> float:
    """Over the samples the controller answered, as a live run's (its controller_state)."""
    return float(answered_rms(result)[0])


def plant_timing_us(log: str) -> dict[str, float]:
    return {k: float(v) for k, v in re.findall(r'(\w+_us) ([0-9.e+]+)', log)}


def test_the_bags_latency_is_the_plants(live_runs: dict[float, LiveRun]) -> None:
    """The latency taken from the bag includes the plant's own state → command time (its
    timer runs from the state's publication to the command's arrival) plus what the plant
    spends between its tick and that publication (less than a period). The plant's records
    agree with its reported efforts wherever those resolve the latency exactly: a command
    that took effect within its own period, the one before it in effect at the period's
    start (within its own period too) and another value than it. So the records are what
    the plant applied."""
    for run in live_runs.values():
        stamps, delays, period = bag_delays(str(run.bag))
        by_efforts = dict(zip(*bag_delays(str(run.bag), records=False)[:2]))
        commands = command_efforts(run.bag)
        recorded = dict(zip(stamps.tolist(), delays.tolist()))
        period_ns = round(period * 1e9)
        timing = plant_timing_us(run.plant_log)
        median_us = float(np.median(delays)) * 1e6
        within = [(d, by_efforts[s]) for s, d in recorded.items()
                  if s in by_efforts and d < period and recorded.get(s - period_ns, 1.0) < period
                  and s - period_ns in commands and commands[s] != commands[s - period_ns]]
        print(f'M̄ = {run.m_bar}: bag latency p10/p50/p90/p99 '
              f'{"/".join(f"{v * 1e6:.0f}" for v in np.percentile(delays, [10, 50, 90, 99]))} '
              f"µs, {np.mean(delays >= period):.1%} after the next tick; plant's state → "
              f"command p50/p99 {timing['answer_p50_us']:.0f}/{timing['answer_p99_us']:.0f} µs")
        assert np.array_equal(delays, bag_round_trips(str(run.bag)))
        assert delays.size >= 0.9 * run.ticks
        assert timing['answer_p50_us'] - 1.0 <= median_us <= timing['answer_p50_us'] + 1000.0
        # (late commands and a saturating, chattering run leave fewer: measured 55–97 % of
        # the ticks qualify with up to a quarter of the commands late, 30–49 % with half of
        # them late; a tenth is 400 ticks compared)
        assert len(within) >= 0.1 * run.ticks
        assert max(abs(a - b) for a, b in within) < 1e-6, run.m_bar


def command_efforts(bag: Path) -> dict[int, tuple[float, ...]]:
    """Each /effort_commands message's effort by its stamp (ns), the first of a stamp."""
    efforts: dict[int, tuple[float, ...]] = {}
    for message in BagReader(str(bag)).messages([interface.EFFORT_COMMANDS_TOPIC]):
        msg = deserialize(message.data, message.type)
        efforts.setdefault(stamp_to_ns(msg.header.stamp), tuple(msg.effort))
    return efforts


def test_a_replay_with_the_bags_latencies_gives_the_live_rms(
        live_runs: dict[float, LiveRun], capsys: pytest.CaptureFixture[str]) -> None:
    """``tdc sim --latency bag-sequence:<bag>``: the run replayed offline with its own
    latencies, tick by tick, gives the live run's RMS error within 25 %, for the run that
    tracks and for the one that chatters (M̄ = 0.7 always does: checked against the lockstep
    run, which the latency makes worse)."""
    lines, ratios = [], {}
    for m_bar, run in live_runs.items():
        replay = rms(offline(m_bar, LatencyModel.parse(f'bag-sequence:{run.bag}')))
        lockstep = rms(offline(m_bar, None))
        ratios[m_bar] = replay / run.rms_rad
        lines.append(f'M̄ = {m_bar}: live RMS {run.rms_rad:.4e} rad ({run.rms_rad / lockstep:.2f}'
                     f'× lockstep), replay {replay:.4e} rad ({ratios[m_bar]:.3f}× live)')
    with capsys.disabled():
        print('\n' + '\n'.join(lines))
    assert live_runs[CHATTERING_M_BAR].rms_rad >= CHATTER_RMS_RATIO * rms(
        offline(SAFE_M_BAR, None)), lines
    for m_bar, ratio in ratios.items():
        assert abs(ratio - 1.0) <= REPLAY_RMS_TOLERANCE, (m_bar, lines)


def analysed(m_bar: float, run: LiveRun, capsys: pytest.CaptureFixture[str]) -> dict:
    """``tdc analyze --json`` of the configuration at ``m_bar``, latency ``bag:<run>``."""
    out = run_analyze(['--controller', str(CONFIG / 'tdcim.yaml'), '--plant',
                       str(CONFIG / 'arm_1dof.yaml'), '--latency', f'bag:{run.bag}',
                       '--set', f'm_bar=[{m_bar}]'], capsys)
    assert out['use_measured_effort'] is True
    return out


def test_analyze_at_the_live_latency_predicts_which_m_bar_chatters(
        live_runs: dict[float, LiveRun], capsys: pytest.CaptureFixture[str]) -> None:
    """``tdc analyze --latency bag:<run>``: the mean latency the plant applied in that run
    (why the mean: :func:`tdc_control.latency.model.check_latency`), τ(k−1) the reported
    period-mean effort (use_measured_effort true, as the real-time plant reports it).

    For each run the verdict on its own M̄ must be what that run did: stable where it
    tracked as in lockstep, unstable where it chattered. (On an unloaded enough host the
    M̄ = 0.3 run tracks, and this is the paper's M̄ = 0.5 unstable, M̄ = 0.3 stable; a host
    that stalls the loop into a mean latency beyond 0.3's critical one, ~0.65 ms, makes the
    0.3 run chatter too, and then the analysis must say so. A run whose mean latency is
    within 10 % above its M̄'s critical latency or 20 % below it is at the edge, where a model
    of the mean latency cannot call it: measured there, 0.58 ms chattered and 0.604 and
    0.657 ms tracked, 0.663, 0.663 and 0.675 ms chattered mildly against 0.653 ms, and
    0.489 ms tracked against 0.463 ms; it is printed, not asserted.) Where the M̄ = 0.5 run
    chatters, it does so at the frequency of the analysis' dominant mode (measured 95–103 Hz
    live, 99–102 Hz predicted)."""
    def verdict(m_bar: float, run: LiveRun) -> dict:
        out = analysed(m_bar, run, capsys)
        lines.append(f"M̄ = {m_bar} at the M̄ = {run.m_bar} run's mean latency "
              f"{out['latency_s'] * 1e3:.3f} ms: spectral radius {out['spectral_radius']:.5f}"
              f", critical latency {out['critical_latency_s'] * 1e3:.3f} ms, stable "
              f"{out['stable']} ({'/'.join(map(str, run.answered()))} states answered in "
              'time)')
        return out
    lines: list[str] = []
    safe = live_runs[SAFE_M_BAR]
    paper_there = verdict(PAPER_M_BAR, safe)
    outcomes = []
    for m_bar in (SAFE_M_BAR, PAPER_M_BAR):
        run = live_runs[m_bar]
        tracked = run.rms_rad < CHATTER_RMS_RATIO * rms(offline(m_bar, None))
        out = verdict(m_bar, run)
        outcomes.append((m_bar, tracked, out))
        if m_bar == PAPER_M_BAR:
            predicted_hz, live_hz = out['dominant_mode']['frequency_hz'], run.chatter_hz()
            lines.append(f'M̄ = {m_bar}: live chatter {live_hz:.0f} Hz, predicted '
                         f'{predicted_hz:.0f} Hz')
    with capsys.disabled():
        print('\n' + '\n'.join(lines))
    # At the M̄ = 0.3 run's latency the paper's M̄ = 0.5 is unstable when that latency is past
    # 0.5's critical one (0.463 ms; the runs here: 0.47–0.80 ms); a quieter host gives a lower
    # latency, so only the verdict's agreement with the critical latency is asserted here,
    # and below, that each verdict is what its run did.
    assert paper_there['stable'] is (paper_there['latency_s']
                                     < paper_there['critical_latency_s']), lines
    for m_bar, tracked, out in outcomes:
        if not -STABLE_SIDE_EDGE_BAND <= out['latency_s'] / out['critical_latency_s'] - 1.0 \
                <= EDGE_BAND:
            assert out['stable'] is tracked, (f'M̄ = {m_bar}: live run tracked {tracked}',
                                              lines)
        if m_bar == PAPER_M_BAR and not tracked:
            assert abs(live_hz / predicted_hz - 1.0) <= 0.15, lines
