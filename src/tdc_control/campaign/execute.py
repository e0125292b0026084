"""One run on a worker: exactly ``tdc sim``'s path (:func:`tdc_control.sim.simulate` on the
configs as :func:`~tdc_control.commands.common.load_configs` checks them, summarised by
:func:`tdc_control.commands.sim.summarise`), the summary flattened into a results row.

A run that raises is a row with its error (``error``: the exception's type and message)
rather than a dead campaign. Workers need only the package: the params files travel in the
task (their contents, written once per worker process to a private directory).
"""

from __future__ import annotations

import hashlib
import json
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tdc_control.campaign.errors import SpecError
from tdc_control.campaign.runs import Run
from tdc_control.campaign.spec import CampaignSpec
from tdc_control.params import ConfigError

# Per-joint lists of the summary (tdc sim --json), by column name.
SUMMARY_LISTS = ('rms_error_rad', 'max_error_rad', 'max_abs_effort')
METRIC_LISTS = ('saturated_fraction', 'effort_hf_rms', 'effort_lf_rms', 'oscillation_hz',
                'max_error_after_settle_rad', 'rms_error_after_settle_rad',
                'max_abs_effort_after_settle')
STEP_LISTS = ('overshoot_pct', 'settling_time_s', 'steady_state_error_rad')
_FILES: dict[str, str] = {}


@dataclass(frozen=True)
class Task:
    """What a worker needs for one run (picklable, small)."""

    spec: CampaignSpec
    run: Run


def _local_file(text: str, name: str) -> str:
    """``text`` as a file of this process's (written once; the same text, the same file)."""
    key = hashlib.sha256(text.encode()).hexdigest()[:16]
    path = _FILES.get(key)
    if path is None or not Path(path).is_file():
        directory = Path(tempfile.mkdtemp(prefix='tdc_campaign_'))
        file = directory / name
        file.write_text(text, encoding='utf-8')
        path = _FILES[key] = str(file)
    return path


def simulate_run(task: Task) -> Any:
    """The run's :class:`~tdc_control.sim.simulate.SimResult` (as ``tdc sim`` computes it)."""
    run = task.run
    return simulate_overrides(task.spec, run.overrides, run.latency(task.spec),
                              run.latency_seed(task.spec))


def simulate_overrides(spec: CampaignSpec, overrides: list[str], latency_text: str | None,
                       latency_seed: int) -> Any:
    """``tdc sim`` of the spec's params files with ``--set`` ``overrides``, ``--latency``
    ``latency_text`` and ``--latency-seed`` ``latency_seed``: its SimResult."""
    from tdc_control.latency.model import LatencyModel
    from tdc_control.sim.configs import load_configs
    from tdc_control.sim.simulate import Event, simulate
    controller_path = _local_file(spec.controller_text, Path(spec.controller).name)
    plant_path = _local_file(spec.plant_text, Path(spec.plant).name)
    controller, plant = load_configs(controller_path, plant_path, overrides)
    events = [Event.parse(text) for text in spec.events]
    latency = (None if latency_text is None
               else LatencyModel.parse(latency_text, latency_seed))
    return simulate(controller, plant, spec.duration_s, events, latency)


def check_grid_points(spec: CampaignSpec) -> None:
    """Every grid point's configs (the fixed overrides and the point's, no random draw)
    checked as ``tdc sim`` checks them, before any run: a grid value the law or the plant
    refuses is a SpecError naming it, not a column of failed rows."""
    from tdc_control.campaign.runs import grid_points
    from tdc_control.campaign.spec import LATENCY
    from tdc_control.sim.configs import load_configs
    controller_path = _local_file(spec.controller_text, Path(spec.controller).name)
    plant_path = _local_file(spec.plant_text, Path(spec.plant).name)
    fixed = [f'{name}={json.dumps(value)}' for name, value in spec.fixed.items()]
    for point in grid_points(spec):
        overrides = [f'{name}={json.dumps(value)}' for name, value in point.items()
                     if name != LATENCY]
        try:
            load_configs(controller_path, plant_path, fixed + overrides)
        except ConfigError as exc:
            where = ', '.join(f'{name}={value!r}' for name, value in point.items())
            raise SpecError(spec.path, 'grid' if point else 'set',
                            f'{where or "the fixed overrides"}: {exc}') from None


def summary_row(summary: dict[str, Any]) -> dict[str, Any]:
    """A ``tdc sim --json`` summary as the columns of a results row."""
    metrics = summary['metrics']
    row: dict[str, Any] = {
        'law': summary['law'], 'sample_period': summary['sample_period'],
        'duration': summary['duration'], 'joints': list(summary['joints']),
        'diverged': bool(summary['diverged']), 'chatter': list(metrics['chatter']),
        'warnings': list(summary['warnings']),
    }
    for name in SUMMARY_LISTS:
        row[name] = list(summary[name])
    for name in METRIC_LISTS:
        row[name] = list(metrics[name])
    for name in STEP_LISTS:
        row[name] = list(summary[name]) if name in summary else None
    row['step_time_s'] = summary.get('step_time_s')
    return row


def execute(task: Task) -> dict[str, Any]:
    """Run ``task`` and return its row (never raises for the run's own failure)."""
    from tdc_control.sim.summary import summarise
    start = time.perf_counter()
    row: dict[str, Any] = {'run_id': task.run.run_id}
    try:
        result = simulate_run(task)
        row.update(summary_row(summarise(result, task.spec.settle_s, task.spec.hf_cutoff_hz)))
        row['error'] = None
    except Exception as exc:     # the run's failure is its row, whatever it is
        row['error'] = f'{type(exc).__name__}: {" ".join(str(exc).split())}'
    row['wall_s'] = time.perf_counter() - start
    return row


def execute_batch(spec: CampaignSpec, runs: list[Run]) -> list[dict[str, Any]]:
    """:func:`execute` of each of ``runs`` of ``spec``, in order: their rows."""
    return [execute(Task(spec, run)) for run in runs]


__all__ = ['Task', 'check_grid_points', 'execute', 'execute_batch', 'simulate_overrides',
           'simulate_run', 'summary_row']
