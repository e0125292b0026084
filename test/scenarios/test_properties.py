"""Property tests (hypothesis): the params-file and ``--set`` parsers, the parameter
validation and the laws.

- parsers: what ``dump_params_yaml`` writes, ``load_params_file`` reads back; a ``--set``
  written from a value parses to it; any text either parses or raises one ConfigError line;
- validation: random valid controller sets never raise; a random set with one invalid value
  always raises a one-line ConfigError that names that field first;
- laws: any finite sample sequence within bounds gives finite outputs within the limit.

Derandomized (fixed examples per run): a failure reproduces, CI stays deterministic.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tdc_control.laws import LAWS, build_law
from tdc_control.loop.validation import controller_specs, validate_params
from tdc_control.params import ConfigError, ParamSpec
from tdc_control.params_files import dump_params_yaml, load_params_file, parse_override

SETTINGS = settings(max_examples=50, deadline=None, derandomize=True,
                    suppress_health_check=[HealthCheck.too_slow])
SPECS = {spec.name: spec for spec in controller_specs()}
# Parameters whose valid values the generator draws (all numeric and choice specs of the
# laws and the reference; the node's own are structural and drawn from their defaults).
DRAWN = [s for s in SPECS.values() if s.name not in ('joints', 'command_type', 'cpu_affinity',
                                                     'thread_priority', 'cpu_dma_latency')]


def number_in(spec: ParamSpec, low: float = -1e3, high: float = 1e3) -> st.SearchStrategy:
    """Finite numbers the spec accepts, in a range where every law's design is well posed."""
    lo = low if spec.min_value is None else max(spec.min_value, low)
    hi = high if spec.max_value is None else min(spec.max_value, high)
    if spec.min_value is not None and spec.min_value >= 0:
        lo = max(lo, spec.min_value, 1e-3 if spec.gt is not None else lo)
    if spec.type.startswith('integer'):
        return st.integers(int(math.ceil(lo)), int(math.floor(hi)))
    return st.floats(lo, hi, allow_nan=False, allow_infinity=False,
                     exclude_min=spec.gt is not None)


def valid_value(spec: ParamSpec, n_joints: int) -> st.SearchStrategy:
    if spec.choices:
        return st.sampled_from(spec.choices)
    if spec.type == 'bool':
        return st.booleans()
    if spec.type.endswith('_array'):
        group = max(spec.per_joint, 1)
        size = st.sampled_from(sorted({group, group * n_joints}))
        return size.flatmap(lambda k: st.lists(number_in(spec), min_size=k, max_size=k))
    return number_in(spec)


@st.composite
def valid_sets(draw: Any) -> tuple[dict[str, Any], int]:
    n = draw(st.integers(1, 3))
    params: dict[str, Any] = {}
    for spec in DRAWN:
        if spec.name.startswith('ipid.') or spec.name in ('lqr.q', 'lqr.omega_n', 'lqr.zeta_n',
                                                          'sample_period'):
            continue
        if draw(st.booleans()):
            params[spec.name] = draw(valid_value(spec, n))
    params['sample_period'] = draw(st.sampled_from([1e-4, 5e-4, 1e-3, 2e-3]))
    # cross-field rules of the laws: iPID gains all three or none, K_D, K_P > 0 for Table 1
    # (when iPID derives its gains), the LQR integrator weighted (q[0] > 0)
    if draw(st.booleans()):
        for name in ('ipid.k', 'ipid.t_d', 'ipid.t_i'):
            params[name] = [draw(st.floats(1e-2, 1e3))]
    else:
        params['k_d'] = [draw(st.floats(1e-2, 1e3))]
        params['k_p'] = [draw(st.floats(1e-2, 1e3))]
    params['lqr.q'] = [draw(st.floats(1e-2, 1e4)), draw(st.floats(0, 1e2)),
                       draw(st.floats(0, 1e2))]
    params['lqr.b'] = [draw(st.floats(1e-1, 1e3))]
    # a plant model the Riccati solve can take: ζ_n = 341, ω_n = 999 puts a pole near −1.5
    # beside one near −6.8e5, and the Hamiltonian pencil is then numerically singular (the
    # law refuses it, naming lqr.q: right, but not a "valid" configuration to draw here)
    params['lqr.omega_n'] = [draw(st.floats(1.0, 1e3))]
    params['lqr.zeta_n'] = [draw(st.floats(0.05, 5.0))]
    params['lqr.r'] = [draw(st.floats(1e-3, 1e3))]
    params['law'] = draw(st.sampled_from(tuple(LAWS)))
    # the aligned estimate's loop delay: at most two sample periods (laws.tde_effort)
    if 'loop_delay' in params:
        params['loop_delay'] = draw(st.floats(0.0, 2.0)) * params['sample_period']
    # and filtered TDC aligns it only inside its time-delay estimate
    if params.get('tde_effort') == 'aligned' and params['law'] == 'filtered_tdc':
        params['filter_placement'] = 'tde_loop'
    return params, n


INVALID = st.sampled_from(['nan', 'inf', 'below', 'type', 'nested', 'length', 'choice'])


