"""``DIR/results.parquet``: one row per run, written as runs finish, never left unreadable.

Each finished run is written at once as its own small part file (``DIR/results.parts/``,
an Arrow IPC file, a fifth of a parquet file's writing cost; written to a temporary name
and renamed into place, so a part is whole or absent). Every
few seconds and at the end the parts are folded into ``results.parquet`` (a new file renamed
over the old one, rows in run order, one per ``run_id``) and then removed. A campaign killed
at any instant thus leaves a readable table and parts that hold every finished run: what is
lost are the runs in flight. :func:`read_results` reads both (a row in both, from a fold cut
short before its parts were removed, counts once), and the next campaign on ``DIR`` resumes
from the run ids it finds there.
"""

from __future__ import annotations

import json
import os
import time
import uuid
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.feather as feather
import pyarrow.parquet as pq

from tdc_control.campaign.errors import ResultsError
from tdc_control.campaign.execute import METRIC_LISTS, STEP_LISTS, SUMMARY_LISTS
from tdc_control.campaign.runs import Run
from tdc_control.campaign.spec import CampaignSpec

RESULTS = 'results.parquet'
PARTS = 'results.parts'
SPEC = 'campaign.json'
PARAM_PREFIX = 'p.'
# How often the parts are folded into results.parquet while a campaign runs (s).
FOLD_EVERY_S = 5.0

FLOATS = pa.list_(pa.float64())
BASE_FIELDS = [
    ('run_id', pa.string()), ('seed', pa.int64()), ('grid_point', pa.int64()),
    ('sample', pa.int64()),
]
RESULT_FIELDS = [
    ('law', pa.string()), ('sample_period', pa.float64()), ('duration', pa.float64()),
    ('joints', pa.list_(pa.string())), ('diverged', pa.bool_()),
    ('chatter', pa.list_(pa.bool_())),
    *((name, FLOATS) for name in SUMMARY_LISTS + METRIC_LISTS + STEP_LISTS),
    ('step_time_s', pa.float64()), ('warnings', pa.list_(pa.string())),
    ('error', pa.string()), ('wall_s', pa.float64()),
    ('overrides', pa.list_(pa.string())), ('latency', pa.string()),
    ('latency_seed', pa.int64()), ('command', pa.string()),
]


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def param_types(runs: Sequence[Run]) -> dict[str, pa.DataType]:
    """Each parameter's column type: float64 where every run's value is a number, else the
    value as JSON text (lists such as ``m_bar``, strings such as ``law``)."""
    names: dict[str, bool] = {}
    for run in runs:
        for name, value in run.params.items():
            names[name] = names.get(name, True) and _is_number(value)
    return {name: pa.float64() if numeric else pa.string() for name, numeric in names.items()}


def schema_for(runs: Sequence[Run]) -> pa.Schema:
    params = [(PARAM_PREFIX + name, kind) for name, kind in param_types(runs).items()]
    return pa.schema(BASE_FIELDS + params + RESULT_FIELDS)


def param_value(value: Any, kind: pa.DataType) -> Any:
    return value if kind == pa.float64() else json.dumps(value)


def decode_param(value: Any) -> Any:
    """A parameter cell as the value the run had (JSON text decoded)."""
    if isinstance(value, str):
        try:
            return json.loads(value)
        except ValueError:
            return value
    return value


def full_row(spec: CampaignSpec, run: Run, result: Mapping[str, Any],
             schema: pa.Schema) -> dict[str, Any]:
    """A worker's ``result`` with the run's identity and parameters, as ``schema`` has it."""
    row: dict[str, Any] = {'run_id': run.run_id, 'seed': run.seed,
                           'grid_point': run.grid_point, 'sample': run.sample}
    for name, value in run.params.items():
        column = PARAM_PREFIX + name
        row[column] = param_value(value, schema.field(column).type)
    row.update(result)
    latency = run.latency(spec)
    row.update(overrides=run.overrides, latency=latency,
               latency_seed=None if latency is None else run.latency_seed(spec),
               command=run.sim_command_text(spec))
    return {name: row.get(name) for name in schema.names}


