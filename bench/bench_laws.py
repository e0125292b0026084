"""Benchmark of the paper-000 laws and the in-process closed loop.

Prints, for n = 1, 6, 24 joints, µs per ``step()`` of each law beside two baselines measured
in the same run: a naive numpy transcription of eq. (13) (arrays rebuilt every call) and the
fastest plain-Python TDCIM (floats in lists, one loop). Then the 10 s paper run (10,000
periods × 100 sub-steps) through ``tdc_control.sim.simulate`` beside a plain scalar Python
loop doing the same arithmetic (TDCIM + eq. 33 + the stick–slip arm). Ratios, not absolute
times, are the result: the machine's speed cancels out.

    .venv/bin/python bench/bench_laws.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Callable
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'src'))

from timing import best_of_each  # noqa: E402

from tdc_control.laws import LAWS, Law  # noqa: E402
from tdc_control.params_files import load_params_file  # noqa: E402
from tdc_control.sim.simulate import simulate  # noqa: E402

L = 0.001



def naive_numpy_tdcim(n: int) -> Callable[[list[float], list[float]], list[float]]:
    """Eq. (13) transcribed directly: every quantity a fresh array, every call."""
    state = {'theta1': [0.0] * n, 'theta2': [0.0] * n, 'ref1': [0.0] * n,
             'delta1': [0.0] * n, 'tau1': [0.0] * n}

    def step(ref: list[float], theta: list[float]) -> list[float]:
        m_bar, k_d, k_p = np.array([0.5] * n), np.array([20.0] * n), np.array([100.0] * n)
        th, th1, th2 = np.array(theta), np.array(state['theta1']), np.array(state['theta2'])
        rd, rd1 = np.array(ref), np.array(state['ref1'])
        acc_prev = (th - 2 * th1 + th2) / L**2
        vel = (th - th1) / L
        delta = np.array(state['delta1']) + rd - th
        delta_rate = (rd - th) / L
        delta_acc = (rd - rd1 - th + th1) / L**2
        tau = (np.array(state['tau1']) - m_bar * acc_prev
               + m_bar * (delta_acc + k_d * (delta_rate - vel) + k_p * (delta - th)))
        state.update(theta2=state['theta1'], theta1=list(theta), ref1=list(ref),
                     delta1=delta.tolist(), tau1=tau.tolist())
        return tau.tolist()
    return step


def plain_python_tdcim(n: int) -> Callable[[list[float], list[float]], list[float]]:
    """The fastest plain Python TDCIM we could write: one loop over floats."""
    m_bar, k_d, k_p = [0.5] * n, [20.0] * n, [100.0] * n
    theta1, theta2, ref1, delta1, tau1 = ([0.0] * n for _ in range(5))
    inv_l, inv_l2 = 1.0 / L, 1.0 / (L * L)

    def step(ref: list[float], theta: list[float]) -> list[float]:
        out = [0.0] * n
        for j in range(n):
            th, th1, rd = theta[j], theta1[j], ref[j]
            e = rd - th
            delta = delta1[j] + e
            m = m_bar[j]
            out[j] = (tau1[j] - m * (th - 2.0 * th1 + theta2[j]) * inv_l2
                      + m * ((e - ref1[j] + th1) * inv_l2
                             + k_d[j] * (e - th + th1) * inv_l + k_p[j] * (delta - th)))
            theta2[j], theta1[j], ref1[j], delta1[j], tau1[j] = th1, th, rd, delta, out[j]
        return out
    return step


def interface_floor(n: int) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """What the laws' interface costs with no arithmetic at all: the two input arrays read
    as floats, one array of n floats returned (a law's step does at least this). Not a
    baseline to beat: it tells how much of the ratio to plain Python is the interface."""
    def step(ref: np.ndarray, theta: np.ndarray) -> np.ndarray:
        return np.array(tuple(map(float.__sub__, ref.tolist(), theta.tolist())))
    return step


def step_benchmark(repeats: int, ticks: int) -> list[str]:
    rng = np.random.default_rng(0)
    counts = (1, 6, 24)
    lines = [f'{"law / baseline":<28}' + ''.join(f'{f"n={n} [µs]":>14}' for n in counts)]
    rows: dict[str, list[float]] = {}
    for n in counts:
        refs = rng.normal(0, 1e-3, (ticks, n))
        thetas = rng.normal(0, 1e-3, (ticks, n))
        ref_lists, theta_lists = refs.tolist(), thetas.tolist()
        runs: dict[str, Callable[[], object]] = {}
        for name, cls in LAWS.items():
            law = cls.from_params({'sample_period': L}, n)
            law.reset(np.zeros(n), np.zeros(n))
            # Law inputs as the callers pass them: float arrays (one row per tick).
            rows_in = list(zip(refs, thetas))

            def run_law(law: Law = law, rows_in: list[tuple[np.ndarray, np.ndarray]] = rows_in
                        ) -> None:
                step = law.step
                for r, t in rows_in:
                    step(r, t)
            runs[name] = run_law
        for label, make in (('baseline: naive numpy eq13', naive_numpy_tdcim),
                            ('baseline: plain Python', plain_python_tdcim)):
            step = make(n)
            pairs = list(zip(ref_lists, theta_lists))

            def run_base(step: Callable[[list[float], list[float]], list[float]] = step,
                         pairs: list[tuple[list[float], list[float]]] = pairs) -> None:
                for r, t in pairs:
                    step(r, t)
            runs[label] = run_base
        floor = interface_floor(n)
        rows_floor = list(zip(refs, thetas))

        def run_floor(step: Callable[[np.ndarray, np.ndarray], np.ndarray] = floor,
                      rows_in: list[tuple[np.ndarray, np.ndarray]] = rows_floor) -> None:
            for r, t in rows_in:
                step(r, t)
        runs['interface only (arrays)'] = run_floor
        # Alternating rounds: every law and baseline once per round, best of the rounds.
        for label, seconds in zip(runs, best_of_each(list(runs.values()), repeats)):
            rows.setdefault(label, []).append(seconds / ticks * 1e6)
    for label, values in rows.items():
        lines.append(f'{label:<28}' + ''.join(f'{v:>14.2f}' for v in values))
    tdcim, plain = rows['tdcim'], rows['baseline: plain Python']
    naive = rows['baseline: naive numpy eq13']
    lines.append('ratio tdcim / plain Python: ' + ', '.join(
        f'n={n}: {a / b:.2f}×' for n, a, b in zip(counts, tdcim, plain)))
    interface = rows['interface only (arrays)']
    lines.append('ratio interface only / plain Python: ' + ', '.join(
        f'n={n}: {a / b:.2f}×' for n, a, b in zip(counts, interface, plain)))
    lines.append('ratio tdcim / naive numpy:  ' + ', '.join(
        f'n={n}: {a / b:.2f}×' for n, a, b in zip(counts, tdcim, naive)))
    return lines


def scalar_paper_run(duration: float, substeps: int = 100) -> float:
    """TDCIM on the section-4 arm with eq. (33), scalar Python, the same arithmetic."""
    m_bar, k_d, k_p = 0.5, 20.0, 100.0
    mass, length, g, c, fc = 1.0, 1.0, 9.80665, 5.0, 5.0
    inertia, mgl = mass * length**2, mass * g * length
    h = L / substeps
    amp, w = math.radians(10.0), 2 * math.pi / 5
    theta, omega = 0.0, 0.0
    tau1 = mgl
    theta1 = theta2 = ref1 = delta1 = theta
    inv_l, inv_l2 = 1.0 / L, 1.0 / L**2
    damped, impulse = inertia + h * c, h * fc
    max_err = 0.0
    for k in range(int(round(duration / L))):
        s = w * k * L
        ref = -amp * (1.0 - math.exp(-s)) * math.sin(s)
        e = ref - theta
        delta = delta1 + e
        tau = (tau1 - m_bar * (theta - 2.0 * theta1 + theta2) * inv_l2
               + m_bar * ((e - ref1 + theta1) * inv_l2 + k_d * (e - theta + theta1) * inv_l
                          + k_p * (delta - theta)))
        theta2, theta1, ref1, delta1, tau1 = theta1, theta, ref, delta, tau
        max_err = max(max_err, abs(e))
        for _ in range(substeps):
            drive = tau - mgl * math.cos(theta)
            if omega == 0.0 and -fc <= drive <= fc:
                continue
            p = inertia * omega + h * drive
            if p > impulse:
                omega = (p - impulse) / damped
            elif p < -impulse:
                omega = (p + impulse) / damped
            else:
                omega = 0.0
            theta += h * omega
    return max_err


def sim_benchmark(repeats: int, duration: float) -> list[str]:
    controller = load_params_file(ROOT / 'config/tdcim.yaml')
    controller['effort_limit'] = [float('inf')]
    plant = load_params_file(ROOT / 'config/arm_1dof.yaml')
    # Once per process, not per run: numba's import and the compiled plant kernel's load
    # from its cache (about 0.3 s) come with the first step of a 1-DOF arm.
    simulate(controller, plant, 0.01)
    ours, base = best_of_each([lambda: simulate(controller, plant, duration),
                               lambda: scalar_paper_run(duration)], repeats)
    # The two must compute the same run: compare the max tracking error.
    ours_err = float(np.max(np.abs(simulate(controller, plant, duration).error)))
    base_err = scalar_paper_run(duration)
    periods = duration / L
    return [
        f'paper run ({duration:g} s, {periods:,.0f} periods × 100 sub-steps):',
        f'  tdc_control.sim.simulate    {ours:8.3f} s  ({periods / ours:,.0f} periods/s)',
        f'  baseline: scalar Python     {base:8.3f} s  ({periods / base:,.0f} periods/s)',
        f'  ratio simulate / scalar     {ours / base:8.2f}×   (max |e|: {ours_err:.6e} vs '
        f'{base_err:.6e} rad)',
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer repeats (CI smoke run)')
    args = parser.parse_args()
    repeats = 3 if args.quick else 15
    print('\n'.join(step_benchmark(repeats, 300 if args.quick else 1000)))
    print()
    print('\n'.join(sim_benchmark(1 if args.quick else 5, 2.0 if args.quick else 10.0)))


if __name__ == '__main__':
    main()
