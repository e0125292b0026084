"""ROS 2 params files, read and written: the YAML of ``--ros-args --params-file``.

The live nodes load ``config/*.yaml`` with ``--params-file``; the offline tools (``tdc sim``,
``tdc analyze``, ...) load the very same files with :func:`load_params_file`. Nested maps
under ``ros__parameters`` flatten to dotted names (``ipid: {k: ...}`` is the parameter
``ipid.k``), and numbers follow rcl's parser (``1e7`` is a double), exactly as rcl reads
them. The files the user names are read and written with one error line naming the file and
what is wrong with it (:func:`read_text_file`, :func:`write_text_file`).
"""

from __future__ import annotations

import copy
import functools
import os
import re
import stat
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml

from tdc_control.params import ConfigError, Params


class _ParamsLoader(yaml.SafeLoader):
    """YAML as rcl's params-file parser reads it: ``1e7`` and ``1.0e7`` are doubles (plain
    PyYAML, following YAML 1.1, reads them as strings)."""


_ParamsLoader.add_implicit_resolver(
    'tag:yaml.org,2002:float',
    re.compile(r"""^(?:[-+]?[0-9][0-9_]*\.[0-9_]*(?:[eE][-+]?[0-9]+)?
                   |[-+]?[0-9][0-9_]*[eE][-+]?[0-9]+
                   |[-+]?\.[0-9_]+(?:[eE][-+]?[0-9]+)?
                   |[-+]?\.(?:inf|Inf|INF)
                   |\.(?:nan|NaN|NAN))$""", re.X),
    list('-+0123456789.'))


def yaml_error_line(exc: yaml.YAMLError) -> str:
    """A YAML error in one line: the problem and where (PyYAML's message spans several)."""
    problem = getattr(exc, 'problem', None) or getattr(exc, 'context', None) or str(exc)
    mark = getattr(exc, 'problem_mark', None) or getattr(exc, 'context_mark', None)
    where = f' at line {mark.line + 1}, column {mark.column + 1}' if mark is not None else ''
    return ' '.join(f'{problem}{where}'.split())


def yaml_load(text: str) -> Any:
    """Parse YAML text with the params-file number rules (a copy of the parse: the same
    text, parsed once per process, e.g. a campaign's params files and overrides)."""
    return copy.deepcopy(_parsed(text))


@functools.lru_cache(maxsize=256)
def _parsed(text: str) -> Any:
    # PyYAML's pure-Python parser costs milliseconds per params file; errors are not cached
    return yaml.load(text, Loader=_ParamsLoader)


def read_text_file(path: str | Path, what: str, *, allow_empty: bool = False) -> str:
    """The UTF-8 text of a file the user named (``what``: 'params file', 'bag metadata', …),
    or one :class:`ConfigError` naming the file and what is wrong with it: missing,
    unreadable, a directory, not a regular file (a FIFO, socket or device: never opened, as
    reading one can block for ever), empty (only whitespace; unless ``allow_empty``), not
    UTF-8 (a binary file)."""
    path = Path(path)
    try:
        mode = os.stat(path).st_mode
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read {what} ({exc.strerror})') from None
    if stat.S_ISDIR(mode):
        raise ConfigError(f'{path}: {what} is a directory, expected a file')
    if not stat.S_ISREG(mode):
        raise ConfigError(f'{path}: {what} is not a regular file (a FIFO, socket or device)')
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ConfigError(f'{path}: cannot read {what} ({exc.strerror})') from None
    try:
        text = data.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise ConfigError(f'{path}: {what} is not UTF-8 text (byte {exc.start}: '
                          f'{data[exc.start:exc.start + 1]!r}; a binary file?)') from None
    if not allow_empty and not text.strip():
        raise ConfigError(f'{path}: {what} is empty')
    return text


