"""The in-process closed loop: law + plant + reference at period L, deterministic.

:func:`simulate` (``tdc sim``) runs what the live nodes run: the plant at rest at its own
``initial_position``, held by the effort that holds it there (for the arm m·g·l·cos θ(0)),
the law reset from the first measurement (position and the effort reported), the reference
from its own start θ_d(0) — so a plant started away from θ_d(0) shows the same start
transient as the live loop. :func:`run_closed_loop` called directly starts as paper 000
does, at θ(0) = θ_d(0) (``start='reference'``). At each tick k (t = k·L) the sensors are
read, the law computes τ(k) from θ_d(k) and θ(k) (and the effort the plant reports it
applied over the last period), and the plant is stepped one period under τ(k) held constant
(zero-order hold).

Events (``tdc sim --event T:NAME=VALUE``) change a run-time parameter at the first tick k
with k·L ≥ T, at the point where the live nodes apply a ``ros2 param set`` that arrived
before that tick: a controller parameter (a gain, ``law``, the reference) before the law's
step at k — the new law continuing from the old one's history, as ``tdc_controller`` does —
and a plant parameter (``Plant.RUNTIME_PARAMS``: a payload, an added mass) before the
plant's step from k to k+1, as ``tdc_plant_sim`` does (it logs ``applied at t = k·L``).
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

from tdc_control.latency.delay_line import DelayLine, Watchdog
from tdc_control.latency.model import LatencyModel
from tdc_control.laws import Law, build_law, law_specs
from tdc_control.loop.envelope import Sample
from tdc_control.loop.restarts import resumed_history
from tdc_control.loop.validation import validate_params
from tdc_control.metrics.run import RunMetrics, run_metrics
from tdc_control.metrics.windows import DEFAULT_CUTOFF_HZ, DEFAULT_SETTLE_S
from tdc_control.params import ConfigError, apply_defaults, period_count, positive_float
from tdc_control.params_files import parse_override
from tdc_control.reference.blend import BlendedReference, blended, start_gap_warning
from tdc_control.reference.generators import REFERENCE_SPECS, Reference
from tdc_plant_sim import build_plant
from tdc_plant_sim.node_specs import PLANT_NODE_SPECS
from tdc_plant_sim.plant import Measurement, Plant

Array = np.ndarray


@dataclass
class SimResult:
    """Time series of one run; arrays of shape (ticks, joints) except ``time_s``."""

    law: str
    sample_period: float
    joint_names: tuple[str, ...]
    time_s: Array
    reference: Array
    position: Array
    velocity: Array
    effort: Array
    effort_unsaturated: Array
    time_delay_estimate: Array
    # The effort the plant reports it applied over the period before each tick (what a
    # live plant puts in joint_states.effort); None where a run was not recorded with it.
    applied_effort: Array | None = None
    meta: dict[str, Any] = field(default_factory=dict)
    # With a latency: when each tick's command took effect (s; NaN: never, a newer one came
    # first), what the plant node reports on applied_commands; None: at its sample.
    command_applied_s: Array | None = None
    # Per tick, whether the controller answered its sample (a replay of a live run whose
    # controller skipped samples: there ``effort`` holds the command in effect); None: all.
    answered: Array | None = None

    @property
    def error(self) -> Array:
        """Tracking error e = θ_d − θ (rad)."""
        return self.reference - self.position

    @property
    def duration(self) -> float:
        return float(len(self.time_s) * self.sample_period)

    @property
    def diverged(self) -> bool:
        """True when the run was stopped early because the loop blew up."""
        return bool(self.meta.get('diverged', False))

    def metrics(self, settle_s: float = DEFAULT_SETTLE_S,
                cutoff_hz: float = DEFAULT_CUTOFF_HZ) -> RunMetrics:
        """Saturation, high-frequency effort, chatter and maxima per joint
        (:mod:`tdc_control.metrics.run`); saturated ticks are those whose command the law
        clamped."""
        return run_metrics(self.time_s, self.error, self.effort, self.joint_names,
                           self.meta.get('effort_limit'),
                           self.effort != self.effort_unsaturated, settle_s, cutoff_hz)

    def summary(self) -> dict[str, Any]:
        """RMS and max |e| (rad) and max |τ| per joint, with the run's law, L and duration."""
        error = self.error
        return {
            'law': self.law,
            'sample_period': self.sample_period,
            'duration': self.duration,
            'joints': list(self.joint_names),
            'rms_error_rad': np.sqrt(np.mean(error**2, axis=0)).tolist(),
            'max_error_rad': np.max(np.abs(error), axis=0).tolist(),
            'max_abs_effort': np.max(np.abs(self.effort), axis=0).tolist(),
            'diverged': self.diverged,
        }


