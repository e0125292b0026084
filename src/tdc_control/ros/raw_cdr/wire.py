"""The CDR wire format the raw codec shares: encapsulation headers, the stamp layout, errors.
"""

from __future__ import annotations

import struct

import numpy as np

Array = np.ndarray


HEADER_SIZE = 4


CDR_BE = b'\x00\x00'


CDR_LE = b'\x00\x01'


# A joint name longer than this is not a name but a corrupt length (and would be copied).
MAX_STRING_BYTES = 1 << 16


NS_PER_S = 1_000_000_000


INT32_MIN, INT32_MAX = -(1 << 31), (1 << 31) - 1


_STAMP = struct.Struct('<iI')    # builtin_interfaces/Time, little endian


class CdrError(ValueError):
    """Bytes that are not a well-formed message; ``reason`` is the counter key."""

    def __init__(self, reason: str, detail: str) -> None:
        super().__init__(f'{reason}: {detail}')
        self.reason = reason
