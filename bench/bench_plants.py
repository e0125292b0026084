"""Benchmark of the plant models: control periods simulated per second.

For ``arm_1dof`` (100 sub-steps), ``arm_2link`` (closed form + coupled stick–slip, 10
sub-steps) and ``arm6`` (MuJoCo, 2 timesteps of 0.5 ms per 1 ms period) it prints the plant
step rate (periods/s, each period held at the holding effort plus a small sine so joints
move and friction switches), the raw ``mj_step`` rate of the arm6 model measured in the same
run (the engine's own cost, no Python wrapper), and the 6-joint TDCIM/iPID/TDC controller
tick (µs per ``step()``). Ratios against the raw engine rate are the result: the machine's
speed cancels out.

    .venv/bin/python bench/bench_plants.py [--quick]
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'src'))

import mujoco  # noqa: E402
from timing import best_of  # noqa: E402

from tdc_control.laws import build_law  # noqa: E402
from tdc_control.params_files import load_params_file  # noqa: E402
from tdc_plant_sim import build_plant  # noqa: E402
from tdc_plant_sim.mujoco_plant import MujocoPlant  # noqa: E402

L = 0.001



def plant_rate(config: str, periods: int, repeats: int) -> float:
    """Periods per second of ``plant.step`` (the plant's whole per-period cost)."""
    plant = build_plant(load_params_file(ROOT / 'config' / config))
    q0 = np.full(plant.n_joints, 0.3)
    hold = plant.holding_effort(q0)
    wiggle = [hold + 2.0 * math.sin(2 * math.pi * k / 500) for k in range(periods)]

    def run() -> None:
        plant.reset(q0)
        for tau in wiggle:
            plant.step(tau, L)
    return periods / best_of(run, repeats)


def raw_mj_step_rate(steps: int, repeats: int) -> tuple[float, float]:
    """(mj_step calls/s, the model's timestep) of arm6.xml driven by MuJoCo alone."""
    model = mujoco.MjModel.from_xml_path(str(ROOT / 'config' / 'models' / 'arm6.xml'))
    data = mujoco.MjData(model)

    def run() -> None:
        mujoco.mj_resetData(model, data)
        data.ctrl[:] = 1.0
        mujoco.mj_step(model, data, nstep=steps)
    return steps / best_of(run, repeats), float(model.opt.timestep)


def controller_tick_us(law: str, ticks: int, repeats: int) -> float:
    params = load_params_file(ROOT / 'config' / 'tdcim_arm6.yaml')
    controller = build_law({**params, 'law': law}, 6)
    rng = np.random.default_rng(0)
    refs = rng.normal(scale=0.1, size=(ticks, 6))
    positions = refs + rng.normal(scale=1e-3, size=(ticks, 6))

    def run() -> None:
        controller.reset(positions[0], np.zeros(6))
        for ref, pos in zip(refs, positions):
            controller.step(ref, pos)
    return best_of(run, repeats) / ticks * 1e6


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--quick', action='store_true', help='fewer periods (smoke run)')
    args = parser.parse_args()
    periods, repeats = (500, 2) if args.quick else (3000, 3)

    raw, timestep = raw_mj_step_rate(periods * 10, repeats)
    substeps = MujocoPlant.from_params(load_params_file(
        ROOT / 'config' / 'arm6.yaml')).substeps(L)
    raw_periods = raw / substeps
    print(f'raw mj_step (arm6.xml, timestep {timestep * 1e3:g} ms): {raw:,.0f} steps/s '
          f'= {raw_periods:,.0f} periods/s at {substeps} steps per {L * 1e3:g} ms period')
    print(f'{"plant":<12}{"periods/s":>12}{"× real time":>13}{"vs raw mj_step":>16}')
    for name, config in (('arm_1dof', 'arm_1dof.yaml'), ('arm_2link', 'arm_2link.yaml'),
                         ('arm6', 'arm6.yaml')):
        rate = plant_rate(config, periods, repeats)
        print(f'{name:<12}{rate:>12,.0f}{rate * L:>13.1f}{rate / raw_periods:>16.3f}')
    print('6-joint controller tick (config/tdcim_arm6.yaml):')
    for law in ('tdcim', 'ipid', 'tdc'):
        tick = controller_tick_us(law, periods * 2, repeats)
        print(f'  {law:<6}{tick:8.1f} µs/tick  ({tick * raw / 1e6:.1f} raw mj_steps)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
