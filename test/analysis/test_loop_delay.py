"""The loop analysis with a loop delay: every tde_effort modelled exactly, checked against
an independent simulation of the sampled loop, and the ros2_control figures."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
import pytest
from scipy.linalg import expm
from support.cli import run_analyze

from tdc_control.analysis.closed_loop import ClosedLoop, LoopSpec
from tdc_control.analysis.law_models import law_model
from tdc_control.analysis.linear_plant import LinearPlant
from tdc_control.analysis.windows import m_bar_window
from tdc_control.commands import tune
from tdc_control.latency.model import LatencyModel, check_latency
from tdc_control.laws import Tdcim
from tdc_control.sim.simulate import simulate

L = 0.001
CONFIG = 'config/tdcim.yaml'
PLANT = 'config/arm_1dof.yaml'


def _loop(kind: str, plant_delay: float, loop_delay: float, viscous: float = 5.0,
          m_bar: float = 0.3) -> ClosedLoop:
    law = Tdcim(1, L, m_bar=m_bar, tde_effort=kind, loop_delay=loop_delay)
    plant = LinearPlant(np.eye(1), np.array([[viscous]]), np.zeros((1, 1)))
    return ClosedLoop(plant, LoopSpec(law_model(law), plant_delay, True, kind,
                                      law.tde.loop_delay))


def _window(kind: str, delay: float, viscous: float) -> tuple[float, float] | None:
    window = m_bar_window(_loop(kind, delay, delay if kind == 'aligned' else 0.0, viscous), 0)
    return (window.lower, window.upper) if window.exists else None


def test_one_period_aligned_window_covers_the_target():
    lower, upper = _window('aligned', L, 5.0)
    assert lower < 0.15 and upper > 0.60
    # the independent linear model of the chain gave 0.141–0.620 (viscous 5), 0.204–0.572
    assert (lower, upper) == pytest.approx((0.141, 0.620), abs=1.5e-3)
    assert _window('aligned', L, 0.0) == pytest.approx((0.204, 0.572), abs=1.5e-3)


@pytest.mark.parametrize('kind', ['commanded', 'measured'])
def test_one_period_unaligned_estimates_have_no_stable_m_bar(kind):
    assert _window(kind, L, 0.0) is None
    assert _window(kind, L, 5.0) is None


def test_without_delay_every_estimate_is_the_papers_loop():
    windows = {kind: _window(kind, 0.0, 0.0) for kind in ('commanded', 'measured', 'aligned')}
    assert windows['commanded'] == pytest.approx((0.041, 0.625), abs=1e-3)
    assert windows['measured'] == windows['commanded'] == windows['aligned']


# ---------------------------------------------------------------- an independent simulation
def _simulated_growth(kind: str, plant_delay: float, loop_delay: float, m_bar: float,
                      ticks: int = 3000) -> float:
    """Growth per tick of |θ| in a simulation of the sampled loop written here: the plant
    θ̈ = τ − 5θ̇ integrated exactly (scipy's expm) over the pieces of each period in which one
    command is in effect (command j from jL + d), TDCIM stepping on the samples, the
    reported effort the period's mean. (log of the peak |θ| ratio between the last two
    windows of 400 ticks, shorter if it diverges) / the window."""
    a = np.array([[0.0, 1.0], [0.0, -5.0]])
    b = np.array([[0.0], [1.0]])

    def exact(h):
        """(e^{Ah}, ∫₀ʰ e^{As} ds·B) for a piece of length h."""
        block = np.zeros((3, 3))
        block[:2, :2], block[:2, 2:] = a, b
        e = expm(block * h)
        return e[:2, :2], e[:2, 2]

    law = Tdcim(1, L, m_bar=m_bar, tde_effort=kind, loop_delay=loop_delay)
    law.reset([0.0], [0.0])
    x = np.array([1e-3, 0.0])
    whole, frac = divmod(round(plant_delay / L * 1e6), 1_000_000)
    frac_s = frac * 1e-6 * L
    commands = [0.0] * (whole + 2)          # τ(k−whole−1), τ(k−whole) … oldest first
    reported = 0.0
    first, rest = exact(frac_s), exact(L - frac_s)
    theta = []
    for _ in range(ticks):
        theta.append(abs(x[0]))
        tau = float(law.step([0.0], [x[0]], applied_effort=[reported])[0])
        commands.append(tau)
        old, new = commands[-whole - 2], commands[-whole - 1]
        x = first[0] @ x + first[1] * old
        x = rest[0] @ x + rest[1] * new
        reported = (old * frac_s + new * (L - frac_s)) / L
        if abs(x[0]) > 1e100:           # diverged: the rate from what ran
            break
    window = min(400, len(theta) // 3)
    late, earlier = max(theta[-window:]), max(theta[-2 * window:-window])
    return math.log(late / earlier) / window


@pytest.mark.parametrize('kind, delay_periods, loop_delay_periods, m_bar', [
    ('aligned', 1.0, 1.0, 0.3),
    ('aligned', 1.0, 1.0, 0.8),        # above the window
    ('commanded', 1.0, 0.0, 0.3),
    ('measured', 1.0, 0.0, 0.3),
    ('aligned', 1.5, 1.5, 0.3),
    ('measured', 1.5, 0.0, 0.2),
    ('aligned', 1.5, 1.0, 0.3),        # loop_delay set to one period, the loop has 1.5
    ('measured', 0.5, 0.0, 0.3),
])
def test_analysis_agrees_with_a_simulation_of_the_delayed_loop(kind, delay_periods,
                                                               loop_delay_periods, m_bar):
    loop = _loop(kind, delay_periods * L, loop_delay_periods * L, m_bar=m_bar)
    predicted = math.log(loop.radius())
    growth = _simulated_growth(kind, delay_periods * L, loop_delay_periods * L, m_bar)
    # the verdict, and the rate of the dominant mode (the simulation's peak ratio over 400
    # ticks sees the dominant pole's modulus up to its beat with the next one)
    assert (growth < 0) == (predicted < 0)
    assert growth == pytest.approx(predicted, rel=0.1, abs=3e-4)


# ---------------------------------------------------------------- the commands
def test_ros2_control_latency_is_one_period():
    model = LatencyModel.parse('ros2_control')
    assert model.describe() == 'ros2_control' and model.seconds(0.002) == 0.002
    assert check_latency('ros2_control', 0.0005) == 0.0005
    with pytest.raises(ValueError, match='ros2_control is one sample period'):
        check_latency('ros2_control')


def test_analyze_one_period_aligned_stable_commanded_unstable(capsys):
    for m_bar in (0.3, 0.5):
        verdicts = {}
        for effort in ('aligned', 'commanded', 'measured'):
            out = run_analyze(['--controller', CONFIG, '--plant', PLANT, '--latency',
                               '0.001', '--effort', effort, '--set', f'm_bar=[{m_bar}]'],
                              capsys)
            verdicts[effort] = out['stable']
            assert out['tde_effort'] == effort
        assert verdicts == {'aligned': True, 'commanded': False, 'measured': False}, m_bar
    out = run_analyze(['--controller', CONFIG, '--plant', PLANT, '--latency', 'ros2_control',
                       '--effort', 'aligned'], capsys)
    assert out['latency_s'] == out['loop_delay_s'] == 0.001 and out['stable']


def test_sim_with_ros2_control_latency_delays_each_command_one_period():
    controller = {'law': 'tdcim', 'sample_period': L, 'm_bar': [0.3], 'tde_effort': 'aligned',
                  'loop_delay': L, 'effort_limit': [100.0]}
    plant = {'model': 'arm_1dof', 'sample_period': L}
    result = simulate(controller, plant, 0.05, latency=LatencyModel.parse('ros2_control'))
    # the plant's reported effort of period k (state k+1) is the command of k−1
    assert np.array_equal(result.applied_effort[2:], result.effort[:-2])
    assert np.all(np.diff(result.command_applied_s[:-1]) == pytest.approx(L))
    assert result.command_applied_s[0] == pytest.approx(L)
    assert not result.meta['diverged']


def test_tune_with_a_period_of_delay_picks_the_aligned_estimate_and_says_why(capsys):
    parser = argparse.ArgumentParser()
    tune.register(parser.add_subparsers())
    args = parser.parse_args(['tune', '--plant', PLANT, '--latency', 'ros2_control',
                              '--samples', '4', '--json'])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    assert out['tde_effort'] == 'aligned' and out['loop_delay_s'] == L
    assert out['params']['tde_effort'] == 'aligned' and out['params']['loop_delay'] == L
    assert 0.141 < out['m_bar'][0] < 0.620
    reasons = out['estimate_reasons']
    assert any(r.startswith('measured: no diagonal') for r in reasons)
    assert any(r.startswith('commanded: no diagonal') for r in reasons)
    assert reasons[-1].startswith('chosen: aligned, the only estimate')
