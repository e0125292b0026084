"""A spec's runs: every grid point × the seeded random samples, each fully resolved.

A run is what one ``tdc sim`` call runs: the spec's params files with ``--set`` overrides
(the spec's fixed ones, then the grid point's, then the samples'), its ``--latency`` and
``--latency-seed``. Its ``seed`` is derived from the spec's seed, the grid point's values and
the sample's index (not from positions in the spec: adding a grid value leaves the other
runs as they were), and seeds both the random draws and the latency distribution. Its
``run_id`` hashes what the run computes (the params files' contents, the run options, the
resolved parameters and the seed), so a rerun of the same spec finds its finished runs.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import shlex
from collections.abc import Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from tdc_control.campaign.spec import LATENCY, CampaignSpec


@dataclass(frozen=True)
class Run:
    """One resolved run. ``params``: the varied and fixed parameters by name (``latency``
    among them when given), as the overrides set them."""

    run_id: str
    seed: int
    grid_point: int
    sample: int
    params: dict[str, Any]

    @property
    def overrides(self) -> list[str]:
        """The ``tdc sim --set NAME=VALUE`` texts (values in JSON, a subset of YAML, so
        floats round-trip exactly)."""
        return [f'{name}={json.dumps(value)}' for name, value in self.params.items()
                if name != LATENCY]

    def latency(self, spec: CampaignSpec) -> str | None:
        value = self.params.get(LATENCY)
        return None if value is None else str(value)

    def latency_seed(self, spec: CampaignSpec) -> int:
        return self.seed if spec.latency_seed is None else int(spec.latency_seed)

    def sim_command(self, spec: CampaignSpec) -> list[str]:
        """The ``tdc sim`` call that is this run (its ``--json`` is this run's row)."""
        command = ['tdc', 'sim', '--controller', spec.controller, '--plant', spec.plant,
                   '--duration', repr(spec.duration_s), '--settle', repr(spec.settle_s),
                   '--hf-cutoff', repr(spec.hf_cutoff_hz)]
        for text in spec.events:
            command += ['--event', text]
        for text in self.overrides:
            command += ['--set', text]
        latency = self.latency(spec)
        if latency is not None:
            command += ['--latency', latency, '--latency-seed', str(self.latency_seed(spec))]
        return command + ['--json']

    def sim_command_text(self, spec: CampaignSpec) -> str:
        return shlex.join(self.sim_command(spec))


def _digest(*parts: Any) -> str:
    return hashlib.sha256(json.dumps(parts, sort_keys=True).encode()).hexdigest()


def run_seed(spec_seed: int, point: dict[str, Any], sample: int) -> int:
    """The seed of sample ``sample`` at grid point ``point`` (a 63-bit integer)."""
    return int(_digest('seed', spec_seed, point, sample)[:15], 16)


def grid_points(spec: CampaignSpec) -> Iterator[dict[str, Any]]:
    """Every combination of the grid's values, the first name varying slowest."""
    names = list(spec.grid)
    for values in itertools.product(*(spec.grid[n] for n in names)):
        yield dict(zip(names, values))


def expand(spec: CampaignSpec) -> list[Run]:
    """The spec's runs, grid point by grid point, sample by sample."""
    runs = []
    base = spec.base_hash
    for index, point in enumerate(grid_points(spec)):
        for sample in range(spec.samples):
            seed = run_seed(spec.seed, point, sample)
            rng = np.random.default_rng(seed)
            drawn = {name: dist.draw(rng) for name, dist in spec.random.items()}
            params: dict[str, Any] = dict(spec.fixed)
            if spec.latency is not None:
                params[LATENCY] = spec.latency
            params.update(point)
            params.update(drawn)
            latency_seed = seed if spec.latency_seed is None else spec.latency_seed
            run_id = _digest('run', base, params, seed, latency_seed)[:16]
            runs.append(Run(run_id, seed, index, sample, params))
    return runs


__all__ = ['Run', 'expand', 'grid_points', 'run_seed']
