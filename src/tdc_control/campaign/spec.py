"""The campaign spec (``tdc campaign SPEC.yaml``): parsed and checked before any run starts.

A spec names the params files every tool takes, the ``tdc sim`` options of each run, a grid
(every combination of the values listed) and seeded random samples per grid point::

    controller: config/tdcim.yaml
    plant: config/arm_1dof.yaml
    duration: 2.0                 # s per run; also settle, hf_cutoff, events, latency
    set: {k_d: [20.0]}            # fixed overrides of every run (optional)
    grid:
      m_bar: [[0.3], [0.5]]       # any name `tdc sim --set` accepts, controller or plant
      latency: [0.0, 0.0003]      # as `tdc sim --latency` takes it
    random:
      samples: 20
      seed: 1
      mass: {uniform: [0.8, 1.5]} # uniform, normal, loguniform, choice

Every refusal is a :class:`~tdc_control.campaign.errors.SpecError` naming the key and the
value: an unknown key, a parameter name neither the controller's law nor the plant's model
declares, a distribution with bad bounds, an empty grid.
"""

from __future__ import annotations

import difflib
import hashlib
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from tdc_control import interface
from tdc_control.campaign.errors import SpecError
from tdc_control.latency.model import LatencyModel
from tdc_control.metrics.windows import DEFAULT_CUTOFF_HZ, DEFAULT_SETTLE_S
from tdc_control.params import ConfigError
from tdc_control.params_files import load_params_file
from tdc_control.sim.configs import controller_parameter_names, plant_parameter_names
from tdc_control.sim.simulate import Event
from tdc_plant_sim.registry import MODEL_SPEC

TOP_KEYS = ('controller', 'plant', 'duration', 'settle', 'hf_cutoff', 'events', 'latency',
            'latency_seed', 'set', 'grid', 'random', 'description')
DISTRIBUTIONS = ('uniform', 'normal', 'loguniform', 'choice')
# Varied like a parameter, passed as `tdc sim --latency` (not --set).
LATENCY = 'latency'
# Above this many runs a spec is refused: a typo in a grid, not a study.
MAX_RUNS = 1_000_000


@dataclass(frozen=True)
class Distribution:
    """One random parameter: ``kind`` of :data:`DISTRIBUTIONS` with its ``args``
    (uniform/loguniform: low, high; normal: mean, std; choice: the values). Bounds may be
    scalars or per-joint lists of one length; a draw is then a list."""

    kind: str
    args: tuple[Any, ...]

    def draw(self, rng: np.random.Generator) -> Any:
        if self.kind == 'choice':
            return self.args[int(rng.integers(len(self.args)))]
        a, b = (np.asarray(v, dtype=float) for v in self.args)
        if self.kind == 'uniform':
            value = rng.uniform(a, b)
        elif self.kind == 'loguniform':
            value = np.exp(rng.uniform(np.log(a), np.log(b)))
        else:
            value = rng.normal(a, b)
        return value.tolist() if np.ndim(value) else float(value)


@dataclass(frozen=True)
class CampaignSpec:
    """A checked spec. ``controller_text``/``plant_text`` are the params files' contents,
    read once: every run (on any worker) runs these, whatever happens to the files later."""

    path: str
    controller: str
    plant: str
    controller_text: str
    plant_text: str
    duration_s: float
    settle_s: float = DEFAULT_SETTLE_S
    hf_cutoff_hz: float = DEFAULT_CUTOFF_HZ
    events: tuple[str, ...] = ()
    latency: Any = None
    latency_seed: int | None = None
    fixed: dict[str, Any] = field(default_factory=dict)
    grid: dict[str, list[Any]] = field(default_factory=dict)
    samples: int = 1
    seed: int = 0
    random: dict[str, Distribution] = field(default_factory=dict)

    @property
    def base_hash(self) -> str:
        """What every run shares, hashed: the files' contents and the run options."""
        text = repr((self.controller_text, self.plant_text, self.duration_s, self.settle_s,
                     self.hf_cutoff_hz, self.events))
        return hashlib.sha256(text.encode()).hexdigest()

    @property
    def grid_points(self) -> int:
        return math.prod(len(v) for v in self.grid.values())

    @property
    def run_count(self) -> int:
        return self.grid_points * self.samples


def _number(path: str, key: str, value: Any, minimum: float | None = None,
            integer: bool = False) -> Any:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if ok and integer:
        ok = isinstance(value, int)
    if ok:
        ok = math.isfinite(value) and (minimum is None or value >= minimum)
    if not ok:
        rule = 'an integer' if integer else 'a finite number'
        if minimum is not None:
            rule += f' >= {minimum:g}'
        raise SpecError(path, key, f'{value!r}: expected {rule}')
    return value


