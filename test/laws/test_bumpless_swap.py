"""Law swaps mid-run are bumpless: in-process, every ordered pair of laws.

The swap is done as the controller node does it: the new law ``restore()``-s the old law's
``history()`` at a tick. The effort steps of the first ticks after the swap are bounded by
the steps the loop was making before it (the successor starts under a slew limit from the
applied effort); TDCIM ↔ iPID (one family, the same τ) change nothing at all.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from tdc_control.laws import LAWS, Law, build_law
from tdc_control.reference.generators import Reference
from tdc_control.sim.configs import load_configs
from tdc_plant_sim import build_plant

SWAP_TICK = 400
WINDOW = 50          # ticks before the swap whose steps set the bound


def _run(config: str, plant_file: str, first: str, second: str | None,
         ticks: int = SWAP_TICK + 10, slew: bool = True) -> np.ndarray:
    """Efforts of a run of law ``first`` swapped to ``second`` at SWAP_TICK."""
    controller, plant_params = load_configs(config, plant_file, [f'law={first}'])
    plant = build_plant(plant_params)
    n = plant.n_joints
    reference = Reference.from_params(controller, n)
    period = float(controller['sample_period'])
    ref = reference.sample_many(np.arange(ticks) * period)[0]
    plant.reset(ref[0])
    law: Law = build_law(controller, n)
    law.reset(plant.measure().position, plant.holding_effort(ref[0]))
    efforts = []
    for k in range(ticks):
        if k == SWAP_TICK and second is not None:
            successor = build_law({**controller, 'law': second}, n)
            if not slew:
                successor.SLEW_TICKS = 0      # type: ignore[misc]  # the limit off
            successor.restore(law.history())
            law = successor
        m = plant.measure()
        tau = law.step(ref[k], m.position, applied_effort=m.effort)
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= law.effort_limit)
        efforts.append(tau.copy())
        plant.step(tau, period)
    return np.array(efforts)


CASES = [('config/filtered_tdc.yaml', 'config/azimuth_stage.yaml'),
         ('config/tdcim.yaml', 'config/arm_1dof.yaml')]


@pytest.mark.parametrize('config,plant_file', CASES)
@pytest.mark.parametrize('first,second', list(itertools.permutations(LAWS, 2)))
def test_swap_between_every_pair_is_bumpless(config: str, plant_file: str, first: str,
                                                   second: str) -> None:
    """The first three steps after a swap are at most 4× the largest step
    of the 50 ticks before it (the slew limit doubles per tick from the last step)."""
    efforts = _run(config, plant_file, first, second)
    steps = np.abs(np.diff(efforts, axis=0)).max(axis=1)   # steps[k] = |τ(k+1) − τ(k)|
    before = steps[SWAP_TICK - 1 - WINDOW:SWAP_TICK - 1].max()
    after = steps[SWAP_TICK - 1:SWAP_TICK + 2]
    assert before > 0.0
    assert after.max() <= 4.0 * before * (1 + 1e-9), (after, before)


@pytest.mark.parametrize('first,second', [('tdcim', 'ipid'), ('ipid', 'tdcim')])
def test_swap_within_the_imc_family_changes_nothing(first: str, second: str) -> None:
    """TDCIM and iPID compute the same τ from the shared Σe*: no slew limit, no change."""
    swapped = _run('config/tdcim.yaml', 'config/arm_1dof.yaml', first, second)
    unswapped = _run('config/tdcim.yaml', 'config/arm_1dof.yaml', first, None)
    assert np.max(np.abs(swapped - unswapped)) < 1e-6


def test_filtered_tdc_to_tdcim_no_jump_to_the_limit() -> None:
    """filtered_tdc → tdcim on the azimuth stage used to jump from
    5.1 to the limit; now the first command after the swap is within the last step of the
    applied effort."""
    efforts = _run('config/filtered_tdc.yaml', 'config/azimuth_stage.yaml', 'filtered_tdc',
                   'tdcim')
    last_step = abs(efforts[SWAP_TICK - 1, 0] - efforts[SWAP_TICK - 2, 0])
    first = abs(efforts[SWAP_TICK, 0] - efforts[SWAP_TICK - 1, 0])
    assert first <= last_step * (1 + 1e-9) + 1e-12
    # the same swap without the slew limit: the jump the issue reports
    free = _run('config/filtered_tdc.yaml', 'config/azimuth_stage.yaml', 'filtered_tdc',
                'tdcim', slew=False)
    assert abs(free[SWAP_TICK, 0] - free[SWAP_TICK - 1, 0]) > 100 * max(first, last_step)
