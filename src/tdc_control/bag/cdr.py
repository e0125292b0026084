"""CDR (de)serialisation without rclpy, for bags written offline and for analysis.

``rosbags``' serialiser with types built from the installed ``.msg`` files (the same text the
bag's schemas carry), so the bytes are exactly what rosbag2 stores: padding zeroed and no
trailing bytes (rclpy's ``serialize_message`` leaves uninitialised padding and extra trailing
bytes, which makes it non-deterministic and unacceptable to strict readers).
"""

from __future__ import annotations

import functools
from typing import Any

from tdc_control.bag import schema
from tdc_control.bag.metadata import BagError


@functools.lru_cache(maxsize=1)
def _store() -> Any:
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.EMPTY)


def typestore(*type_names: str) -> Any:
    """The shared typestore, with ``type_names`` (and their dependencies) registered."""
    from rosbags.typesys import get_types_from_msg
    store = _store()
    for type_name in type_names:
        full = schema.full_type_name(type_name)
        if full not in store.types:
            store.register(get_types_from_msg(schema.message_definition(full), full))
    return store


def serialize(message: Any) -> bytes:
    """The CDR bytes of a rosbags message object."""
    store = typestore(message.__msgtype__)
    return bytes(store.serialize_cdr(message, message.__msgtype__))


def deserialize(data: bytes, type_name: str) -> Any:
    """A rosbags message object from CDR bytes (ValueError if they do not parse)."""
    store = typestore(type_name)
    try:
        return store.deserialize_cdr(data, schema.full_type_name(type_name))
    except Exception as exc:   # rosbags raises assorted errors on malformed input
        raise BagError(f'{type_name}: cannot deserialise {len(data)} bytes '
                       f'({type(exc).__name__}: {exc})') from None
