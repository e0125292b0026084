"""The payload of the MuJoCo plant: a fixed body's mass replaced, a moving link's added to."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from tdc_control.params import ConfigError
from tdc_plant_sim.mujoco_payload import Payload, find_body

ARM = """<mujoco><worldbody>
<body name="link"><joint name="a" axis="0 1 0"/>
<inertial pos="0.3 0 0" mass="1.5" diaginertia="0.02 0.03 0.04"/>
<body name="tool" pos="0.6 0 0"><inertial pos="0 0 0" mass="2" diaginertia="0.1 0.2 0.3"/>
</body></body></worldbody></mujoco>"""


def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(ARM)


def test_a_fixed_body_is_the_payload_its_inertia_scaled_with_its_mass() -> None:
    m = model()
    payload = Payload(m, find_body(mujoco, m, 'tool', 'here'))
    assert not payload.on_link and payload.mass0 == 2.0 and payload.as_loaded == 2.0
    payload.set_mass(5.0)
    assert payload.mass == 5.0
    np.testing.assert_allclose(m.body_inertia[payload.body], [0.25, 0.5, 0.75])


def test_a_moving_link_carries_the_payload_on_top_of_its_own_mass() -> None:
    m = model()
    payload = Payload(m, find_body(mujoco, m, 'link', 'here'))
    assert payload.on_link and payload.as_loaded == 0.0
    inertia = m.body_inertia[payload.body].copy()
    payload.set_mass(0.5)
    assert payload.mass == 0.5 and m.body_mass[payload.body] == 2.0
    np.testing.assert_array_equal(m.body_inertia[payload.body], inertia)


def test_bad_masses_and_unknown_bodies_are_refused_by_name() -> None:
    m = model()
    payload = Payload(m, find_body(mujoco, m, 'tool', 'here'))
    with pytest.raises(ConfigError, match=r'mujoco.payload_mass: -1.0 must be >= 0'):
        payload.set_mass(-1.0)
    with pytest.raises(ConfigError, match='mujoco.payload_mass: nan must be finite'):
        payload.set_mass(float('nan'))
    assert payload.mass == 2.0
    with pytest.raises(ConfigError, match=r'mujoco.payload_body: here has no body named '
                       r"'flange' \(bodies: 'link', 'tool'\)"):
        find_body(mujoco, m, 'flange', 'here')
