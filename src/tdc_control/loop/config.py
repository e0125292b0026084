"""The control loop's configuration: the law, the reference and the loop's own parameters,
built and checked as one (:func:`build_config`).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from tdc_control.laws import Law, build_law, law_specs
from tdc_control.laws.tde_effort import resolve_tde_effort
from tdc_control.loop.envelope import Envelope, joint_ranges
from tdc_control.loop.node_specs import LOOP_SPECS, REFERENCE_MODES
from tdc_control.loop.validation import validate_params
from tdc_control.params import (
    Params,
    ParamSpec,
    check_choice,
    finite_float,
    positive_float,
)
from tdc_control.reference.blend import BLEND_SPECS
from tdc_control.reference.generators import (
    REFERENCE_SPECS,
    Reference,
)
from tdc_control.reference.trajectory import (
    TrajectoryOptions,
)


@dataclass
class Config:
    """A checked configuration: the law object and reference generator built from it."""

    params: Params
    law: Law
    generator: Reference
    mode: str
    trajectory: TrajectoryOptions
    reference_timeout: float
    state_timeout: float
    max_stamp_gap_ns: int
    use_measured_effort: bool          # the law's estimate reads joint_states.effort
    envelope: Envelope
    tde_note: str = ''                 # a deprecation note on use_measured_effort, or ''


def loop_specs() -> tuple[ParamSpec, ...]:
    """Every parameter a :class:`ControlLoop` reads: the loop's, the laws', the reference's."""
    return LOOP_SPECS + law_specs() + REFERENCE_SPECS + BLEND_SPECS


def build_config(params: Params, n_joints: int) -> Config:
    """Build and check everything a configuration implies; ValueError (a
    :class:`~tdc_control.params.ConfigError`) names what is wrong.

    The whole set is checked first (:func:`~tdc_control.loop.validation.validate_params`): every
    parameter's rule, those of the laws not in use too, so that a value stored unchecked
    cannot break a later law switch. ``max_stamp_gap`` < 0 means 10·L, 0 disables the gap
    check.
    """
    # build_active_law=False: it is built just below (one LQR design per change, not two)
    validate_params(params, n_joints, build_active_law=False)
    law = build_law(params, n_joints)
    generator = Reference.from_params(params, n_joints)
    mode = check_choice('reference.mode', params['reference.mode'], REFERENCE_MODES)
    gap = finite_float('max_stamp_gap', params['max_stamp_gap'])
    if gap < 0.0:
        gap = 10.0 * law.sample_period
    low, high = joint_ranges('trajectory_position_limits',
                             params['trajectory_position_limits'], n_joints)
    trajectory = TrajectoryOptions.from_params(params)
    if np.isfinite(low).any() or np.isfinite(high).any():
        trajectory = dataclasses.replace(trajectory, position_low=tuple(low.tolist()),
                                         position_high=tuple(high.tolist()))
    return Config(params, law, generator, mode, trajectory,
                  positive_float('reference.timeout', params['reference.timeout']),
                  positive_float('state_timeout', params['state_timeout']),
                  int(round(gap * 1e9)), law.tde.reads_measured,
                  Envelope.from_params(params, n_joints), resolve_tde_effort(params)[1])


class ConfigQueue:
    """Configurations checked and waiting for a tick: a staged one (the parameters of one
    SetParameters request, which rclpy hands over one at a time, reach the law at one tick)
    and a pending one, swapped in at the next tick."""

    def __init__(self) -> None:
        self.staged: Config | None = None
        self.pending: Config | None = None

    def stage(self, changes: Mapping[str, Any], applied: Config, n_joints: int) -> Config:
        """``changes`` on top of the newest configuration (staged, pending or ``applied``),
        checked (ValueError, nothing staged) and held until :meth:`commit`."""
        base = (self.staged or self.pending or applied).params
        config = build_config({**base, **changes}, n_joints)
        self.staged = config
        return config

    def commit(self) -> None:
        if self.staged is not None:
            self.pending, self.staged = self.staged, None

    def take(self) -> Config:
        """The pending configuration, now applied (the queue is empty after it)."""
        config, self.pending = self.pending, None
        assert config is not None
        return config