def _write_atomic(table: pa.Table, path: Path) -> None:
    """``table`` to ``path`` (parquet, or Arrow IPC for a ``.arrow`` part), renamed into
    place: whole or absent."""
    temporary = path.with_name(f'.{path.name}.{uuid.uuid4().hex}.tmp')
    if path.suffix == '.arrow':
        feather.write_feather(table, str(temporary), compression='uncompressed')
    else:
        pq.write_table(table, temporary)
    os.replace(temporary, path)


def _deduplicated(table: pa.Table) -> pa.Table:
    seen: set[str] = set()
    keep = []
    for index, run_id in enumerate(table.column('run_id').to_pylist()):
        if run_id not in seen:
            seen.add(run_id)
            keep.append(index)
    if len(keep) < table.num_rows:
        table = table.take(keep)
    return table.sort_by([('grid_point', 'ascending'), ('sample', 'ascending'),
                          ('run_id', 'ascending')])


def _parts(directory: Path) -> list[Path]:
    folder = directory / PARTS
    return sorted(folder.glob('part-*.arrow')) if folder.is_dir() else []


def _read(paths: Iterable[Path]) -> list[pa.Table]:
    tables = []
    for path in paths:
        try:
            tables.append(feather.read_table(str(path)) if path.suffix == '.arrow'
                          else pq.read_table(path))
        except FileNotFoundError:      # folded and removed meanwhile
            continue
    return tables


def read_results(directory: str | Path) -> pa.Table:
    """Every finished run's row in ``directory`` (table and parts), once each, in run
    order; a ResultsError when the directory holds no campaign."""
    directory = Path(directory)
    main = directory / RESULTS
    if not main.is_file() and not _parts(directory):
        raise ResultsError(f'{directory}: no {RESULTS} (not a campaign directory, or no run '
                           'has finished yet)')
    tables = _read([main] if main.is_file() else []) + _read(_parts(directory))
    return _deduplicated(pa.concat_tables(tables, promote_options='permissive'))


def finished_ids(directory: str | Path) -> set[str]:
    """The run ids with a row in ``directory`` (none when it holds no table yet)."""
    try:
        return set(read_results(directory).column('run_id').to_pylist())
    except ResultsError:
        return set()


class ResultsWriter:
    """Rows in, as runs finish (module docstring); :meth:`close` folds what is left."""

    def __init__(self, directory: str | Path, schema: pa.Schema,
                 fold_every_s: float = FOLD_EVERY_S) -> None:
        self.directory = Path(directory)
        self.schema = schema
        self.fold_every_s = fold_every_s
        self.directory.mkdir(parents=True, exist_ok=True)
        (self.directory / PARTS).mkdir(exist_ok=True)
        # what a killed campaign was writing when it died: never renamed into place
        for stale in (*self.directory.glob('.*.tmp'), *(self.directory / PARTS).glob('.*.tmp')):
            stale.unlink(missing_ok=True)
        self._folded_at = time.monotonic()
        self._written = 0

    def add(self, row: Mapping[str, Any]) -> None:
        table = pa.Table.from_pylist([dict(row)], schema=self.schema)
        self._written += 1
        name = f'part-{time.time_ns():020d}-{os.getpid()}-{self._written:07d}.arrow'
        _write_atomic(table, self.directory / PARTS / name)
        if time.monotonic() - self._folded_at >= self.fold_every_s:
            self.fold()

    def fold(self) -> None:
        """Fold the parts into ``results.parquet`` (renamed into place), then remove them."""
        parts = _parts(self.directory)
        main = self.directory / RESULTS
        self._folded_at = time.monotonic()
        if not parts and main.is_file():
            return
        tables = _read(([main] if main.is_file() else []) + parts)
        table = (pa.concat_tables(tables, promote_options='permissive') if tables
                 else self.schema.empty_table())
        _write_atomic(_deduplicated(table), main)
        for part in parts:
            part.unlink(missing_ok=True)

    def close(self) -> None:
        self.fold()


__all__ = ['PARAM_PREFIX', 'RESULTS', 'SPEC', 'ResultsWriter', 'decode_param',
           'finished_ids', 'full_row', 'read_results', 'schema_for']
