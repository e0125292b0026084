"""The model loader's choices on an ``MjSpec``: controlled joints and the time step."""

from __future__ import annotations

import mujoco
import pytest

from tdc_plant_sim.mujoco_choices import choose_joints, choose_timestep, split_period

CHAIN = """<mujoco><option timestep="{dt}"/><worldbody>
<body name="l1"><joint name="a" axis="0 1 0"/><geom size="0.1" mass="1"/>
<body name="l2" pos="0.5 0 0"><joint name="b" axis="0 1 0"/><geom size="0.1" mass="1"/>
<body name="l3" pos="0.5 0 0"><joint name="c" axis="0 1 0"/><geom size="0.1" mass="1"/>
<body name="l4" pos="0.5 0 0"><joint name="d" axis="0 1 0"/><geom size="0.1" mass="1"/>
</body></body></body></body></worldbody>
<equality><joint joint1="b" joint2="c"/></equality></mujoco>"""

WHERE = "mujoco.model 'chain.xml'"


def spec(dt: float = 0.001) -> mujoco.MjSpec:
    return mujoco.MjSpec.from_string(CHAIN.format(dt=dt))


def test_split_period_whole_timesteps_and_a_rest() -> None:
    assert split_period(0.0005, 0.001) == (2, 0.0)
    assert split_period(1e-3 / 3, 1e-3) == (3, 0.0)            # round-off is a whole step
    n, rest = split_period(0.0004, 0.001)
    assert n == 2 and rest == pytest.approx(0.0002)
    assert split_period(0.001, 0.0005) == (0, 0.0005)          # shorter than one step


def test_joints_tied_by_an_equality_or_excluded_are_left_alone() -> None:
    notes: list[str] = []
    assert choose_joints(mujoco, spec(), (), ('d',), WHERE, notes) == ('a',)
    assert notes == ['joints controlled: a',
                     'joints left alone: b (tied by a joint equality, e.g. a mimic), '
                     'c (tied by a joint equality, e.g. a mimic), d (mujoco.exclude_joints)']


def test_requested_joints_are_taken_as_given_and_unknown_ones_named() -> None:
    notes: list[str] = []
    assert choose_joints(mujoco, spec(), ('c', 'b'), (), WHERE, notes) == ('c', 'b')
    assert notes[1] == 'joints left alone: a (not in joints), d (not in joints)'
    with pytest.raises(ValueError, match=r"joints: mujoco.model 'chain.xml' has no hinge/slide "
                       r"joint named 'x' \(the model has 'a', 'b', 'c', 'd'\)"):
        choose_joints(mujoco, spec(), ('a', 'x'), (), WHERE, [])


def test_no_joint_left_to_control_is_refused_with_the_reasons() -> None:
    with pytest.raises(ValueError, match=r'no joint to control .*a: mujoco.exclude_joints; '
                       r'b: tied .*name them in joints'):
        choose_joints(mujoco, spec(), (), ('a', 'd'), WHERE, [])


def test_timestep_kept_when_it_divides_the_period_else_refined() -> None:
    kept, notes = spec(0.0005), []
    choose_timestep(kept, 0.001, 0, notes)
    assert kept.option.timestep == 0.0005
    assert notes == ["timestep: 0.5 ms (the model's), 2 per L = 1 ms"]
    refined, notes = spec(0.002), []
    choose_timestep(refined, 0.001, 0, notes)
    assert refined.option.timestep == 0.001
    assert notes == ["timestep: 1 ms = L/1: the model's 2 ms does not divide L = 1 ms; "
                     'set mujoco.substeps to choose']
    chosen, notes = spec(0.0005), []
    choose_timestep(chosen, 0.001, 4, notes)
    assert chosen.option.timestep == 0.00025
    assert notes == ['timestep: 0.25 ms = L/4 (mujoco.substeps)']


def test_timestep_without_a_period_is_the_models_and_bad_substeps_refused() -> None:
    notes: list[str] = []
    choose_timestep(spec(0.002), None, 0, notes)
    assert notes == ["timestep: 2 ms (the model's)"]
    with pytest.raises(ValueError, match='mujoco.substeps: needs sample_period'):
        choose_timestep(spec(), None, 2, [])
    with pytest.raises(ValueError, match=r'mujoco.substeps: -1 must be >= 0 \(0: automatic\)'):
        choose_timestep(spec(), 0.001, -1, [])
