"""One params file for several nodes: which section a parameter came from decides what an
unknown name is (no ROS import: the nodes and the offline tools share it).

A ROS launch setup often keeps every node's parameters in one file under the wildcard
section ``/**``; rcl hands each node the union of the wildcard sections and its own, so a
node cannot tell from its overrides which section a name came from. This module reads the
files again and says, per name:

- from a section for this node (``tdc_controller:``, ``/tdc_controller:``,
  ``/ns/tdc_controller:``, ``/**/tdc_controller:``), or given with ``-p`` (in no file): an
  unknown name is an error with its did-you-mean, as before (a typo is a typo);
- only from wildcard sections (``/**``, ``/*``, ``/ns/*``): a name that is another node's
  parameter of this package (the plant's for the controller, the controller's for the plant)
  is skipped silently; any other unknown name is a warning with its did-you-mean, not an
  error (it may belong to a node of another package).

A section matches the node as rcl matches node names: ``*`` one token, ``**`` any number;
a key without a leading ``/`` is a node name in the root namespace.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

from tdc_control.params import ConfigError, check_names
from tdc_control.params_files import flatten, read_text_file, yaml_load

_WILDCARDS = ('*', '**')


def section_matches(key: str, fully_qualified_name: str) -> bool:
    """Does params-file section ``key`` apply to the node ``fully_qualified_name``
    (``/ns/name``)? rcl's rule: ``*`` matches one token, ``**`` zero or more."""
    if not key.startswith('/'):
        key = '/' + key
    pattern = ''
    for token in key.strip('/').split('/'):
        if token == '**':
            pattern += '(/[^/]+)*'
        else:
            pattern += '/' + ('[^/]+' if token == '*' else re.escape(token))
    return re.fullmatch(pattern or '/', fully_qualified_name) is not None


def is_wildcard(key: str) -> bool:
    """A section for many nodes: its last token (the node name) is ``*`` or ``**``."""
    return key.rstrip('/').split('/')[-1] in _WILDCARDS


@dataclass(frozen=True)
class NameOrigins:
    """The names the params files give a node: ``own`` from sections for this node,
    ``wildcard`` from wildcard sections only."""

    own: frozenset[str]
    wildcard: frozenset[str]


def name_origins(paths: Iterable[str | Path], fully_qualified_name: str) -> NameOrigins:
    """Where each name of the params files ``paths`` comes from for this node."""
    own: set[str] = set()
    wildcard: set[str] = set()
    for path in paths:
        document = yaml_load(read_text_file(path, 'params file'))
        if not isinstance(document, Mapping):
            continue            # rcl refused it already (the node would not have started)
        for key, body in document.items():
            if not (isinstance(key, str) and section_matches(key, fully_qualified_name)):
                continue
            if not isinstance(body, Mapping) or not isinstance(
                    body.get('ros__parameters'), Mapping):
                continue
            names = flatten(body['ros__parameters'])
            (wildcard if is_wildcard(key) else own).update(names)
    return NameOrigins(frozenset(own), frozenset(wildcard - own))


def sort_unknown(names: Iterable[str], known: Iterable[str], others: Iterable[str],
                 origins: NameOrigins, where: str) -> tuple[set[str], list[str]]:
    """The unknown names to drop and the warnings for them, by where they came from
    (module docstring); a :class:`ConfigError` for the unknown names from the node's own
    sections or from no file (``-p``), with their did-you-mean.

    ``known``: this node's parameters; ``others``: the other nodes' of this package."""
    known = set(known)
    others = set(others)
    unknown = sorted({name for name in names if name not in known})
    strict = [name for name in unknown if name not in origins.wildcard]
    check_names(strict, known, where)
    foreign = [name for name in unknown if name not in others]
    warnings = []
    for name in foreign:
        # the typo may be of either node's name: the file is for both
        close = difflib.get_close_matches(name, sorted(known | others), n=1)
        warnings.append(f'{where}: {name!r} (under a wildcard section) is no parameter of '
                        'this node nor of the other nodes of tdc_control; ignored'
                        + (f' (did you mean {close[0]!r}?)' if close else ''))
    return set(unknown), warnings


def package_parameter_names(node_name: str) -> set[str]:
    """The parameters of this package's nodes other than ``node_name``: the plant's (every
    model's) for the controller, the controller's (every law's) for the plant; none for a
    node of another name."""
    from tdc_control import interface
    if node_name == interface.CONTROLLER_NODE:
        from tdc_plant_sim.node_specs import PLANT_NODE_SPECS
        from tdc_plant_sim.registry import PLANTS, plant_specs
        return {s.name for model in PLANTS for s in plant_specs(model)} | {
            s.name for s in PLANT_NODE_SPECS}
    if node_name == interface.PLANT_NODE:
        from tdc_control.loop.validation import controller_specs
        return {s.name for s in controller_specs()}
    return set()


def params_files(argv: Sequence[str]) -> list[str]:
    """The ``--params-file`` paths of the ``--ros-args`` parts of a command line."""
    paths: list[str] = []
    inside = False
    args = list(argv)
    for i, arg in enumerate(args):
        if arg == '--ros-args':
            inside = True
        elif arg == '--':
            inside = False
        elif inside and arg == '--params-file' and i + 1 < len(args):
            paths.append(args[i + 1])
    return paths


__all__ = ['ConfigError', 'NameOrigins', 'is_wildcard', 'name_origins',
           'package_parameter_names', 'params_files', 'section_matches', 'sort_unknown']
