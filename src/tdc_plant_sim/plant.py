"""The interface every plant model offers to the closed loop and to the plant node."""

from __future__ import annotations

import abc
from collections.abc import Mapping
from typing import Any, ClassVar, NamedTuple, Protocol, runtime_checkable

import numpy as np

from tdc_control.params import ParamSpec

Array = np.ndarray


class Measurement(NamedTuple):
    """What the sensors report at a sample: position (rad), velocity (rad/s, None where the
    plant has no velocity sensor) and the effort applied over the last period. (Immutable;
    a NamedTuple, made once per period by every plant: a third of a frozen dataclass's
    construction cost.)"""

    position: Array
    velocity: Array | None
    effort: Array


class Plant(abc.ABC):
    """A plant stepped one control period at a time under a zero-order-hold input."""

    model: ClassVar[str]
    SPECS: ClassVar[tuple[ParamSpec, ...]]
    # Parameters that may change while the plant runs (payloads); the rest are structural.
    RUNTIME_PARAMS: ClassVar[tuple[str, ...]] = ()

    joint_names: tuple[str, ...]

    @property
    def n_joints(self) -> int:
        return len(self.joint_names)

    @classmethod
    @abc.abstractmethod
    def from_params(cls, params: Mapping[str, Any]) -> Plant:
        """Build from flat parameters (params-file names); missing ones take defaults."""

    @abc.abstractmethod
    def reset(self, position: Any) -> None:
        """Put the plant at rest at ``position`` (rad), held: the applied effort is the one
        that holds it there (:meth:`holding_effort`)."""

    @abc.abstractmethod
    def holding_effort(self, position: Any) -> Array:
        """The effort that holds the plant at rest at ``position``."""

    @abc.abstractmethod
    def step(self, effort: Any, duration: float) -> None:
        """Apply ``effort`` (zero-order hold) for ``duration`` seconds."""

    @abc.abstractmethod
    def measure(self) -> Measurement:
        """The sensors' reading now."""

    def warm_up(self, duration_s: float) -> None:
        """Load or compile now what a step of ``duration_s`` will run (a numba kernel),
        leaving the state as it is, so the first step of a real-time run is not the one
        that pays it (a third of a second for a numba kernel loaded from its disk cache).
        The default: nothing to do."""

    def expect_steps(self, count: int | None) -> None:
        """A hint before the first step: about ``count`` steps follow (None: open-ended, a
        node's run). A model whose integrator can be compiled decides here whether compiling
        pays for the run; by default nothing."""

    def set_runtime_params(self, params: Mapping[str, Any]) -> None:
        """Change run-time parameters (e.g. a payload); the state is kept."""
        unknown = set(params) - set(self.RUNTIME_PARAMS)
        if unknown:
            raise ValueError(f'{", ".join(sorted(unknown))}: not changeable at run time for '
                             f'model {self.model} (run-time: {", ".join(self.RUNTIME_PARAMS)})')


@runtime_checkable
class HasMassMatrix(Protocol):
    """A plant that knows its joint-space mass matrix (``tdc tune`` picks M̄ from it)."""

    def mass_matrix(self, position: Any) -> Array:
        """M(θ) (kg·m²) at ``position`` (rad), n × n, symmetric positive definite."""
        ...


@runtime_checkable
class HasJointLimits(Protocol):
    """A plant with a configuration range (the workspace ``tdc tune`` samples)."""

    def joint_limits(self) -> tuple[Array, Array]:
        """(lower, upper) per joint (rad)."""
        ...


@runtime_checkable
class InertiaModel(HasMassMatrix, HasJointLimits, Protocol):
    """Both: M(θ) over a workspace."""


def joint_names_from(params: Mapping[str, Any], default: tuple[str, ...]) -> tuple[str, ...]:
    """The ``joints`` parameter as a tuple of distinct non-empty names."""
    names = params.get('joints', list(default))
    if isinstance(names, str) or not all(isinstance(n, str) and n for n in names):
        raise ValueError(f'joints: {names!r} must be a list of non-empty joint names')
    if len(set(names)) != len(names):
        raise ValueError(f'joints: {names!r} has duplicate names')
    return tuple(names)
