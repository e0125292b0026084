"""A campaign from spec to table: the runs not yet in ``DIR`` run on an engine, each row
written as it finishes, with a progress bar (runs done, failures, time left).

``DIR/campaign.json`` keeps the spec (with the params files' contents) the table's rows were
computed from: ``--rerun`` replays a run from it, and a campaign resumed in ``DIR`` must
share its params files and run options (the grid and the samples may grow).
"""

from __future__ import annotations

import dataclasses
import json
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from tdc_control.campaign.engines import Engine
from tdc_control.campaign.errors import ResultsError
from tdc_control.campaign.execute import Task, check_grid_points
from tdc_control.campaign.results import SPEC, ResultsWriter, finished_ids, full_row, schema_for
from tdc_control.campaign.runs import Run, expand
from tdc_control.campaign.spec import CampaignSpec, Distribution
from tdc_control.progress import Progress


@dataclass
class CampaignOutcome:
    """What one invocation did: runs in the spec, found finished, run now, failed now."""

    total: int
    skipped: int
    done: int = 0
    failed: int = 0
    wall_s: float = 0.0
    interrupted: bool = False


def save_spec(spec: CampaignSpec, directory: Path) -> None:
    path = directory / SPEC
    temporary = path.with_name(f'.{SPEC}.tmp')
    temporary.write_text(json.dumps(dataclasses.asdict(spec), indent=1), encoding='utf-8')
    os.replace(temporary, path)


def stored_spec(directory: str | Path) -> CampaignSpec:
    """The spec ``directory``'s table was computed from."""
    path = Path(directory) / SPEC
    try:
        data = json.loads(path.read_text(encoding='utf-8'))
    except FileNotFoundError:
        raise ResultsError(f'{directory}: no {SPEC} (not a campaign directory)') from None
    data['events'] = tuple(data['events'])
    data['random'] = {name: Distribution(d['kind'], tuple(d['args']))
                      for name, d in data['random'].items()}
    return CampaignSpec(**data)


def check_resumable(spec: CampaignSpec, directory: Path) -> None:
    if not (directory / SPEC).is_file():
        return
    before = stored_spec(directory)
    if before.base_hash != spec.base_hash:
        raise ResultsError(f'{directory}: holds a campaign of other params files or run '
                           f'options (from {before.path}); give a new --out for this spec')


def run_campaign(spec: CampaignSpec, directory: str | Path, engine: Engine,
                 quiet: bool = False,
                 on_row: Callable[[Run, dict[str, Any]], None] | None = None
                 ) -> CampaignOutcome:
    """Run the spec's runs that ``directory`` has no row of; rows in as they finish.
    A KeyboardInterrupt stops the engine, folds the table and sets ``interrupted``."""
    directory = Path(directory)
    runs = expand(spec)
    check_grid_points(spec)
    directory.mkdir(parents=True, exist_ok=True)
    check_resumable(spec, directory)
    finished = finished_ids(directory)
    todo = [run for run in runs if run.run_id not in finished]
    outcome = CampaignOutcome(len(runs), len(runs) - len(todo))
    save_spec(spec, directory)
    writer = ResultsWriter(directory, schema_for(runs))
    start = time.perf_counter()
    with Progress(len(todo), 'tdc campaign', unit='run', quiet=quiet) as progress:
        def record(task: Task, result: dict[str, Any]) -> None:
            writer.add(full_row(spec, task.run, result, writer.schema))
            outcome.done += 1
            if result.get('error'):
                outcome.failed += 1
                progress.note(f'failed {outcome.failed}')
            progress.update_to(outcome.done)
            if on_row is not None:
                on_row(task.run, result)
        try:
            engine.run([Task(spec, run) for run in todo], record)
        except KeyboardInterrupt:
            outcome.interrupted = True
        finally:
            writer.close()
    outcome.wall_s = time.perf_counter() - start
    return outcome


__all__ = ['CampaignOutcome', 'run_campaign', 'stored_spec']
