"""A pause of the control loop (the managed controller's deactivate → activate),
in-process on the section-4 arm: resuming is bumpless.

``ControlLoop.deactivate()`` hands back the last effort (the node's one last command);
``activate()`` resumes at the next sample. A plant that waited (lockstep: the stamps go on
where they stopped) continues as if never paused, bit for bit; a plant that went on (real
time: its drive held the last command, or let go) is resumed from the present state, the
first commands slew-limited from the applied effort by the step the loop was making.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from support.loop_params import default_params

from tdc_control.loop.control_loop import ControlLoop, Outcome
from tdc_control.loop.envelope import Sample
from tdc_control.loop.health import Level
from tdc_control.loop.supervisor import LoopState
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import simulate
from tdc_plant_sim import build_plant

CONFIG = Path(__file__).resolve().parents[2] / 'config'
PERIOD_NS = 1_000_000
PAUSE_AT = 600           # ticks before the pause (the arm moving: eq. 33)
WINDOW = 50              # ticks before the pause whose steps set the bound


def run(pause_ticks: int, drive: str, ticks: int = PAUSE_AT + 200, slew: bool = True
        ) -> tuple[np.ndarray, ControlLoop, float]:
    """Efforts of the loop's commands; the loop; τ applied at the last sample before the
    resume. For ``pause_ticks`` after PAUSE_AT the loop is inactive and the plant runs on
    with ``drive``: ``hold`` (the last command, as the node's one last command) or
    ``zero``; with ``wait`` it is frozen (lockstep) and the stamps continue."""
    c, p = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    model = build_plant(p)
    loop = ControlLoop(default_params(**c), model.n_joints)
    efforts: list[np.ndarray] = []
    k = 0
    applied = 0.0
    for index in range(ticks):
        if index == PAUSE_AT:
            last = loop.deactivate()
            assert last is not None and np.array_equal(last, efforts[-1])
            if drive != 'wait':
                effort = last if drive == 'hold' else np.zeros(model.n_joints)
                for _ in range(pause_ticks):
                    model.step(effort, 1e-3)
                    k += 1
            if not slew:
                loop.law.SLEW_TICKS = 0           # type: ignore[misc]  # the limit off
            loop.activate()
        m = model.measure()
        applied = float(m.effort[0])
        result = loop.tick(Sample(k * PERIOD_NS, m.position, m.velocity, m.effort))
        assert result.outcome is Outcome.COMMAND and result.effort is not None
        efforts.append(result.effort.copy())
        model.step(result.effort, 1e-3)
        k += 1
        if index == PAUSE_AT:
            applied_at_resume = applied
    return np.array(efforts)[:, 0], loop, applied_at_resume


def test_a_plant_that_waited_continues_bit_for_bit() -> None:
    """Lockstep: the stamps resume where they stopped, the history is valid, nothing
    changes against the run without a pause (``tdc sim``)."""
    efforts, loop, _ = run(0, 'wait')
    c, p = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    offline = simulate(c, p, len(efforts) * 1e-3)
    np.testing.assert_array_equal(efforts, offline.effort[:, 0])
    assert loop.stats.activations == 0 and not loop.stats.faults


@pytest.mark.parametrize('drive', ['hold', 'zero'])
def test_a_plant_that_went_on_resumes_bumplessly(drive: str) -> None:
    """100 ms of the drive holding the last command (or none) while inactive: the first
    command after activate is within the loop's last step of the applied effort, the next
    few within 4× the largest step before the pause (the slew limit doubles per tick);
    no fault, one activation counted."""
    efforts, loop, applied = run(100, drive)
    steps = np.abs(np.diff(efforts))                   # steps[i] = |τ(i+1) − τ(i)|
    before = steps[PAUSE_AT - 1 - WINDOW:PAUSE_AT - 1].max()
    last_step = steps[PAUSE_AT - 2]
    assert before > 0.0
    assert abs(efforts[PAUSE_AT] - applied) <= last_step * (1 + 1e-9) + 1e-6
    # the resume (from the applied effort: zero, if the drive let go) and the next two
    after = np.array([abs(efforts[PAUSE_AT] - applied), *steps[PAUSE_AT:PAUSE_AT + 2]])
    assert after.max() <= 4.0 * before * (1 + 1e-9), (after, before)
    assert loop.stats.activations == 1 and not loop.stats.faults
    assert loop.state is LoopState.RUNNING
    health = loop.health()
    assert health.level is not Level.ERROR and health.values['activations'] == '1'
    # without the slew limit the same resume jumps (the test can tell)
    if drive == 'zero':
        unlimited, _, applied = run(100, drive, slew=False)
        assert abs(unlimited[PAUSE_AT] - applied) > 4.0 * before


def test_activate_before_any_sample_starts_as_at_start_up() -> None:
    c, p = load_configs(str(CONFIG / 'tdcim.yaml'), str(CONFIG / 'arm_1dof.yaml'))
    model = build_plant(p)
    loop = ControlLoop(default_params(**c), model.n_joints)
    assert loop.deactivate() is None
    loop.activate()
    m = model.measure()
    assert loop.tick(Sample(0, m.position, m.velocity, m.effort)).outcome is Outcome.COMMAND
    assert loop.stats.activations == 0
