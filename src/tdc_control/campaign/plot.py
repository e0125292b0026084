"""``DIR/campaign.png``: the worst RMS error over the two most varied parameters (each
cell the worst of its runs; diverged and failed runs marked), and the distribution of the
worst-joint RMS error over the finished runs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from tdc_control.campaign.summary import RunOutcome, varied

# Above this many distinct values an axis is a scatter axis (random draws), not cells.
MAX_CELLS = 30


def axis_values(values: Sequence[Any]) -> tuple[np.ndarray, list[str] | None]:
    """A parameter's values as plot coordinates: numbers (a one-element list as its
    element) as they are, anything else as the index of its distinct value, with labels."""
    def number(v: Any) -> float | None:
        if isinstance(v, list) and len(v) == 1:
            v = v[0]
        return float(v) if isinstance(v, int | float) and not isinstance(v, bool) else None
    numbers = [number(v) for v in values]
    if all(n is not None for n in numbers):
        return np.array(numbers, dtype=float), None
    keys = sorted({repr(v) for v in values})
    first = {repr(v): v for v in values}
    return (np.array([keys.index(repr(v)) for v in values], dtype=float),
            [_label(first[key]) for key in keys])


def _label(value: Any) -> str:
    """A short tick label: a long list by its first values."""
    if isinstance(value, list) and len(value) > 2:
        return '[' + ', '.join(f'{v:.3g}' if isinstance(v, float) else str(v)
                               for v in value[:2]) + ', ...]'
    return str(value)


def write_plot(runs: Sequence[RunOutcome], path: str | Path, title: str = '',
               grid_names: Sequence[str] = ()) -> Path:
    """Write the picture of ``runs`` to ``path`` (renamed into place). Two grid parameters
    make a map of cells; a randomly drawn one, a scatter of the runs."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    names = varied(runs)
    bad = np.array([bool(r.error) or r.diverged for r in runs])
    rms = np.array([r.worst_rms_rad for r in runs], dtype=float)
    good = ~bad & np.isfinite(rms) & (rms > 0)
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4.5))
    norm = LogNorm(vmin=rms[good].min(), vmax=rms[good].max()) if good.sum() > 1 else None
    if len(names) >= 1:
        x, x_labels = axis_values([r.params[names[0]] for r in runs])
        if len(names) >= 2:
            y, y_labels = axis_values([r.params[names[1]] for r in runs])
        else:
            y, y_labels = rms, None
        cells = (len(names) >= 2 and set(names[:2]) <= set(grid_names)
                 and len(set(x)) <= MAX_CELLS and len(set(y)) <= MAX_CELLS)
        if cells:
            xs, ys = np.unique(x), np.unique(y)
            grid = np.full((len(ys), len(xs)), np.nan)
            broken = np.zeros_like(grid, dtype=bool)
            for xi, yi, value, fail in zip(x, y, rms, bad):
                i, j = np.searchsorted(ys, yi), np.searchsorted(xs, xi)
                broken[i, j] |= fail
                if not fail and math.isfinite(value):
                    grid[i, j] = np.fmax(grid[i, j], value)
            image = left.imshow(grid, origin='lower', aspect='auto', norm=norm,
                                cmap='viridis')
            figure.colorbar(image, ax=left, label='worst RMS error [rad]')
            for i, j in zip(*np.nonzero(broken)):
                left.plot(j, i, 'rx', markersize=12, mew=2)
            left.set_xticks(range(len(xs)), x_labels or [f'{v:.3g}' for v in xs],
                            rotation=45)
            left.set_yticks(range(len(ys)), y_labels or [f'{v:.3g}' for v in ys])
        else:
            points = left.scatter(x[~bad], y[~bad], c=rms[~bad], norm=norm, s=14,
                                  cmap='viridis')
            if len(names) >= 2:
                figure.colorbar(points, ax=left, label='worst RMS error [rad]')
            else:
                left.set_yscale('log')
            left.plot(x[bad], y[bad] if len(names) >= 2 else np.full(bad.sum(), np.nanmax(
                rms[good]) if good.any() else 1.0), 'rx', label='diverged / failed')
            for labels, axis in ((x_labels, left.xaxis), (y_labels, left.yaxis)):
                if labels:
                    axis.set_ticks(range(len(labels)), labels)
        left.set_xlabel(names[0])
        left.set_ylabel(names[1] if len(names) >= 2 else 'worst RMS error [rad]')
        left.set_title('worst RMS error' + (' (x: diverged or failed)' if bad.any() else ''))
    else:
        left.text(0.5, 0.5, 'no parameter varied', ha='center', va='center')
        left.set_axis_off()
    if good.any():
        values = rms[good]
        low, high = values.min(), values.max()
        bins = (np.geomspace(low, high, 30) if high > low * 1.01 else 10)
        right.hist(values, bins=bins, color='tab:blue')
        if high > low * 1.01:
            right.set_xscale('log')
    right.set_xlabel('worst-joint RMS tracking error [rad]')
    right.set_ylabel('runs')
    right.set_title(f'{int(good.sum())} finished runs, {int(bad.sum())} diverged or failed')
    if title:
        figure.suptitle(title)
    figure.tight_layout()
    path = Path(path)
    temporary = path.with_name(f'.{path.name}.tmp.png')
    figure.savefig(temporary, dpi=90)
    plt.close(figure)
    temporary.replace(path)
    return path


__all__ = ['axis_values', 'write_plot']