def invalid_value(spec: ParamSpec, kind: str, n_joints: int) -> Any | None:
    """A value the spec refuses, or None when ``kind`` does not apply to it."""
    array = spec.type.endswith('_array')
    wrap = (lambda v: [v]) if array else (lambda v: v)
    if kind == 'nan' and spec.type.startswith('double'):
        return wrap(math.nan)
    if kind == 'inf' and spec.type.startswith('double') and spec.finite:
        return wrap(math.inf)
    if kind == 'below' and spec.min_value is not None:
        return wrap(spec.min_value - 1.0 if spec.gt is None else spec.min_value)
    if kind == 'type':
        return True if spec.type != 'bool' else 'yes'
    if kind == 'nested' and array and spec.type != 'string_array':
        return [[1.0]]
    if kind == 'length' and spec.per_joint and n_joints > 1:
        return [1.0] * (spec.per_joint * n_joints + 1)
    if kind == 'choice' and spec.choices:
        return 'bogus'
    return None


@SETTINGS
@given(valid_sets())
def test_random_valid_sets_never_raise(case: tuple[dict[str, Any], int]) -> None:
    params, n = case
    checked = validate_params(params, n)
    law = build_law(checked, n)
    assert law.n_joints == n


@SETTINGS
@given(valid_sets(), st.sampled_from(DRAWN), INVALID)
def test_random_invalid_values_raise_one_line_naming_the_field(
        case: tuple[dict[str, Any], int], spec: ParamSpec, kind: str) -> None:
    params, n = case
    bad = invalid_value(spec, kind, n)
    if bad is None:
        return
    try:
        validate_params({**params, spec.name: bad}, n)
    except ConfigError as exc:
        message = str(exc)
        assert '\n' not in message
        assert exc.field == spec.name or exc.field.startswith(spec.name), message
        assert repr(bad) in message or str(bad) in message, message
    else:
        raise AssertionError(f'{spec.name} = {bad!r} was accepted')


# ------------------------------------------------------------------ parsers
@SETTINGS
@given(valid_sets())
def test_params_file_round_trip(case: tuple[dict[str, Any], int]) -> None:
    params, _ = case
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'params.yaml'
        path.write_text(dump_params_yaml(params))
        assert load_params_file(path) == params


@SETTINGS
@given(st.sampled_from(DRAWN), st.data())
def test_override_round_trip(spec: ParamSpec, data: Any) -> None:
    value = data.draw(valid_value(spec, 2))
    text = yaml.safe_dump(value, default_flow_style=True).strip()
    if text.endswith('...'):
        text = text[:-3].strip()
    name, parsed = parse_override(f'{spec.name}={text}')
    assert name == spec.name and parsed == value


@SETTINGS
@given(st.text(max_size=40))
def test_any_override_text_parses_or_is_one_line_config_error(text: str) -> None:
    try:
        name, _ = parse_override(text)
    except ConfigError as exc:
        assert '\n' not in str(exc)
    else:
        assert name and '=' in text


# ------------------------------------------------------------------ laws
@SETTINGS
@given(valid_sets(), st.data())
def test_laws_give_finite_saturated_outputs(case: tuple[dict[str, Any], int],
                                           data: Any) -> None:
    params, n = case
    limit = data.draw(st.floats(1e-2, 1e3))
    params = {**params, 'effort_limit': [limit]}
    law = build_law(validate_params(params, n), n)
    bound = data.draw(st.floats(1e-3, 10.0))
    samples = st.lists(st.floats(-bound, bound), min_size=n, max_size=n)
    law.reset(data.draw(samples), [0.0] * n)
    for _ in range(data.draw(st.integers(1, 30))):
        tau = law.step(data.draw(samples), data.draw(samples))
        assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= limit)


@SETTINGS
@given(st.text(max_size=120))
def test_any_params_file_text_loads_or_is_one_line_config_error(text: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'params.yaml'
        path.write_text(text, encoding='utf-8')
        try:
            params = load_params_file(path)
        except ConfigError as exc:
            assert '\n' not in str(exc) and str(path) in str(exc)
        else:
            assert isinstance(params, dict)


@SETTINGS
@given(st.dictionaries(st.sampled_from(['law', 'k_d', 'm_bar', 'reference', 'ipid', 'x']),
                       st.recursive(st.none() | st.booleans() | st.floats() | st.text(max_size=5),
                                    lambda inner: st.lists(inner, max_size=3)
                                    | st.dictionaries(st.text(max_size=3), inner, max_size=2),
                                    max_leaves=6), max_size=4))
def test_any_params_file_content_validates_or_is_one_line_config_error(
        tree: dict[str, Any]) -> None:
    """Whatever a params file holds, the controller check either accepts it or refuses it
    in one line naming a field: never another exception."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / 'params.yaml'
        path.write_text(yaml.safe_dump({'/**': {'ros__parameters': tree}}))
        try:
            params = load_params_file(path)
            validate_params(params, 1)
        except ConfigError as exc:
            assert '\n' not in str(exc) and exc.field