# How often run_closed_loop tells its progress callback (ticks).
PROGRESS_TICKS = 500
# A loop whose position leaves this bound (rad) has blown up; the run stops there.
DIVERGENCE_BOUND_RAD = 1e6


@dataclass(frozen=True)
class Event:
    """A run-time parameter change at simulated time ``time_s`` (s): ``tdc sim --event``."""

    time_s: float
    name: str
    value: Any

    @classmethod
    def parse(cls, text: str) -> Event:
        """``T:NAME=VALUE`` (T in s, VALUE as YAML, e.g. ``1.5:payload=3.0``)."""
        when, sep, change = text.partition(':')
        try:
            time_s = float(when) if sep else math.nan
        except ValueError:
            time_s = math.nan
        if not math.isfinite(time_s) or time_s < 0:
            raise ConfigError(f'--event {text!r}: expected T:NAME=VALUE with a time T >= 0 s, '
                              'e.g. 1.5:payload=3.0')
        name, value = parse_override(change)
        return cls(time_s, name, value)


# Controller parameters an event may change (the run's period and joints are fixed).
CONTROLLER_RUNTIME = frozenset(s.name for s in law_specs() + REFERENCE_SPECS) - {
    'joints', 'sample_period'}


class EventSchedule:
    """Events by tick, checked before the run (a bad value or name fails at once, naming the
    event), split into controller and plant changes (module docstring). One run's: it keeps
    the controller configuration as the events change it."""

    def __init__(self, events: Sequence[Event], controller: Mapping[str, Any], plant: Plant,
                 period: float, ticks: int) -> None:
        self.controller = dict(controller)
        self.plant: dict[int, dict[str, Any]] = {}
        self.law: dict[int, dict[str, Any]] = {}
        probe = dict(controller)
        plant_probe = copy.deepcopy(plant) if events else plant
        for event in sorted(events, key=lambda e: e.time_s):
            k = math.ceil(event.time_s / period - 1e-9)
            where = f'--event {event.time_s:g}:{event.name}'
            if k >= ticks:
                raise ConfigError(f'{where}: at {event.time_s:g} s, after the run '
                                  f'({ticks * period:g} s)')
            try:
                if event.name in plant.RUNTIME_PARAMS:
                    plant_probe.set_runtime_params({event.name: event.value})
                    self.plant.setdefault(k, {})[event.name] = event.value
                elif event.name in CONTROLLER_RUNTIME:
                    probe[event.name] = event.value
                    # the whole set, as the node checks a change: every rule, the law built
                    validate_params(probe, plant.n_joints)
                    self.law.setdefault(k, {})[event.name] = event.value
                else:
                    raise ConfigError(
                        f'not a controller parameter nor changeable at run time for model '
                        f'{plant.model} (run-time: {", ".join(plant.RUNTIME_PARAMS)})')
            except ValueError as exc:
                raise ConfigError(f'{where}: {exc}') from None

    def change_controller(self, k: int, law: Law, n_joints: int) -> tuple[Law, Reference]:
        """The law and reference after tick ``k``'s controller changes (bumpless)."""
        self.controller.update(self.law[k])
        new = build_law(self.controller, n_joints)
        new.restore(law.history())
        return new, Reference.from_params(self.controller, n_joints)


