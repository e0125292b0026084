"""The recorder under load: joint_states, effort_commands and controller_state at 1 kHz each for
60 s, recorded by ``tdc bag record`` with no message lost (counted against what the publisher,
a separate process, published). About 70 s."""

from __future__ import annotations

from pathlib import Path

import pytest
from support.bags import check_third_party_readers
from support.live_load import TOPICS

from tdc_control.bag import BagReader

pytestmark = [pytest.mark.ros, pytest.mark.slow]


def test_three_topics_at_1khz_for_60_s_lose_nothing(ros_env: dict[str, str],
                                                    tmp_path: Path) -> None:
    from support.bags import _record_run
    bag = tmp_path / 'soak'
    out, _ = _record_run(ros_env, bag, 1000.0, 60_000)
    for topic in TOPICS:
        assert f'{topic}: 60000 messages, lost 0' in out, out
    assert BagReader(bag).verify() == dict.fromkeys(TOPICS, 60_000)
    assert check_third_party_readers(bag) == dict.fromkeys(TOPICS, 60_000)
