"""Stable M̄/M windows of TDCIM per tde_effort and delay (the table of BENCHMARKS.md).

    PYTHONPATH=src python bench/ros2_control_windows.py
"""

from __future__ import annotations

import numpy as np

from tdc_control.analysis.closed_loop import ClosedLoop, LoopSpec
from tdc_control.analysis.law_models import law_model
from tdc_control.analysis.linear_plant import LinearPlant
from tdc_control.analysis.windows import m_bar_window
from tdc_control.laws import Tdcim

L = 0.001
ESTIMATES = ('commanded', 'measured', 'aligned')


def window_text(kind: str, delay_periods: float, viscous: float) -> str:
    delay = delay_periods * L
    law = Tdcim(1, L, m_bar=0.3, tde_effort=kind,
                loop_delay=delay if kind == 'aligned' else 0.0)
    plant = LinearPlant(np.eye(1), np.array([[viscous]]), np.zeros((1, 1)))
    spec = LoopSpec(law_model(law), delay, True, kind, law.tde.loop_delay)
    window = m_bar_window(ClosedLoop(plant, spec), 0)
    return f'{window.lower:.3f} – {window.upper:.3f}' if window.exists else 'none'


def main() -> None:
    print('| d | plant | ' + ' | '.join(ESTIMATES) + ' |')
    print('|---|---|---|---|---|')
    for delay_periods in (0.0, 0.5, 1.0, 1.5):
        for viscous, name in ((0.0, 'pure inertia'), (5.0, 'viscous 5')):
            cells = [window_text(kind, delay_periods, viscous) for kind in ESTIMATES]
            print(f'| {delay_periods:g} L | {name} | ' + ' | '.join(cells) + ' |')


if __name__ == '__main__':
    main()
