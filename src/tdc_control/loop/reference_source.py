"""The loop's reference source: a generator, streamed knots or a trajectory, sampled at the
control tick (no ROS import).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence

import numpy as np

from tdc_control.loop.config import Config
from tdc_control.loop.envelope import Sample
from tdc_control.loop.health import EventLog
from tdc_control.loop.stats import TickCounters
from tdc_control.reference.blend import BlendedReference
from tdc_control.reference.generators import (
    ReferenceSample,
    tick_time_s,
)
from tdc_control.reference.stream import ReferenceStream
from tdc_control.reference.trajectory import (
    JointTrajectoryReference,
    Rejection,
    Started,
    Trajectory,
)


class ReferenceSource:
    """θ_d at a tick's stamp from the configured ``reference.mode``: the generator (time
    from the run's first stamp), the ``~/reference`` stream, or ``~/joint_trajectory`` as
    joint_trajectory_controller runs it
    (:class:`~tdc_control.reference.trajectory.JointTrajectoryReference`).

    A trajectory is received as plain data (the message mapping stays in the node), checked
    against the clock of the ticks (the last answered stamp) and started at the next tick;
    a refused one is counted by reason and logged, and the previous one goes on.
    """

    def __init__(self, joints: Sequence[str], config: Config, period_ns: int, stats: TickCounters,
                 log: EventLog) -> None:
        self.n = len(joints)
        self.stream = ReferenceStream(self.n, config.reference_timeout)
        self.trajectory = JointTrajectoryReference(joints, config.trajectory, period_ns)
        self.origin_ns: int | None = None
        # reference.start_from_state: the generator blended from the first sample's position
        self.blend: BlendedReference | None = None
        self.last: ReferenceSample | None = None     # θ_d of the last answered tick
        # (stamp, config, origin, θ_d) made by prepare() for the tick of that stamp
        self._prepared: tuple[int, Config, int, ReferenceSample] | None = None
        self._stats = stats
        self._log = log

    def configure(self, config: Config, period_ns: int) -> None:
        """A new configuration (at a tick): the stream's timeout, JTC's options, the period."""
        self.stream.timeout = config.reference_timeout
        self.trajectory.options = config.trajectory
        self.trajectory.update_period_ns = period_ns

    def receive_trajectory(self, trajectory: Trajectory, now_ns: int | None) -> Rejection | None:
        """A ``~/joint_trajectory`` trajectory, checked at ``now_ns`` (None before the first
        tick: checked again when it starts); it starts at the next tick."""
        rejection = self.trajectory.receive(trajectory, now_ns)
        if rejection is not None:
            self._rejected(rejection)
        return rejection

    def start(self, sample: Sample) -> None:
        """At start-up or a restart: hold the measured position (JTC's activation); a
        trajectory received before starts at this tick."""
        self.trajectory.hold(sample.position, sample.stamp_ns)
        self.update(sample)

    def update(self, sample: Sample) -> None:
        """The start of a tick (JTC's update): a trajectory received since the last tick
        starts here, from the measured state (or, ``interpolate_from_desired_state``, from
        the last θ_d)."""
        # JointTrajectoryReference takes the received trajectory and clears it before it
        # starts it: a trajectory received meanwhile starts at the next tick, not dropped.
        result = self.trajectory.update(sample.stamp_ns, sample.position, sample.velocity)
        if isinstance(result, Rejection):
            self._rejected(result)
        elif isinstance(result, Started):
            self._stats.bump(self._stats.reference, 'trajectories')
            if result.late_ns:
                self._stats.bump(self._stats.reference, 'trajectory_joined_late')
                self._log(logging.WARNING,
                          f'~/joint_trajectory started {result.late_ns * 1e-9:.6g} s after its '
                          "first point's time: θ_d joins it there (a step, as "
                          'joint_trajectory_controller)', None)

    def _rejected(self, rejection: Rejection) -> None:
        stats = self._stats
        stats.bump(stats.reference, 'trajectory_rejected')
        stats.bump(stats.reference, f'trajectory_rejected.{rejection.reason}')
        self._log(logging.WARNING, f'~/joint_trajectory rejected ({rejection.reason}): '
                  f'{rejection.message}; the previous trajectory goes on', None)

    def prepare(self, config: Config, stamp_ns: int) -> None:
        """After a command is out: the generator's θ_d at ``stamp_ns`` (the next stamp on
        the grid), so that the tick of that stamp finds it ready. Only the generator is a
        function of the stamp alone; the stream and the trajectory wait for the sample."""
        if config.mode != 'generator' or self.origin_ns is None or self._ready(config,
                                                                              stamp_ns):
            return
        self._prepared = (stamp_ns, config, self.origin_ns, self._generate(config, stamp_ns))

    def _ready(self, config: Config, stamp_ns: int) -> ReferenceSample | None:
        prepared = self._prepared
        if (prepared is not None and prepared[0] == stamp_ns and prepared[1] is config
                and prepared[2] == self.origin_ns):
            return prepared[3]
        return None

    def _generate(self, config: Config, stamp_ns: int) -> ReferenceSample:
        assert self.origin_ns is not None
        blend = self.blend      # (a new configuration's generator starts unblended)
        generator = blend if blend is not None and blend.reference is config.generator else (
            config.generator)
        return generator.sample(
            tick_time_s(stamp_ns - self.origin_ns, config.law.sample_period))

    def sample(self, config: Config, stamp_ns: int, sample: Sample) -> ReferenceSample:
        """θ_d (and derivatives where known) at a tick's stamp."""
        mode = config.mode
        if mode == 'generator':
            # the same call as the prepared one: the same bits, ready or not
            return self._ready(config, stamp_ns) or self._generate(config, stamp_ns)
        status = 'none'
        found: ReferenceSample | None = None
        if mode == 'topic':
            found, status = self.stream.sample(stamp_ns * 1e-9)
        else:
            found, status = self.trajectory.sample(stamp_ns)
        if status in ('stale', 'empty', 'none'):
            self._stats.bump(self._stats.reference, status)
        if found is None:                   # nothing received yet: hold
            held = self.last.position if self.last is not None else sample.position
            zeros = np.zeros(self.n)
            return ReferenceSample(held, zeros, zeros.copy())
        return found
