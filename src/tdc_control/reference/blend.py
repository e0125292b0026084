"""A start far from the reference: said, and optionally blended away (no ROS import).

A plant that starts away from θ_d(0) — a MuJoCo model at its qpos0, a reference about another
pose — makes the law start with that error: a start transient with saturation and, for TDC,
the chatter it excites, which the run metrics then report without the cause. Two answers:

- :func:`start_gap_warning`: one line naming every joint whose start is more than
  ``START_GAP_WARN_RAD`` from θ_d(0), with both values (``tdc sim`` prints it).
- ``reference.start_from_state`` (with ``reference.blend_time`` T): θ_d is replaced by
  :class:`BlendedReference`, which starts where the plant is and joins the configured
  reference at T, as joint_trajectory_controller starts a trajectory from the current
  state: θ_b(t) = θ_d(t) + Δ·(1 − σ(t/T)), Δ = θ(0) − θ_d(0), σ(u) = 10u³ − 15u⁴ + 6u⁵
  (σ, σ′, σ″ are 0 at u = 0 and σ = 1, σ′ = σ″ = 0 at u = 1), so θ_b(0) = θ(0), θ̇_b(0) =
  θ̇_d(0), and from T on θ_b = θ_d with continuous velocity and acceleration.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from tdc_control.params import ParamSpec
from tdc_control.reference.generators import Reference, ReferenceSample

Array = np.ndarray

# Above this gap (rad, about 6°) between a joint's start and θ_d(0), the start is reported.
START_GAP_WARN_RAD = 0.1

BLEND_SPECS: tuple[ParamSpec, ...] = (
    ParamSpec('reference.start_from_state', False, 'bool',
              'Start θ_d where the plant is and join the configured reference smoothly '
              'within reference.blend_time (as joint_trajectory_controller starts from the '
              'current state).'),
    ParamSpec('reference.blend_time', 2.0, 'double',
              'Time T (s) in which a reference.start_from_state start joins the configured '
              'reference.', gt=0.0),
)


def start_gap_warning(joints: Sequence[str], start_rad: Any, reference_start_rad: Any,
                      threshold_rad: float = START_GAP_WARN_RAD) -> str | None:
    """One line naming each joint that starts more than ``threshold_rad`` from θ_d(0), its
    start and θ_d(0); None when every joint starts near it."""
    start = np.asarray(start_rad, dtype=float).reshape(-1)
    target = np.asarray(reference_start_rad, dtype=float).reshape(-1)
    far = [f'{name} at {start[j]:.4g} rad, θ_d(0) = {target[j]:.4g} rad'
           for j, name in enumerate(joints) if abs(start[j] - target[j]) > threshold_rad]
    if not far:
        return None
    return (f'the plant starts far from the reference ({"; ".join(far)}; more than '
            f'{threshold_rad:g} rad apart): the law starts with that error (a start '
            'transient, saturation); reference.start_from_state: true blends from the start '
            'into the reference within reference.blend_time')


def region_start_warning(region: str | None, controller: Mapping[str, Any], plant: Any
                         ) -> str | None:
    """For ``--region reference`` (``tdc analyze``, ``tdc tune``): the plant's start gap
    (:func:`start_gap_warning`), whose transient passes through poses that region leaves
    out; None for another region or a start near θ_d(0)."""
    if region != 'reference':
        return None
    reference = Reference.from_params(controller, plant.n_joints)
    gap = start_gap_warning(plant.joint_names, plant.measure().position,
                            reference.sample(0.0).position)
    return None if gap is None else (f'{gap}; the run passes through poses between the start '
                                     'and θ_d(0), which --region reference leaves out')


def _smoothstep(u: Array) -> tuple[Array, Array, Array]:
    """σ(u), σ′(u), σ″(u) of the quintic smoothstep, u clipped to [0, 1]."""
    u = np.clip(u, 0.0, 1.0)
    inside = (u > 0.0) & (u < 1.0)
    sigma = u**3 * (10.0 - 15.0 * u + 6.0 * u * u)
    d1 = np.where(inside, 30.0 * u * u * (1.0 - u) ** 2, 0.0)
    d2 = np.where(inside, 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u), 0.0)
    return sigma, d1, d2


class BlendedReference:
    """``reference`` started at ``start_rad`` and joined at ``blend_s`` (module docstring);
    the interface of :class:`~tdc_control.reference.generators.Reference` the loops sample."""

    def __init__(self, reference: Reference, start_rad: Any, blend_s: float) -> None:
        self.reference = reference
        self.n_joints = reference.n_joints
        self.blend_s = float(blend_s)
        start = np.asarray(start_rad, dtype=float).reshape(-1)
        self.gap = start - reference.sample(0.0).position

    @property
    def has_derivatives(self) -> bool:
        return self.reference.has_derivatives

    @property
    def generator(self) -> str:
        return self.reference.generator

    def sample(self, time_s: float) -> ReferenceSample:
        position, velocity, acceleration = self.sample_many(np.array([time_s]))
        return ReferenceSample(position[0], None if velocity is None else velocity[0],
                               None if acceleration is None else acceleration[0])

    def sample_many(self, times_s: Array) -> tuple[Array, Array | None, Array | None]:
        times = np.asarray(times_s, dtype=float).reshape(-1, 1)
        position, velocity, acceleration = self.reference.sample_many(times.reshape(-1))
        sigma, d1, d2 = _smoothstep(times / self.blend_s)
        position = position + self.gap * (1.0 - sigma)
        if velocity is not None:
            velocity = velocity - self.gap * d1 / self.blend_s
        if acceleration is not None:
            acceleration = acceleration - self.gap * d2 / self.blend_s**2
        return position, velocity, acceleration


def blended(reference: Reference, params: Mapping[str, Any], start_rad: Any
            ) -> Reference | BlendedReference:
    """``reference`` blended from ``start_rad`` if ``reference.start_from_state`` is set."""
    specs = {spec.name: spec for spec in BLEND_SPECS}
    if not specs['reference.start_from_state'].check(
            params.get('reference.start_from_state', False)):
        return reference
    blend_s = specs['reference.blend_time'].check(params.get('reference.blend_time', 2.0))
    return BlendedReference(reference, start_rad, blend_s)