def _param_name(path: str, key: str, name: Any, known: set[str]) -> str:
    if not isinstance(name, str) or name not in known:
        close = difflib.get_close_matches(str(name), sorted(known), n=1)
        raise SpecError(path, key, f"{name!r} is no parameter of the controller's law nor "
                        "the plant's model, nor latency"
                        + (f' (did you mean {close[0]!r}?)' if close else ''))
    return name


def _bounds(path: str, key: str, value: Any) -> np.ndarray:
    array = np.asarray(value, dtype=object)
    try:
        numbers = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        numbers = None
    if (numbers is None or numbers.ndim > 1 or numbers.size == 0
            or any(isinstance(v, bool) for v in array.reshape(-1))
            or not np.isfinite(numbers).all()):
        raise SpecError(path, key, f'{value!r}: expected a finite number or a list of them')
    return numbers


def parse_distribution(path: str, key: str, value: Any) -> Distribution:
    """``{uniform: [LOW, HIGH]}``, ``{loguniform: [LOW, HIGH]}``, ``{normal: [MEAN, STD]}``
    or ``{choice: [V1, V2, ...]}``; the bounds checked (LOW < HIGH, 0 < LOW for loguniform,
    STD >= 0, a non-empty choice)."""
    if not isinstance(value, Mapping) or len(value) != 1:
        raise SpecError(path, key, f'{value!r}: expected one of {{{", ".join(DISTRIBUTIONS)}'
                        '}: [...], e.g. {uniform: [0.0, 2.0]}')
    kind, args = next(iter(value.items()))
    where = f'{key}.{kind}'
    if kind not in DISTRIBUTIONS:
        raise SpecError(path, key, f'unknown distribution {kind!r} (expected one of '
                        f'{", ".join(DISTRIBUTIONS)})')
    if kind == 'choice':
        if not isinstance(args, list) or not args:
            raise SpecError(path, where, f'{args!r}: expected a non-empty list of values')
        return Distribution(kind, tuple(args))
    if not isinstance(args, list) or len(args) != 2:
        raise SpecError(path, where, f'{args!r}: expected [LOW, HIGH]' if kind != 'normal'
                        else f'{args!r}: expected [MEAN, STD]')
    a, b = (_bounds(path, where, v) for v in args)
    if a.shape != b.shape and a.size != 1 and b.size != 1:
        raise SpecError(path, where, f'{args!r}: the two bounds have different lengths')
    a, b = np.broadcast_arrays(a, b)
    if kind == 'normal':
        if (b < 0).any():
            raise SpecError(path, where, f'{args!r}: the standard deviation must be >= 0')
    elif not (a < b).all():
        raise SpecError(path, where, f'{args!r}: bad bounds, expected LOW < HIGH')
    elif kind == 'loguniform' and not (a > 0).all():
        raise SpecError(path, where, f'{args!r}: bad bounds, expected 0 < LOW < HIGH')
    shape = a.ndim
    return Distribution(kind, (a.tolist() if shape else float(a), b.tolist() if shape
                               else float(b)))


def _latency(path: str, key: str, value: Any) -> Any:
    """A latency as ``tdc sim --latency`` takes it (seconds, or its text), or None."""
    if value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, int | float | str):
        raise SpecError(path, key, f'{value!r}: expected seconds (e.g. 0.0003) or '
                        'uniform:LOW:HIGH, normal:MEAN:STD, bag:DIR')
    try:
        LatencyModel.parse(str(value))
    except ConfigError as exc:
        raise SpecError(path, key, str(exc)) from None
    return value


def _read(path: str, key: str, value: Any, base: Path) -> tuple[str, str]:
    """A params file named in the spec: as given when it exists from the current directory
    (as every tool takes paths), else relative to the spec's own directory."""
    if not isinstance(value, str) or not value:
        raise SpecError(path, key, f'{value!r}: expected the path of a params file')
    for candidate in (Path(value), base / value):
        if candidate.is_file():
            return str(candidate.resolve()), candidate.read_text(encoding='utf-8')
    raise SpecError(path, key, f'{value!r}: no such file (from here nor from {base})')


def load_spec(path: str | Path) -> CampaignSpec:
    """Read and check the spec at ``path`` (module docstring)."""
    where = str(path)
    try:
        document = yaml.safe_load(Path(path).read_text(encoding='utf-8'))
    except OSError as exc:
        raise ConfigError(f'{where}: cannot read the campaign spec ({exc.strerror})') from None
    except yaml.YAMLError as exc:
        raise ConfigError(f'{where}: not valid YAML ({" ".join(str(exc).split())})') from None
    return parse_spec(document, where, Path(path).resolve().parent)


