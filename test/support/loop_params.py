"""The control loop in-process for the tests (no tests here): parameter sets, a fake wall
clock, an event log, samples and a plant that tracks exactly."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from tdc_control.loop.config import loop_specs
from tdc_control.loop.control_loop import ControlLoop, Outcome
from tdc_control.loop.envelope import Sample
from tdc_control.params import Params
from tdc_control.reference.generators import Reference
from tdc_control.sim.configs import load_configs


def default_params(**overrides: Any) -> Params:
    """The defaults of every parameter the loop reads, with ``overrides`` (dotted names via a
    dict)."""
    return {**{spec.name: spec.default for spec in loop_specs()}, **overrides}


PERIOD_NS = 1_000_000
CONFIG = Path(__file__).resolve().parents[2] / 'config'


def make_loop(**overrides: Any) -> tuple[ControlLoop, FakeClock, Events]:
    controller, _ = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    clock, events = FakeClock(), Events()
    params = default_params(**{**controller, 'state_timeout': 0.3, **overrides})
    return ControlLoop(params, 1, clock=clock, log=events), clock, events


def sample(k: int, position: float = 0.0, velocity: float | None = 0.0,
           effort: float | None = 0.0, base_ns: int = 0) -> Sample:
    def vec(value: float | None) -> np.ndarray | None:
        return None if value is None else np.array([value])
    return Sample(base_ns + k * PERIOD_NS, np.array([position]), vec(velocity), vec(effort))


def run(loop: ControlLoop, clock: FakeClock, ticks: range, base_ns: int = 0,
        last: float = 0.0) -> list[np.ndarray]:
    """Feed a plant that tracks eq33 exactly and reports as effort the last command
    (``last`` before the first of ``ticks``)."""
    reference = Reference('eq33', 1)
    efforts: list[np.ndarray] = []
    for k in ticks:
        clock.now += 1e-3
        ref = reference.sample(k * 1e-3)
        result = loop.tick(sample(k, float(ref.position[0]), float(ref.velocity[0]), last,
                                  base_ns))
        assert result.outcome is Outcome.COMMAND and result.effort is not None
        efforts.append(result.effort.copy())
        last = float(result.effort[0])
    return efforts


class FakeClock:
    """Wall time (s) that moves only when told to."""

    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


class Events:
    """An EventLog that keeps what it is told."""

    def __init__(self) -> None:
        self.said: list[tuple[int, str, str | None]] = []

    def __call__(self, level: int, text: str, throttle_key: str | None) -> None:
        self.said.append((level, text, throttle_key))

    def texts(self, level: int) -> list[str]:
        return [text for lvl, text, _ in self.said if lvl == level]
