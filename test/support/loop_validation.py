"""Shared pieces of the loop-analysis validation tests: models, runs, a chatter criterion.

Not a test module (no ``test_`` prefix): imported by test_loop_analysis.py.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from tdc_control.latency.model import LatencyModel
from tdc_control.params_files import load_params_file
from tdc_control.sim.simulate import simulate

ROOT = Path(__file__).resolve().parents[2]
CONFIG = ROOT / 'config'
MODELS = ROOT / 'test' / 'models'
PERIOD = 0.001
CUTOFF_HZ = 10.0          # the probe reference is 0.5 Hz: effort above this is chatter
# High-frequency effort below this RMS is no chatter (the probe's own harmonics, integration
# noise); above VIOLENT_NM it is chatter whether or not it still grows (limited by the arm).
FLOOR_NM = 0.05
VIOLENT_NM = 100.0
GROWTH = 1.2              # an unstable mode grows by more than this from one second to the next


def arm6_resolved(tmp_dir: Path) -> Path:
    """config/models/arm6.xml integrated by RK4 at 0.1 ms (the shipped 0.5 ms semi-implicit
    step alters the discrete plant the loop sees) and without Coulomb friction."""
    text = (CONFIG / 'models' / 'arm6.xml').read_text()
    text = text.replace('timestep="0.0005"', 'timestep="0.0001"').replace(
        'integrator="implicitfast"', 'integrator="RK4"')
    import re
    text = re.sub(r'frictionloss="[0-9.]+"', 'frictionloss="0"', text)
    path = tmp_dir / 'arm6_rk4.xml'
    path.write_text(text)
    return path


@dataclass(frozen=True)
class Case:
    """A plant (flat params) with a pose, gains and an inertia direction to scale."""

    name: str
    plant: dict[str, Any]
    pose: np.ndarray
    k_d: list[float]
    k_p: list[float]


def mujoco_case(name: str, path: Path, joints: list[str], pose: list[float],
                k_d: list[float], k_p: list[float], payload: float | None = None) -> Case:
    plant = {'model': 'mujoco', 'mujoco.model': str(path), 'joints': joints,
             'sample_period': PERIOD, 'mujoco.payload_body': 'payload',
             'initial_position': pose}
    if payload is not None:
        plant['mujoco.payload_mass'] = payload
    return Case(name, plant, np.array(pose, dtype=float), k_d, k_p)


def arm_2link_case() -> Case:
    plant = load_params_file(CONFIG / 'arm_2link.yaml')
    plant.update({'coulomb_friction': [0.0, 0.0], 'substeps': 100})
    return Case('arm_2link', plant, np.array([0.3, 0.4]), [10.0, 10.0], [25.0, 25.0])


def controller(case: Case, law: str, m_bar: np.ndarray, amplitude: float = 0.02,
               pose: np.ndarray | None = None) -> dict[str, Any]:
    n = len(case.pose)
    centre = case.pose if pose is None else pose
    return {'law': law, 'joints': list(case.plant.get('joints', [f'joint{j + 1}'
                                                               for j in range(n)])),
            'sample_period': PERIOD, 'm_bar': list(map(float, m_bar)), 'k_d': case.k_d,
            'k_p': case.k_p, 'effort_limit': [1e6], 'use_measured_effort': True,
            'reference.generator': 'sine', 'reference.amplitude': [amplitude],
            'reference.frequency': [0.5], 'reference.offset': list(map(float, centre))}


def high_frequency_rms(effort: np.ndarray, start_s: float, stop_s: float) -> float:
    """RMS (N·m, worst joint) of the effort's content above CUTOFF_HZ in [start, stop) s,
    from an FFT of each joint's effort (Parseval, one-sided)."""
    segment = effort[int(round(start_s / PERIOD)):int(round(stop_s / PERIOD))]
    segment = segment - segment.mean(axis=0)
    spectrum = np.fft.rfft(segment, axis=0)
    freqs = np.fft.rfftfreq(len(segment), PERIOD)
    power = 2.0 * np.sum(np.abs(spectrum[freqs > CUTOFF_HZ])**2, axis=0) / len(segment)**2
    return float(np.sqrt(power.max()))


@dataclass(frozen=True)
class Verdict:
    diverged: bool
    early_nm: float         # high-frequency effort RMS over [1, 2) s
    late_nm: float          # over [2, 3) s
    late_error_rad: float

    @property
    def clean(self) -> bool:
        """Tracking, no divergence, and the high-frequency effort is below the floor or
        decaying (a stable loop's transient)."""
        return (not self.diverged and self.late_error_rad < 0.01 and self.late_nm < VIOLENT_NM
                and (self.late_nm < FLOOR_NM or self.late_nm < self.early_nm))

    @property
    def chatters(self) -> bool:
        """Diverged, violent high-frequency effort, or high-frequency effort above the floor
        that grows (an unstable mode)."""
        return self.diverged or not math.isfinite(self.late_nm) or self.late_nm > VIOLENT_NM or (
            self.late_nm > FLOOR_NM and self.late_nm > GROWTH * self.early_nm)


def run(case: Case, law: str, m_bar: np.ndarray, latency_s: float = 0.0,
        duration_s: float = 3.0, plant_changes: dict[str, Any] | None = None,
        pose: np.ndarray | None = None, amplitude: float = 0.02) -> Verdict:
    plant = {**case.plant, **(plant_changes or {})}
    if pose is not None:
        plant['initial_position'] = list(map(float, pose))
    result = simulate(controller(case, law, m_bar, amplitude, pose), plant, duration_s,
                      latency=LatencyModel('constant', latency_s) if latency_s else None)
    if result.diverged or len(result.effort) < int(duration_s / PERIOD):
        return Verdict(True, math.inf, math.inf, math.inf)
    late_error = float(np.abs(result.error[-1000:]).max())
    return Verdict(False, high_frequency_rms(result.effort, 1.0, 2.0),
                   high_frequency_rms(result.effort, 2.0, 3.0), late_error)


def rms_error(case: Case, law: str, m_bar: np.ndarray, pose: np.ndarray,
              plant_changes: dict[str, Any], amplitude: float, duration_s: float = 3.0
              ) -> float:
    plant = {**case.plant, **plant_changes, 'initial_position': list(map(float, pose))}
    result = simulate(controller(case, law, m_bar, amplitude, pose), plant, duration_s)
    if result.diverged:
        return math.inf
    return float(np.sqrt(np.mean(result.error[500:]**2)))
