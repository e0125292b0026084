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
    """A rosbags message object from CDR bytes (BagError, a ValueError, if they do not
    parse).

    Bytes after the message are accepted, as rclpy's and rosbag2's deserialisers (Fast CDR)
    accept them: rclpy's ``serialize_message`` leaves such slack (8 bytes for each empty
    float64 sequence of a JointState, for one), and a bag written by a script through it —
    the usual rosbag2_py recipe — holds those buffers. rosbags alone allows 3 bytes of
    padding and refuses the rest, so such a message is read again without that check.
    """
    store = typestore(type_name)
    full = schema.full_type_name(type_name)
    try:
        return store.deserialize_cdr(data, full)
    except Exception as exc:   # rosbags raises assorted errors on malformed input
        error = exc
    if len(data) >= 4 and bytes(data[:2]) in (b'\x00\x00', b'\x00\x01'):
        msgdef = store.get_msgdef(full)
        read = msgdef.deserialize_cdr_le if data[1] else msgdef.deserialize_cdr_be
        try:
            message, _ = read(data[4:], 0, msgdef.cls, store)
            return message
        except Exception:  # noqa: BLE001 - malformed: the first error says why
            pass
    raise BagError(f'{type_name}: cannot deserialise {len(data)} bytes '
                   f'({type(error).__name__}: {error})') from None
