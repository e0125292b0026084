"""Offline figures of TDCIM (config/tdcim.yaml, arm_1dof) on the ros2_control chain's one
period of delay (``tdc sim --latency ros2_control``, which the plant node's lockstep
``interface: ros2_control`` equals bit for bit), per estimate: effort above 5 Hz (RMS),
saturated ticks, trajectory RMS against the delay-free run, and the analysis' ρ.

    PYTHONPATH=src python bench/ros2_control_chain_figures.py
"""

from __future__ import annotations

import numpy as np

from tdc_control.analysis.closed_loop import ClosedLoop, loop_spec_from_params
from tdc_control.analysis.linear_plant import linearise
from tdc_control.latency.model import LatencyModel
from tdc_control.laws import build_law
from tdc_control.sim.configs import load_configs
from tdc_control.sim.simulate import simulate
from tdc_plant_sim import build_plant

DURATION_S = 4.0


def above_5_hz_rms(effort: np.ndarray, period: float) -> float:
    spectrum = np.fft.rfft(effort - effort.mean())
    spectrum[np.fft.rfftfreq(effort.size, period) < 5.0] = 0.0
    return float(np.sqrt(np.mean(np.fft.irfft(spectrum, effort.size) ** 2)))


def main() -> None:
    controller, plant = load_configs('config/tdcim.yaml', 'config/arm_1dof.yaml')
    free = simulate(controller, plant, DURATION_S)
    limit = float(controller['effort_limit'][0])
    print('| estimate | M̄ | effort > 5 Hz (RMS) | saturated | θ RMS vs delay-free | ρ |')
    print('|---|---|---|---|---|---|')
    for estimate in ({'tde_effort': 'aligned', 'loop_delay': 0.001},
                     {'tde_effort': 'measured'}, {'tde_effort': 'commanded'}):
        for m_bar in (0.5, 0.3, 0.15):
            params = {**controller, **estimate, 'm_bar': [m_bar]}
            run = simulate(params, plant, DURATION_S,
                           latency=LatencyModel.parse('ros2_control'))
            law = build_law(params, 1)
            radius = ClosedLoop(linearise(build_plant(plant), [0.0]),
                                loop_spec_from_params(law, params, 0.001)).radius()
            hf = above_5_hz_rms(run.effort[:, 0], 0.001)
            saturated = float(np.mean(np.abs(run.effort) >= limit * (1 - 1e-9)))
            drift = float(np.sqrt(np.mean((run.position - free.position) ** 2)))
            print(f'| {estimate["tde_effort"]} | {m_bar:g} | {hf:.3g} N·m '
                  f'({100 * hf / limit:.2g} % of the limit) | {100 * saturated:.1f} % | '
                  f'{drift * 1e3:.3g} mrad | {radius:.4f} |')


if __name__ == '__main__':
    main()
