"""The plant's kernel is ready before a driver's first tick (no compile or cache load on the
real-time path), and warming it up changes nothing of the plant."""

from __future__ import annotations

import pytest

from tdc_plant_sim.arm_1dof import Arm1Dof
from tdc_plant_sim.drivers import DRIVERS

L = 0.001


class RecordingArm(Arm1Dof):
    """An arm that notes each warm-up and step, in order."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, float]] = []
        super().__init__()

    def warm_up(self, duration_s: float) -> None:
        self.calls.append(('warm_up', duration_s))
        super().warm_up(duration_s)

    def step(self, effort: object, duration: float) -> None:
        self.calls.append(('step', duration))
        super().step(effort, duration)


@pytest.mark.parametrize('mode', sorted(DRIVERS))
def test_driver_warms_the_plant_up_for_its_period_before_any_step(mode: str) -> None:
    arm = RecordingArm()
    DRIVERS[mode](arm, L, 10, 0.05, 0.1)
    assert arm.calls == [('warm_up', L)]


def test_arm_warm_up_leaves_the_state_and_its_first_step_compiles_nothing() -> None:
    import numba

    from tdc_plant_sim.arm_1dof import substeps
    arm = Arm1Dof()
    arm.step([3.0], L)                      # the arm away from its initial rest
    before = arm.state
    # a dispatcher of its own, nothing compiled yet (the shared one may be, by other tests)
    kernel = arm._substeps = numba.njit(substeps)
    assert not kernel.signatures
    arm.warm_up(L)
    assert arm.state == before
    compiled = list(kernel.signatures)
    assert len(compiled) == 1
    arm.step([9.80665], L)
    # a step passes the warm-up's argument types: it found the overload ready
    assert list(kernel.signatures) == compiled
