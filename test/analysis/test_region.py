"""Poses and payloads where a loop has to work (analysis.region): a box, the reference, a
bag; bad regions refused."""

from __future__ import annotations

from support.cli import run_analyze
from support.loop_validation import (
    CONFIG,
)

from tdc_control import cli


def test_analyze_rejects_bad_region_and_payload(capsys) -> None:
    base = ['tdc', 'analyze', '--controller', str(CONFIG / 'tdcim_arm6.yaml'), '--plant',
            str(CONFIG / 'arm6.yaml')]
    for extra, field in ((['--region', '[0,1]±[0.1]'], 'pose'),
                         (['--region', 'nowhere'], '--region'),
                         (['--payload', '5:1'], '--payload'),
                         (['--latency', '-1'], 'latency')):
        assert cli.main(base[1:] + extra) == 2
        assert field in capsys.readouterr().err


def test_region_from_a_bag_and_from_the_reference(capsys) -> None:
    """--region from the joint_states of a recorded bag (bags/tdcim: the 1-DOF arm live) and
    from the configured reference: the poses are the run's (within the eq. 33 amplitude)."""
    base = ['--controller', str(CONFIG / 'tdcim.yaml'), '--plant', str(CONFIG / 'arm_1dof.yaml')]
    for region in (str(CONFIG.parent / 'bags' / 'tdcim'), 'reference'):
        out = run_analyze([*base, '--region', region, '--samples', '6'], capsys)
        assert out['region']['poses'] == 6
        worst = out['region']['worst']['pose'][0]
        assert abs(worst) <= 0.1746 + 1e-3
        assert out['region']['stable_everywhere'] is True
