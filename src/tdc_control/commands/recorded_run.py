"""A real-time run of plant and controller, recorded, and read back from its bag afterwards.

On a host with few cores everything else that runs during a real-time run competes with
the loop. A live collection in the calling process (an executor-spun node taking the 1 kHz
``~/controller_state`` and ``joint_states``: most of a core on its own) is one competitor
too many: here nothing is collected live, and the run is read from the bag after the plant
is done (:func:`result_from_bag`: ``~/controller_state`` and ``joint_states`` as recorded).
The recorder runs at the normal priority: under SCHED_IDLE it answered no better on the
loaded 2-core host and was starved outright there (it did not subscribe within 30 s);
with ``thread_priority`` the nodes' per-tick and reception threads run above it anyway
(``bench/bench_demo_realtime.py`` measures the arrangements).

The figures printed are then those of the pair with its recorder, as a user's recorded
real-time run sees them.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from tdc_control import interface
from tdc_control.params import period_count
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import SimResult


def result_from_bag(bag: str | Path, law: str, sample_period: float) -> SimResult:
    """The recorded run as a :class:`SimResult`: one tick per ``~/controller_state`` stamp
    (in stamp order), the velocity from ``joint_states`` at that stamp (NaN where none)."""
    from tdc_control.bag.reader import BagReader
    from tdc_control.bag.series import controller_state_series, joint_series
    reader = BagReader(str(bag))
    joints, fields = controller_state_series(reader)
    stamps, first = np.unique(fields['stamp'][:, 0], return_index=True)
    n = len(joints)
    velocity = np.full((len(stamps), n), np.nan)
    states = joint_series(reader, interface.JOINT_STATES_TOPIC, joints)
    if states.velocity is not None:
        at = {int(s): k for k, s in enumerate(states.stamp_ns)}
        for row, stamp in enumerate(np.rint(stamps * 1e9).astype(np.int64)):
            k = at.get(int(stamp))
            if k is not None:
                velocity[row] = states.velocity[k]

    def column(name: str) -> np.ndarray:
        return fields[name][first]
    return SimResult(law, sample_period, joints, stamps - (stamps[0] if len(stamps) else 0.0),
                     column('reference'), column('position'), velocity, column('effort'),
                     column('effort_unsaturated'), column('time_delay_estimate'))


def run_recorded(controller_file: str | Path, plant_file: str | Path, duration_s: float,
                 bag: str | Path, collected_at_least: float,
                 env: Mapping[str, str] | None = None,
                 controller_overrides: Mapping[str, Any] | None = None,
                 plant_overrides: Mapping[str, Any] | None = None,
                 log_dir: str | Path | None = None,
                 progress: Callable[[int], None] | None = None,
                 timeout: float = 120.0) -> Any:
    """Run the plant (``plant_overrides``: its mode, duration, subscribers to wait for;
    the recorder is one of them) answered by the controller for ``duration_s``, recorded
    to ``bag``; the :class:`~tdc_control.commands.live_run.LiveRun` read
    from the bag, which must hold ``collected_at_least`` of the plant's states (the recording
    complete; the ticks the controller answered may be fewer: a loop that fell behind skips to
    the newest sample). ``progress`` gets the
    ticks elapsed by the wall clock, ten times a second."""
    from tdc_control.commands.live_run import RECORDED_TOPICS, STATE_TOPIC, LiveRun, wait_for_log
    from tdc_control.ros.processes import Nodes, executable, private_domain, ros_args
    controller, _ = load_configs(str(controller_file), str(plant_file))
    period = float(controller.get('sample_period', 0.001))
    ticks = period_count(duration_s, period)
    with private_domain(env) as environment, tempfile.TemporaryDirectory() as tmp:
        logs_at = Path(log_dir) if log_dir is not None else Path(tmp)
        logs_at.mkdir(parents=True, exist_ok=True)
        nodes = Nodes()
        started = time.monotonic()
        try:
            nodes.start('recorder', [executable('tdc'), 'bag', 'record', '-o', str(bag),
                                     *RECORDED_TOPICS], environment, logs_at)
            nodes.start('controller', [executable(interface.CONTROLLER_NODE)]
                        + ros_args([controller_file], controller_overrides or {}),
                        environment, logs_at)
            wait_for_log(nodes, 'controller', ['active: commanding'], 30.0)
            # the controller's topics are recorded from the start
            wait_for_log(nodes, 'recorder', [f'recording {topic} ' for topic in
                                             (interface.EFFORT_COMMANDS_TOPIC, STATE_TOPIC)],
                         30.0)
            plant = nodes.start('plant', [executable(interface.PLANT_NODE)]
                                + ros_args([plant_file], plant_overrides or {}),
                                environment, logs_at)
            plant_started = time.monotonic()
            while plant.poll() is None and time.monotonic() - plant_started < timeout:
                if progress is not None:
                    progress(min(ticks, int((time.monotonic() - plant_started) / period)))
                time.sleep(0.1)
            time.sleep(0.5)                         # the recorder's last messages
            wall = time.monotonic() - started
        finally:
            nodes.stop()
            logs = {name: nodes.log_text(name) for name in nodes.logs}
        from tdc_control.bag.reader import BagReader
        topics = BagReader(str(bag)).topics
        states = topics[interface.JOINT_STATES_TOPIC].message_count if (
            interface.JOINT_STATES_TOPIC in topics) else 0
        if states < collected_at_least * ticks:
            raise RuntimeError(f'real-time run: {states} of {ticks} joint states recorded\n'
                               f'--- plant:\n{logs.get("plant", "")}\n'
                               f'--- controller:\n{logs.get("controller", "")}')
        result = result_from_bag(bag, str(controller.get('law', 'tdcim')), period)
        if progress is not None:
            progress(ticks)
    return LiveRun(result, logs, ticks, wall)
