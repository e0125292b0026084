"""``tdc demo --realtime``: the same experiment once more on the plant's wall-clock 1 kHz loop.

After the lockstep run, plant and controller run again with the plant in ``mode: realtime``
(a state every period by the wall clock, the last command held), recorded to a second bag
(``<bag>_realtime``). Printed beside the lockstep figures: the plant's own count of states
answered before the next tick and the state → command round trip (p50/p99/max, from its final
log line), the tracking of both runs, and that of the real-time run replayed in-process with
the latencies its plant recorded (``tdc sim --latency bag-sequence:<bag>_realtime``); the plot
shows both runs and the in-process one.

What runs beside the pair is the recorder only (:mod:`tdc_control.commands.recorded_run`,
measured by ``bench/bench_demo_realtime.py``): nothing is collected live during the run (the
figures and the plot are read from its bag afterwards), and with ``thread_priority`` the
nodes' per-tick and middleware reception threads run above the recorder.

The real-time settings of the nodes (:mod:`tdc_control.realtime`) are requested:
SCHED_FIFO priority ``REALTIME_PRIORITY`` for the per-tick threads, ``cpu_dma_latency`` 0,
and, with two or more cores, the plant and the controller on cores of their own. Each needs
privileges (root, or CAP_SYS_NICE and write access to /dev/cpu_dma_latency); a node that may
not apply one says so in a warning and runs without it.
"""

from __future__ import annotations

import argparse
import os
import re
from dataclasses import dataclass, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from tdc_control.commands.common import format_joint_values
from tdc_control.params import ConfigError

if TYPE_CHECKING:
    from tdc_control.sim.simulate import SimResult

REALTIME_PRIORITY = 80
# A real-time run's recording is complete with this share of the plant's states in the bag.
COLLECTED_AT_LEAST = 0.9
# the plant's log line when its drive watchdog trips (tdc_plant_sim.drivers)
WATCHDOG_TRIP = 'no command for '
_DONE = re.compile(r'done: (\d+) periods .*? answered (\d+)/(\d+)')
_TIMING = re.compile(r'(answer_p50_us|answer_p99_us|answer_max_us) ([0-9.e+]+)')


@dataclass(frozen=True)
class RealtimeFigures:
    """The plant's summary of a real-time run (its final ``done:`` log line)."""

    periods: int
    answered: int
    states: int
    answer_p50_us: float
    answer_p99_us: float
    answer_max_us: float

    @property
    def answered_fraction(self) -> float:
        return self.answered / max(self.states, 1)


def parse_plant_summary(log: str) -> RealtimeFigures:
    """:class:`RealtimeFigures` from a ``tdc_plant_sim`` log in ``realtime`` mode."""
    done = _DONE.search(log)
    timing = dict(_TIMING.findall(log))
    if done is None or len(timing) != 3:
        raise ValueError('tdc_plant_sim log: no final "done: … answered …" line with the '
                         'answer_p50/p99/max_us round trips (a realtime run that finished)')
    return RealtimeFigures(int(done.group(1)), int(done.group(2)), int(done.group(3)),
                           float(timing['answer_p50_us']), float(timing['answer_p99_us']),
                           float(timing['answer_max_us']))


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument('--realtime', action='store_true',
                        help='then run the wall-clock 1 kHz loop too, record it, print its '
                        'answered fraction and round trips beside the lockstep figures and '
                        'plot both')


def realtime_overrides() -> tuple[dict[str, Any], dict[str, Any]]:
    """(controller, plant) parameter overrides of the real-time run."""
    common = {'thread_priority': REALTIME_PRIORITY, 'cpu_dma_latency': 0}
    cores = sorted(os.sched_getaffinity(0)) if hasattr(os, 'sched_getaffinity') else []
    if len(cores) >= 2:
        return ({**common, 'cpu_affinity': [cores[-1]]},
                {**common, 'cpu_affinity': [cores[0]]})
    return dict(common), dict(common)


def replayed(controller_file: str, plant_file: str, duration_s: float, bag: Path) -> SimResult:
    """The in-process run with the recorded run's latencies (``bag-sequence``), from the
    first sample the live controller answered and as long as the live run went on from it."""
    from tdc_control.latency.model import LatencyModel
    from tdc_control.sim.configs import load_configs
    from tdc_control.sim.simulate import simulate
    controller, plant = load_configs(str(controller_file), str(plant_file))
    latency = LatencyModel.parse(f'bag-sequence:{bag}')
    recorded_s = len(latency.samples_s) * float(controller.get('sample_period', 0.001))
    return simulate(controller, plant, min(duration_s, recorded_s), latency=latency)


