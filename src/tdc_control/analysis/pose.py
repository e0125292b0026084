"""A whole analysis at a pose and over a region of poses and payloads.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from tdc_control.analysis.closed_loop import ClosedLoop, LoopSpec
from tdc_control.analysis.linear_plant import linearise, set_payload
from tdc_control.analysis.stability import STABILITY_TOLERANCE
from tdc_control.analysis.windows import (
    Window,
    critical_latency,
    edge_reason,
    m_bar_window,
    scale_window,
)

Array = np.ndarray


# ------------------------------------------------------------------ a whole analysis
@dataclass(frozen=True)
class PoseAnalysis:
    """The loop at one pose and payload."""

    pose: Array
    payload: float | None
    spectral_radius: float
    stable: bool
    windows: tuple[Window, ...]
    scale: Window
    critical_latency: float
    reasons: tuple[str, ...]
    mode_frequency_hz: float = math.nan
    mode_joints: Array = field(default_factory=lambda: np.zeros(0))
    held: Array = field(default_factory=lambda: np.zeros(0))

    def unstable_edge(self) -> str | None:
        """When unstable: 'upper' or 'lower' (which edge M̄ is beyond), else None."""
        if self.stable:
            return None
        side = self.scale.side()
        if side == 'above':
            return 'upper'
        if side == 'below':
            return 'lower'
        sides = [w.side() for w in self.windows]
        if 'above' in sides:
            return 'upper'
        if 'below' in sides:
            return 'lower'
        return 'none'

    def summary(self, joint_names: Sequence[str]) -> dict[str, Any]:
        windows = []
        for name, w, reason in zip(joint_names, self.windows, self.reasons):
            windows.append({'joint': name, 'm_bar': w.value, 'lower': w.lower, 'upper': w.upper,
                            'side': w.side(), 'binding': w.binding(), 'why': reason})
        return {'pose': self.pose.tolist(), 'payload': self.payload,
                'spectral_radius': self.spectral_radius, 'stable': self.stable,
                'dominant_mode': {'frequency_hz': self.mode_frequency_hz,
                                  'joint_motion': dict(zip(joint_names,
                                                           self.mode_joints.tolist()))},
                'unstable_edge': self.unstable_edge(),
                'scale_window': [self.scale.lower, self.scale.upper],
                'critical_latency_s': self.critical_latency,
                'windows_others_held_at': self.held.tolist(), 'windows': windows}


def _middle(window: Window) -> float:
    """A value well inside a window: the geometric mean of finite positive edges."""
    lower, upper = window.lower or 0.0, window.upper if window.upper is not None else math.inf
    if lower > 0 and math.isfinite(upper):
        return math.sqrt(lower * upper)
    return 2.0 * lower if lower > 0 else 0.5 * upper


def analyze_pose(loop: ClosedLoop, pose: Array, payload: float | None,
                 details: bool = True) -> PoseAnalysis:
    """ρ(F), stability, per-joint windows with reasons, the scale window, critical latency."""
    radius = loop.radius()
    stable = radius < 1.0 - STABILITY_TOLERANCE
    if not details:
        return PoseAnalysis(np.asarray(pose), payload, radius, stable, (),
                            Window(1.0, None, None), math.nan, ())
    scale = scale_window(loop)
    held = loop.m_bar
    if not stable and scale.exists:
        # Unstable: the per-joint windows with the others at the middle of the scale window
        # (a stable M̄ of the same shape), so each joint's edges still say where it must go.
        held = _middle(scale) * loop.m_bar
    windows = tuple(m_bar_window(loop, j, held) for j in range(loop.plant.n_joints))
    reasons = []
    for j, w in enumerate(windows):
        if not w.exists:
            reasons.append('no stable M̄ for this joint with the others held')
            continue
        edge = w.binding() if w.contains else ('upper' if w.side() == 'above' else 'lower')
        value = w.upper if edge == 'upper' else w.lower
        if value is None or not math.isfinite(value) or value <= 0:
            reasons.append(f'no finite {edge} edge on the scan')
        else:
            reasons.append(f'{edge} edge {value:.4g} binds: '
                           + edge_reason(loop, j, edge, value))
    pole, motion = loop.dominant_mode()
    frequency = abs(math.atan2(pole.imag, pole.real)) / (2.0 * math.pi
                                                          * loop.spec.law.sample_period)
    return PoseAnalysis(np.asarray(pose), payload, radius, stable, windows,
                        scale, critical_latency(loop), tuple(reasons),
                        frequency, motion, np.asarray(held, dtype=float))


# ------------------------------------------------------------------ a region and payloads
def pose_loops(plant: Any, spec: LoopSpec, poses: Array, payloads: Sequence[float | None]
               ) -> list[list[ClosedLoop]]:
    """ClosedLoop per payload (rows) and pose (columns) of a built plant model."""
    loops = []
    for payload in payloads:
        if payload is not None:
            set_payload(plant, payload)
        loops.append([ClosedLoop(linearise(plant, pose), spec) for pose in poses])
    return loops


@dataclass(frozen=True)
class RegionAnalysis:
    """The loop over poses × payloads: ρ everywhere, full figures at the nominal point (the
    first pose and payload) and at the worst (largest ρ)."""

    joint_names: tuple[str, ...]
    spec: LoopSpec
    poses: Array
    payloads: tuple[float | None, ...]
    radii: Array                       # (payloads, poses)
    nominal: PoseAnalysis
    worst: PoseAnalysis

    @property
    def stable(self) -> bool:
        return bool(np.all(self.radii < 1.0 - STABILITY_TOLERANCE))

    def summary(self) -> dict[str, Any]:
        names = self.joint_names
        out = self.nominal.summary(names)
        out.update({'law': self.spec.law.law, 'joints': list(names),
                    'sample_period': self.spec.law.sample_period,
                    'latency_s': self.spec.latency,
                    'use_measured_effort': self.spec.estimate == 'measured',
                    'tde_effort': self.spec.estimate,
                    'loop_delay_s': self.spec.loop_delay,
                    'm_bar_analysed': self.spec.law.m_bar.tolist()})
        out['region'] = {'poses': int(len(self.poses)),
                         'payloads': list(self.payloads),
                         'stable_everywhere': self.stable,
                         'max_spectral_radius': float(self.radii.max()),
                         'spectral_radius': self.radii.tolist(),
                         'worst': self.worst.summary(names)}
        return out


def analyze_region(plant: Any, spec: LoopSpec, poses: Array,
                   payloads: Sequence[float | None]) -> RegionAnalysis:
    """ρ over the region; windows, reasons and critical latency at the nominal and the worst
    pose and payload."""
    loops = pose_loops(plant, spec, poses, payloads)
    radii = np.array([[loop.radius() for loop in row] for row in loops])
    i, j = (int(v) for v in np.unravel_index(int(np.argmax(radii)), radii.shape))
    nominal = analyze_pose(loops[0][0], poses[0], payloads[0])
    worst = nominal if (i, j) == (0, 0) else analyze_pose(loops[i][j], poses[j], payloads[i])
    return RegionAnalysis(tuple(plant.joint_names), spec, np.asarray(poses),
                          tuple(payloads), radii, nominal, worst)
