"""Message definitions and type hashes from the installed interface packages, as in rosbag2.

rosbag2 Jazzy (``rosbag2_cpp::LocalMessageDefinitionSource``) writes one MCAP schema per type,
encoding ``ros2msg``: the type's ``.msg`` file verbatim, then, depth-first, each dependency not
yet written, each preceded by a newline, a line of 80 ``=`` and ``MSG: pkg/Type``. A file's
dependencies are the field types its lines start with (regex below, the one rosbag2 uses),
minus the primitives, *sorted* (rosbag2 keeps them in a ``std::set``), a bare ``Type`` being
``<own package>/Type``. The wheels install the ``.msg`` files to ``<prefix>/share/<pkg>/msg/``
but do not set AMENT_PREFIX_PATH, so the share directory is looked up next to the Python
package as well.

The type hash (REP-2011 ``RIHS01_…``) is read from the ``<Type>.json`` type description the
interface generator installs beside the ``.msg`` file: the same value the middleware reports
for a publisher (``TopicEndpointInfo.topic_type_hash``).
"""

from __future__ import annotations

import functools
import importlib.util
import json
import os
import re
import sys
from pathlib import Path

from tdc_control.bag.metadata import BagError

SEPARATOR = '=' * 80 + '\n'
# rosbag2's MSG_FIELD_TYPE_REGEX: a field type at the start of a line ("foo_msgs/Bar" in
# "foo_msgs/Bar[] bar"); ASCII so that \s means what std::regex's ECMAScript \s means.
_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+', re.ASCII)
_PRIMITIVES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16',
    'int32', 'uint32', 'int64', 'uint64', 'string'))
_NAME = r'[a-zA-Z][a-zA-Z0-9_]*'
_TYPE = re.compile(rf'^({_NAME})/(?:({_NAME})/)?({_NAME})$')
# Recursion limit of rosbag2 (ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH).
_MAX_DEPTH = 50


def split_type(type_name: str) -> tuple[str, str, str]:
    """``pkg/msg/Type`` or ``pkg/Type`` → (pkg, 'msg', Type); ValueError otherwise."""
    match = _TYPE.match(type_name)
    if match is None:
        raise BagError(f'message type: {type_name!r} is not of the form pkg/msg/Type')
    return match.group(1), match.group(2) or 'msg', match.group(3)


def full_type_name(type_name: str) -> str:
    """``pkg/Type`` → ``pkg/msg/Type`` (the form topics and schemas carry)."""
    package, namespace, name = split_type(type_name)
    return f'{package}/{namespace}/{name}'


@functools.lru_cache(maxsize=None)
def share_dir(package: str) -> Path:
    """``<prefix>/share/<package>``: from AMENT_PREFIX_PATH if set, else beside the Python
    package (``<prefix>/lib/pythonX.Y/site-packages/<package>``), else ``sys.prefix``."""
    prefixes = [Path(p) for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    spec = importlib.util.find_spec(package)
    if spec is not None and spec.origin is not None:
        # <prefix>/lib/pythonX.Y/site-packages/<package>/__init__.py → <prefix>
        prefixes.append(Path(spec.origin).resolve().parents[4])
    prefixes += [Path(sys.prefix), Path(sys.base_prefix)]
    for prefix in prefixes:
        candidate = prefix / 'share' / package
        if candidate.is_dir():
            return candidate
    raise BagError(f'message package {package!r}: no share/{package} directory under '
                   f'{", ".join(str(p) for p in dict.fromkeys(prefixes))}')


def _interface_file(type_name: str, suffix: str) -> Path:
    package, namespace, name = split_type(type_name)
    path = share_dir(package) / namespace / f'{name}{suffix}'
    if not path.is_file():
        raise BagError(f'message type {type_name!r}: no definition file {path}')
    return path


@functools.lru_cache(maxsize=None)
def _msg_text(type_name: str) -> str:
    # Bytes as stored (rosbag2 reads the file unchanged); .msg files are UTF-8.
    return _interface_file(type_name, '.msg').read_bytes().decode('utf-8')


def dependencies(text: str, package: str) -> list[str]:
    """The non-primitive field types of a .msg text, as rosbag2 orders them (sorted)."""
    found = set()
    for match in _FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVES:
            continue
        found.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return sorted(found)


@functools.lru_cache(maxsize=None)
def message_definition(type_name: str) -> str:
    """The ``ros2msg`` schema text rosbag2 writes for ``type_name`` (pkg/msg/Type)."""
    seen: set[str] = set()

    def append(name: str, depth: int) -> str:
        if depth <= 0:
            raise BagError(f'message type {type_name!r}: definitions nest deeper than '
                           f'{_MAX_DEPTH}')
        text = _msg_text(name)
        result = text
        for dep in dependencies(text, split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                result += '\n' + SEPARATOR + f'MSG: {dep}\n' + append(dep, depth - 1)
        return result

    return append(type_name, _MAX_DEPTH)


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """The RIHS01 type description hash of ``type_name`` from its installed ``.json``."""
    full = full_type_name(type_name)
    path = _interface_file(full, '.json')
    try:
        hashes = json.loads(path.read_text('utf-8'))['type_hashes']
        return next(str(h['hash_string']) for h in hashes if h['type_name'] == full)
    except (KeyError, StopIteration, TypeError, json.JSONDecodeError) as exc:
        raise BagError(f'message type {full!r}: {path} holds no type hash for it '
                       f'({type(exc).__name__})') from None


def message_class(type_name: str) -> type:
    """The Python message class of ``pkg/msg/Type`` (imported from ``pkg.msg``)."""
    package, namespace, name = split_type(type_name)
    try:
        module = importlib.import_module(f'{package}.{namespace}')
        cls: type = getattr(module, name)
        return cls
    except (ImportError, AttributeError):
        raise BagError(f'message type {type_name!r}: no Python class {package}.{namespace}.'
                       f'{name} installed') from None