def run_closed_loop(law: Law, plant: Plant, reference: Reference, duration_s: float,
                    use_reference_derivatives: bool = True,
                    start: Literal['reference', 'plant'] = 'reference',
                    events: EventSchedule | None = None, latency: LatencyModel | None = None,
                    use_measured_effort: bool = True,
                    progress: Callable[[float], None] | None = None,
                    watchdog: Watchdog | None = None) -> SimResult:
    """Run ``law`` on ``plant`` tracking ``reference`` for ``duration_s`` seconds.

    ``start``: ``reference`` resets the plant at rest at θ_d(0) (paper 000); ``plant`` starts
    from the plant as it is (built at its ``initial_position``), the law reset from its
    measurement, as the live nodes start. ``events``: run-time changes by tick.
    ``latency``: each command reaches the plant that long after its sample and the plant
    reports the period's mean applied effort (:class:`tdc_control.latency.delay_line.DelayLine`),
    its drive ``watchdog`` acting on a silence as the real-time plant node's does.
    ``use_measured_effort`` false: the law takes its own previous output as τ(k−1).

    An unstable loop is stopped at the first tick whose position or effort is non-finite or
    beyond ``DIVERGENCE_BOUND_RAD``; the result then has ``diverged`` set and ends there.
    ``progress(t_s)`` (optional) is told the simulated time every ``PROGRESS_TICKS`` ticks.
    """
    duration_s = positive_float('duration', duration_s)
    if law.n_joints != plant.n_joints or reference.n_joints != plant.n_joints:
        raise ConfigError(f'joints: law has {law.n_joints}, reference {reference.n_joints}, '
                          f'plant {plant.n_joints} ({", ".join(plant.joint_names)}); '
                          'they must agree')
    period = law.sample_period
    ticks = period_count(duration_s, period)      # >= 1, capped before allocating
    times = np.arange(ticks) * period
    ref_pos, ref_vel, ref_acc = reference.sample_many(times)
    if not use_reference_derivatives:
        ref_vel = ref_acc = None
    n = plant.n_joints
    position = np.empty((ticks, n))
    velocity = np.full((ticks, n), np.nan)
    effort = np.empty((ticks, n))
    applied = np.empty((ticks, n))
    raw = np.empty((ticks, n))
    tde = np.empty((ticks, n))

    if start == 'plant':
        first = plant.measure()
        law.reset(first.position, first.effort.copy())
    else:
        plant.reset(ref_pos[0])
        law.reset(plant.measure().position, plant.holding_effort(ref_pos[0]))
    law_ticks = set(events.law) if events else set()
    plant_ticks = set(events.plant) if events else set()
    step_law, step_plant, measure = law.step, plant.step, plant.measure
    delay = None if latency is None else DelayLine(latency, period, plant, watchdog)
    applied_at = None if delay is None else np.full(ticks, np.nan)
    answers = None if latency is None or not latency.unanswered_ticks else latency.answers()
    answered = None if answers is None else np.ones(ticks, dtype=bool)
    reported: Array | None = None
    diverged = False
    for k in range(ticks):
        if progress is not None and k % PROGRESS_TICKS == 0:
            progress(k * period)
        m = measure()
        if reported is not None:
            m = Measurement(m.position, m.velocity, reported)
        # (In Python floats: numpy's reductions cost microseconds on a few joints.)
        if not all(map(DIVERGENCE_BOUND_RAD.__gt__, map(abs, m.position.tolist()))):
            diverged, ticks = True, k
            break
        if k in law_ticks:
            assert events is not None
            law, reference = events.change_controller(k, law, n)
            step_law = law.step
            ref_pos[k:], new_vel, new_acc = reference.sample_many(times[k:])
            if ref_vel is not None and ref_acc is not None:
                ref_vel[k:], ref_acc[k:] = new_vel, new_acc
        if answered is not None and k > 0:
            assert answers is not None and delay is not None
            if not answers(k):
                # the live controller skipped this sample: no command, no law step
                answered[k] = False
                position[k], applied[k], effort[k] = m.position, m.effort, delay.in_effect
                raw[k], tde[k] = raw[k - 1], tde[k - 1]
                if m.velocity is not None:
                    velocity[k] = m.velocity
                reported = delay.step(None)
                continue
            if not answered[k - 1]:
                law.restore(resumed_history(
                    law, Sample(0, m.position, m.velocity, m.effort),
                    lambda back: ref_pos[max(k - back, 0)]))
        tau = step_law(ref_pos[k], m.position,
                       None if ref_vel is None else ref_vel[k],
                       None if ref_acc is None else ref_acc[k],
                       m.effort if use_measured_effort else None)
        position[k] = m.position
        applied[k] = m.effort
        if m.velocity is not None:
            velocity[k] = m.velocity
        effort[k] = tau
        raw[k] = law.effort_unsaturated
        tde[k] = law.time_delay_estimate
        if not all(map(math.isfinite, tau.tolist())):
            diverged, ticks = True, k + 1
            break
        if k in plant_ticks:
            assert events is not None
            plant.set_runtime_params(events.plant[k])
        if delay is None:
            step_plant(tau, period)
        else:
            reported = delay.step(tau)
            assert applied_at is not None
            for index, at_s in delay.applied:
                applied_at[index] = at_s
    return SimResult(law.name, period, plant.joint_names, times[:ticks], ref_pos[:ticks],
                     position[:ticks], velocity[:ticks], effort[:ticks], raw[:ticks],
                     tde[:ticks], applied[:ticks],
                     {'diverged': diverged, 'effort_limit': law.effort_limit.tolist()},
                     None if applied_at is None else applied_at[:ticks],
                     None if answered is None else answered[:ticks])