def answered_rms(result: SimResult) -> list[float]:
    """RMS tracking error (rad) per joint over the ticks whose sample the controller
    answered (all of them where ``result.answered`` is None), as the live run's RMS is
    over the samples its controller answered (its ``~/controller_state``)."""
    import numpy as np
    error = result.error if result.answered is None else result.error[result.answered]
    return np.sqrt(np.mean(error**2, axis=0)).tolist()


def run_realtime(args: argparse.Namespace, plant_file: str, lockstep: Any, offline: SimResult,
                 lockstep_bag: Path) -> RealtimeFigures:
    """Run, print and plot the real-time run (``lockstep``: the demo's :class:`LiveRun`),
    with its own live view if the demo has one (``--view``)."""
    from tdc_control.commands.plot import Trace, load_trace
    from tdc_control.commands.plot import plot as plot_traces
    from tdc_control.commands.recorded_run import run_recorded
    from tdc_control.commands.view import view_beside
    from tdc_control.progress import Progress
    bag = lockstep_bag.with_name(lockstep_bag.name + '_realtime')
    if bag.exists():
        raise ConfigError(f'--bag: {str(bag)!r} exists; a bag is never overwritten')
    controller_settings, plant_settings = realtime_overrides()
    print(f'tdc demo --realtime: {args.duration:g} s on the wall clock at 1 kHz '
          '(SCHED_FIFO, cpu_dma_latency 0, own cores, where permitted) ...', flush=True)
    ticks = len(offline.time_s)
    with view_beside(args.view, args.view_host, args.view_port) as env, \
            Progress(ticks, 'tdc demo --realtime', unit='tick') as progress:
        # Nothing collected live (a competitor of the loop): the run is read from its bag.
        # The bag may hold fewer ticks than periods by
        # the states the controller skipped (it answers the newest, as a real-time loop must).
        live = run_recorded(args.config, plant_file, args.duration, bag, COLLECTED_AT_LEAST,
                            env=env, log_dir=args.logs, controller_overrides=controller_settings,
                            plant_overrides={'mode': 'realtime', 'duration': args.duration,
                                             **plant_settings,
                                             'wait_for_subscribers': 3 if env else 2},
                            progress=progress.update_to)
    figures = parse_plant_summary(live.logs.get('plant', ''))
    a, b = lockstep.result.summary(), live.result.summary()
    print(f'  {"":<28} {"lockstep":>18} {"real time":>18}')
    print(f'  {"RMS error [rad]":<28} {format_joint_values(a["rms_error_rad"]):>18} '
          f'{format_joint_values(b["rms_error_rad"]):>18}')
    print(f'  {"max |error| [rad]":<28} {format_joint_values(a["max_error_rad"]):>18} '
          f'{format_joint_values(b["max_error_rad"]):>18}')
    print(f'  {"answered before next tick":<28} {"all (waits)":>18} '
          f'{figures.answered}/{figures.states} ({100.0 * figures.answered_fraction:.1f} %)')
    print(f'  {"state → command [µs]":<28} {"-":>18} p50 {figures.answer_p50_us:g}, p99 '
          f'{figures.answer_p99_us:g}, max {figures.answer_max_us:g}')
    print(f'  {"samples answered":<28} {ticks:>18} {len(live.result.time_s):>18}')
    trips = live.logs.get('plant', '').count(WATCHDOG_TRIP)
    if trips:
        print(f'  the drive watchdog braked {trips}× (no command for command_timeout: the '
              'controller stalled, the host overloaded); the replay brakes there too')
    replay = replayed(args.config, plant_file, args.duration, bag)
    print(f'  {"RMS error, replayed [rad]":<28} {"-":>18} '
          f'{format_joint_values(answered_rms(replay)):>18} (tdc sim --latency '
          f'bag-sequence:{bag}: the latencies the plant applied, tick by tick)')
    print(f'bag written to {bag}/')
    inprocess = Trace('in-process (tdc sim)', offline.joint_names, offline.time_s,
                      offline.reference, offline.position, offline.effort)
    realtime_trace = load_trace(str(bag))
    realtime_trace = replace(realtime_trace, label=f'{realtime_trace.label} (real time)')
    lockstep_trace = load_trace(str(lockstep_bag))
    lockstep_trace = replace(lockstep_trace, label=f'{lockstep_trace.label} (lockstep)')
    plot_traces([lockstep_trace, realtime_trace, inprocess], str(args.plot))
    print(f'plot (lockstep, real time, in-process) written to {args.plot}')
    return figures