def flatten(tree: Mapping[str, Any], prefix: str = '') -> Params:
    """Flatten nested maps to dotted parameter names, as rcl's params-file parser does."""
    flat: Params = {}
    for key, value in tree.items():
        name = f'{prefix}{key}'
        if isinstance(value, Mapping):
            flat.update(flatten(value, prefix=f'{name}.'))
        else:
            flat[name] = value
    return flat


def write_text_file(path: str | Path, text: str, what: str) -> None:
    """Write ``text`` (UTF-8) to a file the user named, replacing a regular file; a
    :class:`ConfigError` naming it for a directory or anything not a regular file (a FIFO
    would block until someone reads it) and for what the system refuses."""
    path = Path(path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        mode = None
    except OSError as exc:
        raise ConfigError(f'{path}: cannot write {what} ({exc.strerror})') from None
    if mode is not None and stat.S_ISDIR(mode):
        raise ConfigError(f'{path}: {what} is a directory, expected a file name')
    if mode is not None and not stat.S_ISREG(mode):
        raise ConfigError(f'{path}: {what} is not a regular file (a FIFO, socket or device)')
    try:
        path.write_text(text, encoding='utf-8')
    except OSError as exc:
        raise ConfigError(f'{path}: cannot write {what} ({exc.strerror})') from None


def load_params_file(path: str | Path, node_name: str | None = None) -> Params:
    """Read a ROS 2 params file and return its parameters as a flat ``{name: value}`` map.

    Sections for ``/**`` (every node) apply first, then the section of ``node_name`` if one is
    given, so node-specific values win, as with ``--params-file``.
    """
    path = Path(path)
    text = read_text_file(path, 'params file')
    try:
        document = yaml_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f'{path}: not valid YAML ({yaml_error_line(exc)})') from None
    if not isinstance(document, Mapping):
        raise ConfigError(f'{path}: expected a map of node names to ros__parameters, '
                          f'got {type(document).__name__}')
    sections = ['/**']
    if node_name:
        sections += [node_name, f'/{node_name}']
    params: Params = {}
    found = False
    for section in sections:
        if section not in document:
            continue
        body = document[section]
        if not isinstance(body, Mapping) or 'ros__parameters' not in body:
            raise ConfigError(f'{path}: section {section!r} has no ros__parameters map')
        if not isinstance(body['ros__parameters'], Mapping):
            raise ConfigError(f'{path}: {section}.ros__parameters must be a map')
        params.update(flatten(body['ros__parameters']))
        found = True
    if not found:
        raise ConfigError(f'{path}: no section {" or ".join(sections)!s} with ros__parameters')
    return params


def parse_override(text: str) -> tuple[str, Any]:
    """Parse one ``NAME=VALUE`` override; the value is read as YAML (``[35.0]``, ``ipid``)."""
    name, sep, raw = text.partition('=')
    name = name.strip()
    if not sep or not name:
        raise ConfigError(f'--set {text!r}: expected NAME=VALUE, e.g. k_d=[35.0]')
    try:
        value = yaml_load(raw) if raw.strip() else ''
    except yaml.YAMLError as exc:
        raise ConfigError(f'--set {text!r}: value is not valid YAML ({yaml_error_line(exc)})'
                          ) from None
    return name, value


def to_param_value(value: Any) -> Any:
    """Convert numpy values to plain Python (lists of float) for YAML and ROS parameters."""
    import numpy as np
    if isinstance(value, np.ndarray):
        return [float(v) for v in value.reshape(-1)]
    if isinstance(value, np.generic):
        return value.item()
    return value


def dump_params_yaml(params: Mapping[str, Any], node: str = '/**') -> str:
    """Render flat dotted parameters as a params-file YAML (nested maps, one node section)."""
    tree: dict[str, Any] = {}
    for name, value in params.items():
        parts = name.split('.')
        branch = tree
        for part in parts[:-1]:
            branch = branch.setdefault(part, {})
        branch[parts[-1]] = to_param_value(value)
    return yaml.safe_dump({node: {'ros__parameters': tree}}, sort_keys=False,
                          default_flow_style=None)