def check_joints(controller: Mapping[str, Any], plant: Plant) -> None:
    """The controller's ``joints`` (if given) must be the plant's, in the same order."""
    joints = controller.get('joints')
    if joints is not None and tuple(joints) != plant.joint_names:
        raise ConfigError(f'joints: controller config names {list(joints)!r}, the plant has '
                          f'{list(plant.joint_names)!r}')


def plant_effort_limit(controller: Mapping[str, Any], plant: Plant) -> dict[str, Any]:
    """``controller`` with the plant's drive limits (a MuJoCo model's actuator force ranges)
    as ``effort_limit`` when the controller config gives none."""
    limit = getattr(plant, 'effort_limit', None)
    if 'effort_limit' in controller or limit is None or not np.isfinite(limit).any():
        return dict(controller)
    return {**controller, 'effort_limit': [float(v) for v in limit]}


def effort_limit_notes(controller: Mapping[str, Any], plant: Plant) -> list[str]:
    """What a controller ``effort_limit`` above the plant's drive limits means: the drive
    clamps first, and the law (and its saturation counts) do not know it."""
    drive = getattr(plant, 'effort_limit', None)
    if 'effort_limit' not in controller or drive is None:
        return []
    limit = np.broadcast_to(np.asarray(controller['effort_limit'], dtype=float).reshape(-1),
                            (plant.n_joints,))
    above = [f'{name} ({limit[j]:g} > {drive[j]:g})'
             for j, name in enumerate(plant.joint_names) if limit[j] > drive[j]]
    if not above:
        return []
    return [f"effort_limit: the controller's is above the drive's on {', '.join(above)}: the "
            'drive clamps there, and the law and its saturation counts do not see it; set '
            "effort_limit to the drive's"]


def plant_watchdog(plant_params: Mapping[str, Any]) -> Watchdog:
    """The drive watchdog of the real-time plant node with ``plant_params``."""
    params = apply_defaults({k: v for k, v in plant_params.items()
                             if k in ('command_timeout', 'on_command_timeout')},
                            [spec for spec in PLANT_NODE_SPECS
                             if spec.name in ('command_timeout', 'on_command_timeout')])
    return Watchdog(float(params['command_timeout']), str(params['on_command_timeout']))


def simulate(controller: Mapping[str, Any], plant_params: Mapping[str, Any],
             duration_s: float, events: Sequence[Event] = (),
             latency: LatencyModel | None = None,
             progress: Callable[[float], None] | None = None) -> SimResult:
    """Build law, plant and reference from flat params (the params files) and run them as
    the live nodes do (module docstring), with ``events`` applied at their ticks and
    ``latency`` between each sample and its command's application; ``progress(t_s)`` as in
    :func:`run_closed_loop`."""
    plant = build_plant(plant_params)
    check_joints(controller, plant)
    period = controller.get('sample_period', 0.001)
    plant_period = plant_params.get('sample_period')
    if plant_period is not None and float(plant_period) != float(period):
        raise ConfigError(f'sample_period: controller {period!r} s, plant {plant_period!r} s; '
                          'they must agree')
    notes = effort_limit_notes(controller, plant)
    controller = plant_effort_limit(controller, plant)
    law = build_law(controller, plant.n_joints)
    reference: Any = Reference.from_params(controller, plant.n_joints)
    start = plant.measure().position
    gap = start_gap_warning(plant.joint_names, start, reference.sample(0.0).position)
    reference = blended(reference, controller, start)
    ticks = period_count(duration_s, law.sample_period)
    plant.expect_steps(ticks)
    schedule = EventSchedule(events, controller, plant, law.sample_period, ticks)
    result = run_closed_loop(law, plant, reference, duration_s, start='plant',
                             events=schedule, latency=latency,
                             use_measured_effort=bool(controller.get('use_measured_effort',
                                                                     True)),
                             progress=progress, watchdog=plant_watchdog(plant_params))
    result.meta['events'] = [{'time_s': e.time_s, 'name': e.name, 'value': e.value}
                             for e in events]
    result.meta['plant_notes'] = list(getattr(plant, 'notes', ())) + notes
    # said unless the blend takes the gap away
    result.meta['start_notes'] = ([gap] if gap and not isinstance(reference, BlendedReference)
                                  else [])
    return result
