"""The law's sample history when the stream of samples breaks: after a gap or skipped samples
the difference quotients of the time-delay estimate (000-eqs. 3-4: θ̈(k−1) from θ(k), θ(k−1),
θ(k−2)) would otherwise see a step that never happened; after a start, a simulator restart or
a pause the law starts again from the sample (:class:`HistoryTransitions`)."""

from __future__ import annotations

import logging
from collections.abc import Callable, Sequence

import numpy as np

from tdc_control.laws import Law
from tdc_control.laws.base import LawHistory
from tdc_control.loop.config import Config
from tdc_control.loop.envelope import Sample
from tdc_control.loop.health import EventLog
from tdc_control.loop.reference_source import ReferenceSource
from tdc_control.loop.stats import TickCounters, TrackingStats
from tdc_control.loop.supervisor import Supervisor, Transition
from tdc_control.reference.blend import BlendedReference, blended, start_gap_warning


def resumed_history(law: Law, sample: Sample,
                    reference_back: Callable[[int], np.ndarray]) -> LawHistory:
    """The law's history as if the arm had moved at its measured velocity (at rest if
    none): θ(k−1) = θ − θ̇·L, θ(k−2) = θ − 2θ̇·L; θ_d(k−1), θ_d(k−2) = ``reference_back(1)``,
    ``reference_back(2)`` (the reference one and two periods earlier); τ(k−1) the measured
    effort where the sample has one. The law's other state (TDCIM's Σe*, filter states) is
    kept: it is an integral, not a difference quotient, and dropping it on every missed
    sample would lose the disturbance estimate.

    """
    period = law.sample_period
    velocity = (sample.velocity if sample.velocity is not None
                else np.zeros_like(sample.position))
    history = law.history()
    history.position_prev = sample.position - velocity * period
    history.position_prev2 = sample.position - 2.0 * velocity * period
    history.reference_prev = reference_back(1)
    history.reference_prev2 = reference_back(2)
    if sample.effort is not None:
        history.effort_prev = sample.effort.copy()
    return history


def initial_effort(sample: Sample) -> np.ndarray:
    """τ(k−1) at a start: the effort the sample reports applied, zero where it has none."""
    return sample.effort.copy() if sample.effort is not None else np.zeros_like(sample.position)


class HistoryTransitions:
    """What each stamp step (:class:`~tdc_control.loop.supervisor.Transition`) does to the
    law's history: start, restart, resume after a gap or skipped samples, recover, resume
    after a pause."""

    def __init__(self, reference: ReferenceSource, stats: TickCounters,
                 supervisor: Supervisor, log: EventLog, joint_names: Sequence[str]) -> None:
        self._reference = reference
        self._joint_names = tuple(joint_names)
        self._stats = stats
        self._supervisor = supervisor
        self._log = log

    def enter(self, transition: Transition, sample: Sample, law: Law, config: Config,
              period_ns: int) -> None:
        """Act on a sample's transition before ``law`` steps."""
        last_ns = self._supervisor.last_ns
        if transition is Transition.START:
            self._start(sample, law, config, period_ns)
        elif transition is Transition.RESTART:
            assert last_ns is not None
            self._stats.resets += 1
            self._log(logging.WARNING,
                      f'joint_states stamp went back {(last_ns - sample.stamp_ns) * 1e-9:.6g} '
                      's: reset (simulator restart?)', None)
            self._start(sample, law, config, period_ns)
        elif transition is Transition.GAP:
            assert last_ns is not None
            gap_s = (sample.stamp_ns - last_ns) * 1e-9
            self._supervisor.enter_fault('stamp_gap', f'stamp gap of {gap_s:.6g} s')
            self._resume(sample, law, config, period_ns)
        elif transition is Transition.SKIP:
            self._stats.skipped += 1           # one or a few samples missed: not a fault
            self._resume(sample, law, config, period_ns)
        elif transition is Transition.RECOVER:
            self._supervisor.clear_fault()               # no stamp gap: the history is still valid
        elif transition is Transition.ACTIVATE:
            self._activated(sample, law, config, period_ns)

    def _start(self, sample: Sample, law: Law, config: Config, period_ns: int) -> None:
        """Start as the in-process loop does: θ(k−1) = θ(k−2) = θ, τ(k−1) = applied."""
        reference = self._reference
        reference.origin_ns = sample.stamp_ns
        reference.last = None
        self._stats.run = TrackingStats()
        previous = None
        if config.mode != 'generator':
            # θ_d(k−1) from the stream, so TDCIM's θ_d difference does not see the step from
            # "reference = position" to the stream's first value. (The generator starts at
            # θ_d(0) = θ(0) as the in-process loop does, and must stay identical to it.)
            reference.start(sample)
            previous = reference.sample(config, sample.stamp_ns - period_ns,
                                        sample).position
        else:
            source = blended(config.generator, config.params, sample.position)
            reference.blend = source if isinstance(source, BlendedReference) else None
            gap = start_gap_warning(self._joint_names, sample.position,
                                    config.generator.sample(0.0).position)
            if gap and reference.blend is None:
                self._log(logging.WARNING, gap, None)
        law.reset(sample.position, initial_effort(sample), reference=previous)
        self._supervisor.clear_fault()

    def _resume(self, sample: Sample, law: Law, config: Config, period_ns: int) -> None:
        """Re-initialise the sample history after a gap (:func:`resumed_history`)."""
        law.restore(resumed_history(
            law, sample,
            lambda back: self._reference.sample(config, sample.stamp_ns - back * period_ns,
                                               sample).position))
        self._supervisor.clear_fault()

    def _activated(self, sample: Sample, law: Law, config: Config, period_ns: int) -> None:
        """The first sample after a pause in which the plant went on (its drive holding,
        braking or letting go, ``ControlLoop.deactivate``): the history is re-initialised from the
        sample as after a gap (:meth:`_resume`), and the first commands are slew-limited
        from its (the applied) effort, by the step the loop was making when it paused —
        the machinery of a bumpless law switch (``Law.limit_slew``). In trajectory mode θ_d
        holds the measured position until a new trajectory comes, as
        joint_trajectory_controller does on activation."""
        self._stats.activations += 1
        step = law.history().effort_step
        if config.mode == 'trajectory':
            self._reference.trajectory.hold(sample.position, sample.stamp_ns)
        self._resume(sample, law, config, period_ns)
        if step is not None:
            law.limit_slew(step)
        self._log(logging.INFO, f'resumed at stamp {sample.stamp_ns * 1e-9:.9f} s after a pause '
                  'of the stamps: history from this sample, effort slew-limited', None)
