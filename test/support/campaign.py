"""Small campaign specs for the campaign tests (the 1-DOF arm, short runs) and helpers."""

from __future__ import annotations

import math
import socket
from pathlib import Path
from typing import Any

import yaml

REPO = Path(__file__).resolve().parents[2]
# Columns that differ between two computations of the same run (how long it took).
TIMING_COLUMNS = ('wall_s',)


def write_spec(path: Path, **changes: Any) -> Path:
    """A spec of 2 M̄ × 2 latencies × 2 samples of the tip mass, 0.3 s runs, with
    ``changes`` (a key set to None is left out)."""
    spec: dict[str, Any] = {
        'controller': str(REPO / 'config' / 'tdcim.yaml'),
        'plant': str(REPO / 'config' / 'arm_1dof.yaml'),
        'duration': 0.3,
        'settle': 0.1,
        'grid': {'m_bar': [[0.3], [0.7]], 'latency': [0.0, 'uniform:0.0001:0.0005']},
        'random': {'samples': 2, 'seed': 7, 'mass': {'uniform': [0.8, 1.5]}},
    }
    spec.update(changes)
    spec = {k: v for k, v in spec.items() if v is not None}
    path.write_text(yaml.safe_dump(spec), encoding='utf-8')
    return path


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return int(probe.getsockname()[1])


def same_value(a: Any, b: Any) -> bool:
    """Equal, with NaN equal to NaN and to None (JSON's null)."""
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(same_value(x, y) for x, y in zip(a, b))
    def missing(v: Any) -> bool:
        return v is None or (isinstance(v, float) and math.isnan(v))
    if missing(a) or missing(b):
        return missing(a) and missing(b)
    return bool(a == b)


def rows_without_timing(table: Any) -> list[dict[str, Any]]:
    return [{k: v for k, v in row.items() if k not in TIMING_COLUMNS}
            for row in table.to_pylist()]
