"""Which joint_states fields a sample must have finite: the ones the law reads.

A stock ros2_control robot's joint_state_broadcaster publishes position, velocity and
effort arrays of full length, with NaN for every state interface a joint does not have
(a joint without an effort state interface carries ``effort: .nan``). Position is read by
every law; the effort only by an estimate that reads the measured effort (``tde_effort:
measured``); the velocity by none (the loop uses it, when finite, to bridge a gap in the
samples). So a NaN in a field that is not read drops that field from the sample (as if the
message had none), and a NaN in a read field rejects the sample, counted under the field's
name (``non_finite.position``, ``non_finite.effort``).
"""

from __future__ import annotations

from typing import Any

import numpy as np

FIELDS = ('position', 'velocity', 'effort')


def _finite(values: np.ndarray | None) -> bool:
    return values is None or bool(np.isfinite(values).all())


def apply_field_rules(sample: Any, reads_effort: bool) -> tuple[Any, str]:
    """(the sample with its unread non-finite fields dropped, '' or the first read field
    that is not finite). ``sample``: a :class:`tdc_control.loop.Sample`."""
    if not _finite(sample.position):
        return sample, 'position'
    changes: dict[str, Any] = {}
    if not _finite(sample.velocity):
        changes['velocity'] = None
    if not _finite(sample.effort):
        if reads_effort:
            return sample, 'effort'
        changes['effort'] = None
    return (sample._replace(**changes) if changes else sample), ''
