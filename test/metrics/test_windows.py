"""The default metric windows (metrics.windows) are one pair: what ``tdc sim`` and
``tdc bag stats`` offer, what a run's metrics, the sim summary and a campaign default to."""

from __future__ import annotations

import argparse
import inspect

import numpy as np

from tdc_control.commands import bag_stats, sim
from tdc_control.metrics.run import run_metrics
from tdc_control.metrics.windows import DEFAULT_CUTOFF_HZ, DEFAULT_SETTLE_S
from tdc_control.sim.summary import summarise


def test_the_cli_offers_the_windows_the_metrics_default_to() -> None:
    parser = argparse.ArgumentParser()
    sub = parser.add_subparsers()
    sim.register(sub)
    bag_stats.register(sub)
    for argv in (['sim', '--controller', 'c.yaml', '--plant', 'p.yaml'], ['stats', 'bag']):
        args = parser.parse_args(argv)
        assert (args.settle, args.hf_cutoff) == (DEFAULT_SETTLE_S, DEFAULT_CUTOFF_HZ)
    for function, names in ((run_metrics, ('settle_s', 'cutoff_hz')),
                            (summarise, ('settle_s', 'cutoff_hz'))):
        parameters = inspect.signature(function).parameters
        assert tuple(parameters[name].default for name in names) == (DEFAULT_SETTLE_S,
                                                                     DEFAULT_CUTOFF_HZ)


def test_a_run_s_metrics_carry_the_default_windows() -> None:
    time_s = np.arange(1000) * 0.001
    metrics = run_metrics(time_s, np.zeros((1000, 1)), np.sin(time_s)[:, None], ['j'], [1.0])
    assert (metrics.settle_s, metrics.cutoff_hz) == (DEFAULT_SETTLE_S, DEFAULT_CUTOFF_HZ)
