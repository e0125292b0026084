"""The in-process closed loop: law + plant + reference at period L, deterministic.

A run starts as paper 000's does: the plant at rest at θ(0) = θ_d(0), held by the effort
that holds it there (for the arm m·g·l·cos θ(0)), and the law reset from that state. At each
tick k (t = k·L) the sensors are read, the law computes τ(k) from θ_d(k) and θ(k) (and the
effort the plant reports it applied over the last period), and the plant is stepped one
period under τ(k) held constant (zero-order hold).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tdc_control.laws import Law, build_law
from tdc_control.params import period_count, positive_float
from tdc_control.reference import Reference
from tdc_plant_sim import build_plant
from tdc_plant_sim.plant import Plant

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


# A loop whose position leaves this bound (rad) has blown up; the run stops there.
DIVERGENCE_BOUND_RAD = 1e6


def run_closed_loop(law: Law, plant: Plant, reference: Reference, duration_s: float,
                    use_reference_derivatives: bool = True) -> SimResult:
    """Run ``law`` on ``plant`` tracking ``reference`` for ``duration_s`` seconds.

    An unstable loop is stopped at the first tick whose position or effort is non-finite or
    beyond ``DIVERGENCE_BOUND_RAD``; the result then has ``diverged`` set and ends there.
    """
    duration_s = positive_float('duration', duration_s)
    if law.n_joints != plant.n_joints or reference.n_joints != plant.n_joints:
        raise ValueError(f'joints: law has {law.n_joints}, reference {reference.n_joints}, '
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

    plant.reset(ref_pos[0])
    law.reset(plant.measure().position, plant.holding_effort(ref_pos[0]))
    step_law, step_plant, measure = law.step, plant.step, plant.measure
    diverged = False
    for k in range(ticks):
        m = measure()
        if not np.all(np.abs(m.position) < DIVERGENCE_BOUND_RAD):
            diverged, ticks = True, k
            break
        tau = step_law(ref_pos[k], m.position,
                       None if ref_vel is None else ref_vel[k],
                       None if ref_acc is None else ref_acc[k], m.effort)
        position[k] = m.position
        applied[k] = m.effort
        if m.velocity is not None:
            velocity[k] = m.velocity
        effort[k] = tau
        raw[k] = law.effort_unsaturated
        tde[k] = law.time_delay_estimate
        if not np.all(np.isfinite(tau)):
            diverged, ticks = True, k + 1
            break
        step_plant(tau, period)
    return SimResult(law.name, period, plant.joint_names, times[:ticks], ref_pos[:ticks],
                     position[:ticks], velocity[:ticks], effort[:ticks], raw[:ticks],
                     tde[:ticks], applied[:ticks], {'diverged': diverged})


def check_joints(controller: Mapping[str, Any], plant: Plant) -> None:
    """The controller's ``joints`` (if given) must be the plant's, in the same order."""
    joints = controller.get('joints')
    if joints is not None and tuple(joints) != plant.joint_names:
        raise ValueError(f'joints: controller config names {list(joints)!r}, the plant has '
                         f'{list(plant.joint_names)!r}')


def simulate(controller: Mapping[str, Any], plant_params: Mapping[str, Any],
             duration_s: float) -> SimResult:
    """Build law, plant and reference from flat params (the params files) and run them."""
    plant = build_plant(plant_params)
    check_joints(controller, plant)
    period = controller.get('sample_period', 0.001)
    plant_period = plant_params.get('sample_period')
    if plant_period is not None and float(plant_period) != float(period):
        raise ValueError(f'sample_period: controller {period!r} s, plant {plant_period!r} s; '
                         'they must agree')
    law = build_law(controller, plant.n_joints)
    reference = Reference.from_params(controller, plant.n_joints)
    return run_closed_loop(law, plant, reference, duration_s)
