"""Plots of the analyses (matplotlib, apart from the numbers).
"""

from __future__ import annotations

import numpy as np

from tdc_control.analysis.pose import RegionAnalysis
from tdc_control.analysis.tde_model import describe_estimate


def plot_region(result: RegionAnalysis, path: str) -> None:
    """ρ(F) over the region's poses, one line per payload, the worst marked (PNG)."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.0, 4.0))
    for payload, row in zip(result.payloads, result.radii):
        label = 'payload as configured' if payload is None else f'payload {payload:g}'
        ax.plot(np.arange(len(row)), row, '.-', label=label)
    ax.axhline(1.0, color='r', linewidth=1.0)
    i, j = np.unravel_index(int(np.argmax(result.radii)), result.radii.shape)
    ax.plot([j], [result.radii[i, j]], 'rx', markersize=10, label='worst')
    ax.set_xlabel('pose (sample index)')
    ax.set_ylabel('spectral radius ρ(F)')
    spec = result.spec
    ax.set_title(f'{spec.law.law}, L = {spec.law.sample_period * 1e3:g} ms, latency '
                 f'{spec.latency * 1e3:g} ms, '
                 f'τ̃(k−1) = {describe_estimate(spec.estimate, spec.loop_delay)}')
    ax.grid(True)
    ax.legend(fontsize='small')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
