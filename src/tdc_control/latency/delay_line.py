"""The transport delay between a controller and its plant as a pure delay line
(:class:`DelayLine`): each command takes effect its latency after its sample, the previous
one held until then, and the plant reports the period-mean effort; with a
:class:`Watchdog`, the real-time plant node's drive watchdog too.
"""

from __future__ import annotations

from typing import Any, NamedTuple

import numpy as np

from tdc_control.latency.model import (
    NEVER_ARRIVED_S,
    ROS2_CONTROL,
    LatencyModel,
    plant_time_quantum,
)
from tdc_control.params import ConfigError

Array = np.ndarray


class Watchdog(NamedTuple):
    """The drive watchdog of ``tdc_plant_sim`` in real time (``command_timeout`` (s),
    ``on_command_timeout``): a period that ends more than ``timeout_s`` after the last
    command arrived is not stepped (``brake``: the arm stopped and held where it was, until a
    command arrives) or stepped under the static holding effort (``hold``) or none
    (``zero``)."""

    timeout_s: float
    action: str


class DelayLine:
    """Commands in, plant stepped through the period's segments, reported effort out."""

    def __init__(self, model: LatencyModel, period: float, plant: Any,
                 watchdog: Watchdog | None = None) -> None:
        if (model.distribution == 'bag_sequence' and model.period_s > 0
                and abs(model.period_s - period) > 1e-6 * period):
            # one latency per tick: at another L they would fall on other instants
            raise ConfigError(f'latency: {model.describe()}: the run was recorded at L = '
                              f'{model.period_s * 1e3:g} ms, this one has L = '
                              f'{period * 1e3:g} ms (sample_period); bag-sequence replays it '
                              'tick by tick at its own L (bag: resamples its latencies at '
                              'any L)')
        self.model = model
        self.period = float(period)
        self.plant = plant
        self.quantum = plant_time_quantum(plant, self.period)
        self._draw = ((lambda: self.period) if model.distribution == ROS2_CONTROL
                      else model.generator())
        self._in_effect = np.asarray(plant.measure().effort, dtype=float).copy()
        self._in_effect_index = -1
        self._index = 0                 # commands sent so far: one per period stepped
        # (arrival time from the start of the present period (s), command index, effort)
        self._pending: list[tuple[float, int, Array]] = []
        # the commands that took effect in the last period stepped: (command index, the
        # time it took effect (s, from the start of the run)), as the plant node reports
        self.applied: list[tuple[int, float]] = []
        self.watchdog = watchdog
        self.watchdog_trips = 0
        self._tripped = False
        self._last_arrival_s = 0.0          # the run starts on its first command

    def _round(self, offset: float) -> float:
        if self.quantum <= 0:
            return offset
        return round(offset / self.quantum) * self.quantum

    def step(self, effort: Any) -> Array:
        """Send τ(k) (computed now, at the sample) and advance the plant one period; ``None``:
        no command answers this sample (the latency drawn for it is spent all the same, so a
        sequence stays on its ticks), as for a command whose latency is ``NEVER_ARRIVED_S``.

        Returns the period's mean effort as the plant reported it for each segment (what the
        real-time plant node reports in joint_states.effort).
        """
        arrival = self._round(self._draw())
        if effort is not None and arrival < NEVER_ARRIVED_S:
            command = np.asarray(effort, dtype=float).copy()
            self._pending.append((arrival, self._index, command))
        self._index += 1
        self._pending.sort(key=lambda item: (item[0], item[1]))
        start = (self._index - 1) * self.period          # this period's (s, from the run's)
        self.applied = []
        if self.watchdog is not None and self._silent(start):
            # nothing arrives in this period: every pending command comes later
            self._pending = [(arrival - self.period, index, value)
                             for arrival, index, value in self._pending]
            return self._timed_out()
        elapsed = 0.0
        mean = np.zeros_like(self._in_effect)
        keep: list[tuple[float, int, Array]] = []
        for arrival, index, value in self._pending:
            if arrival >= self.period - 1e-12 * self.period:
                keep.append((arrival - self.period, index, value))
                continue
            if index < self._in_effect_index:
                continue                                    # stale: a newer one is in effect
            if arrival > elapsed:
                mean += self._advance(arrival - elapsed)
                elapsed = arrival
            self._in_effect, self._in_effect_index = value, index
            self.applied.append((index, start + elapsed))
        if self.period > elapsed:
            mean += self._advance(self.period - elapsed)
        self._pending = keep
        return mean / self.period

    def _silent(self, start: float) -> bool:
        """Whether this period ends more than the watchdog's timeout after the last command
        arrived (any command, a stale one too, resets it as the plant node's does)."""
        arrivals = [arrival for arrival, _, _ in self._pending
                    if arrival < self.period - 1e-12 * self.period]
        if arrivals:
            self._last_arrival_s = start + max(arrivals)
            self._tripped = False
            return False
        assert self.watchdog is not None
        return start + self.period - self._last_arrival_s > self.watchdog.timeout_s

    def _timed_out(self) -> Array:
        """The period under the tripped watchdog (:class:`Watchdog`)."""
        assert self.watchdog is not None
        position = self.plant.measure().position
        if not self._tripped:
            self._tripped = True
            self.watchdog_trips += 1
            if self.watchdog.action == 'brake':
                self.plant.reset(position)
                self._in_effect = np.asarray(self.plant.measure().effort, dtype=float).copy()
            elif self.watchdog.action == 'hold':
                self._in_effect = np.asarray(self.plant.holding_effort(position), dtype=float)
            else:
                self._in_effect = np.zeros_like(self._in_effect)
        if self.watchdog.action == 'brake':
            return self._in_effect.copy()                  # held: not stepped
        return self._advance(self.period) / self.period

    def _advance(self, duration: float) -> Array:
        """Step the plant under the command in effect; the reported effort × duration."""
        if self.quantum > 0:
            duration = max(self.quantum, round(duration / self.quantum) * self.quantum)
        self.plant.step(self._in_effect, duration)
        return np.asarray(self.plant.measure().effort, dtype=float) * duration

    @property
    def in_effect(self) -> Array:
        return self._in_effect