def parse_spec(document: Any, where: str, base: Path | None = None) -> CampaignSpec:
    """Check a spec's document (a YAML map); ``base``: where relative paths may also be."""
    base = Path.cwd() if base is None else base
    if not isinstance(document, Mapping):
        raise SpecError(where, '(top)', f'expected a map of keys ({", ".join(TOP_KEYS)}), '
                        f'got {type(document).__name__}')
    for key in document:
        if key not in TOP_KEYS:
            close = difflib.get_close_matches(str(key), TOP_KEYS, n=1)
            raise SpecError(where, str(key), 'unknown key (expected one of '
                            f'{", ".join(TOP_KEYS)})'
                            + (f'; did you mean {close[0]!r}?' if close else ''))
    for key in ('controller', 'plant', 'duration'):
        if key not in document:
            raise SpecError(where, key, 'missing (the spec needs controller, plant and '
                            'duration)')
    controller, controller_text = _read(where, 'controller', document['controller'], base)
    plant, plant_text = _read(where, 'plant', document['plant'], base)
    plant_params = load_params_file(plant, interface.PLANT_NODE)
    model = plant_params.get('model', MODEL_SPEC.default)
    known = controller_parameter_names() | plant_parameter_names(model) | {LATENCY}
    duration = float(_number(where, 'duration', document['duration'], minimum=1e-9))
    settle = float(_number(where, 'settle', document.get('settle', DEFAULT_SETTLE_S), 0.0))
    cutoff = float(_number(where, 'hf_cutoff', document.get('hf_cutoff', DEFAULT_CUTOFF_HZ),
                           1e-9))
    events = document.get('events') or []
    if not isinstance(events, list) or not all(isinstance(e, str) for e in events):
        raise SpecError(where, 'events', f'{events!r}: expected a list of T:NAME=VALUE')
    for text in events:
        try:
            Event.parse(text)
        except ConfigError as exc:
            raise SpecError(where, 'events', str(exc)) from None
    latency_seed = document.get('latency_seed')
    if latency_seed is not None:
        _number(where, 'latency_seed', latency_seed, 0, integer=True)
    fixed = document.get('set') or {}
    if not isinstance(fixed, Mapping):
        raise SpecError(where, 'set', f'{fixed!r}: expected a map NAME: VALUE')
    for name in fixed:
        _param_name(where, f'set.{name}', name, known - {LATENCY})
    grid = _grid(where, document, known)
    samples, seed, random = _random(where, document.get('random'), known)
    if set(grid) & set(random):
        both = sorted(set(grid) & set(random))[0]
        raise SpecError(where, f'random.{both}', 'varied in grid too: one of them')
    latency = _latency(where, 'latency', document.get('latency'))
    for value in grid.get(LATENCY, []):
        _latency(where, 'grid.latency', value)
    spec = CampaignSpec(where, controller, plant, controller_text, plant_text, duration,
                        settle, cutoff, tuple(events), latency, latency_seed, dict(fixed),
                        grid, samples, seed, random)
    if spec.run_count > MAX_RUNS:
        raise SpecError(where, 'grid', f'{spec.run_count} runs: more than {MAX_RUNS}')
    return spec


def _grid(where: str, document: Mapping[str, Any], known: set[str]) -> dict[str, list[Any]]:
    if 'grid' not in document:
        return {}
    grid = document['grid']
    if not isinstance(grid, Mapping) or not grid:
        raise SpecError(where, 'grid', f'{grid!r}: empty grid: expected NAME: [VALUE, ...] '
                        'for at least one parameter (or leave grid out)')
    checked: dict[str, list[Any]] = {}
    for name, values in grid.items():
        key = f'grid.{name}'
        _param_name(where, key, name, known)
        if not isinstance(values, Sequence) or isinstance(values, str) or not values:
            raise SpecError(where, key, f'{values!r}: empty grid: expected a non-empty list '
                            'of values')
        checked[name] = list(values)
    return checked


def _random(where: str, section: Any, known: set[str]
            ) -> tuple[int, int, dict[str, Distribution]]:
    if section is None:
        return 1, 0, {}
    if not isinstance(section, Mapping):
        raise SpecError(where, 'random', f'{section!r}: expected a map (samples, seed, '
                        'NAME: {uniform: [LOW, HIGH]}, ...)')
    samples = _number(where, 'random.samples', section.get('samples', 1), 1, integer=True)
    seed = _number(where, 'random.seed', section.get('seed', 0), 0, integer=True)
    random = {}
    for name, value in section.items():
        if name in ('samples', 'seed'):
            continue
        key = f'random.{name}'
        _param_name(where, key, name, known)
        random[name] = parse_distribution(where, key, value)
    return samples, seed, random


__all__ = ['DISTRIBUTIONS', 'LATENCY', 'TOP_KEYS', 'CampaignSpec', 'Distribution', 'load_spec',
           'parse_distribution', 'parse_spec']
