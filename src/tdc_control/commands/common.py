"""What the sub-commands share: the argument groups of their parsers (the params files with
``--set`` overrides, the latency, the region, the metrics windows, a bag's topics, per-joint
values) and the output helpers (:func:`print_json`, :func:`format_joint_values`).

Registering a command's parser runs this module, so it imports only the package's light
modules (no numpy: :func:`print_json` imports it when it runs).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Iterable
from typing import Any

import yaml

from tdc_control.analysis.choices import EFFORT_CHOICES
from tdc_control.metrics.windows import DEFAULT_CUTOFF_HZ, DEFAULT_SETTLE_S
from tdc_control.params_files import yaml_load


def add_config_arguments(parser: Any, controller_example: str | None,
                         plant_example: str) -> None:
    """``--controller`` (unless ``controller_example`` is None), ``--plant`` and ``--set``:
    the params files and overrides every offline command takes, read by :func:`load_configs`.
    """
    if controller_example is not None:
        parser.add_argument('--controller', required=True, metavar='CONFIG',
                            help=f'controller params file (e.g. {controller_example})')
    parser.add_argument('--plant', required=True, metavar='CONFIG',
                        help=f'plant params file (e.g. {plant_example})')
    parser.add_argument('--set', action='append', default=[], metavar='NAME=VALUE',
                        dest='overrides', help='override a parameter of the params file(s) '
                        '(YAML value), e.g. --set law=ipid --set k_d=[35.0]')


def add_latency_arguments(parser: Any) -> None:
    """``--latency SPEC`` and ``--latency-seed N`` (``tdc sim``), read by
    :func:`tdc_control.latency.model.latency_from_arguments`."""
    parser.add_argument('--latency', metavar='SPEC',
                        help='transport latency of each command: seconds (e.g. 0.0003), '
                        "uniform:LOW:HIGH, normal:MEAN:STD, bag:DIR (a recorded live run's "
                        'latencies, resampled) or bag-sequence:DIR (the same, tick by tick in '
                        'their recorded order), or ros2_control (one period: read → '
                        'update → write of a stock ros2_control chain); the plant then '
                        'reports the '
                        "period's mean applied effort, as the real-time plant node does")
    parser.add_argument('--latency-seed', type=int, default=0, metavar='N',
                        help='seed of the latency distribution (default 0)')


def add_region_arguments(parser: Any, region_help: str, samples: int, effort_help: str
                         ) -> None:
    """``--region``, ``--samples``, ``--duration``, ``--payload``, ``--latency`` and
    ``--effort``: the operating range ``tdc analyze`` and ``tdc tune`` both take
    (:mod:`tdc_control.analysis.region` reads it)."""
    parser.add_argument('--region', metavar='REGION', help=region_help)
    parser.add_argument('--samples', '--workspace', type=int, default=samples, dest='samples',
                        metavar='SAMPLES',
                        help=f'poses sampled from the region (default {samples})')
    parser.add_argument('--duration', type=float, default=10.0,
                        help='seconds of the reference for --region reference (default 10)')
    parser.add_argument('--payload', metavar='MIN:MAX',
                        help="payload range (the plant's payload parameter, kg), 3 values")
    parser.add_argument('--latency', default='0', metavar='SPEC',
                        help='transport latency state → command: seconds (default 0), or '
                        'uniform:LOW:HIGH / normal:MEAN:STD (their mean), bag:DIR or '
                        'bag-sequence:DIR (the mean sample → command latency the plant '
                        'applied in the recorded run), or ros2_control (one period: a stock '
                        'ros2_control chain)')
    parser.add_argument('--effort', choices=EFFORT_CHOICES, help=effort_help)
    parser.add_argument('--loop-delay', type=float, metavar='S',
                        help="loop_delay of the aligned estimate (default: the config's; "
                        'with --effort aligned and none configured, the --latency)')


def add_metrics_arguments(parser: Any) -> None:
    """``--settle`` and ``--hf-cutoff``: the windows of :mod:`tdc_control.metrics.run`."""
    parser.add_argument('--settle', type=float, default=DEFAULT_SETTLE_S, metavar='S',
                        help='settling window (s) left out of the "after settle" maxima, the '
                        f'saturation and chatter metrics (default {DEFAULT_SETTLE_S:g})')
    parser.add_argument('--hf-cutoff', type=float, default=DEFAULT_CUTOFF_HZ, metavar='HZ',
                        help='effort above this frequency is the high-frequency part of the '
                        f'chatter metrics (default {DEFAULT_CUTOFF_HZ:g})')


def add_topic_arguments(parser: Any) -> None:
    """``--joint-states`` and ``--commands`` (shared by the commands that read a loop's bag)."""
    parser.add_argument('--joint-states', metavar='TOPIC', default=None,
                        help='sensor_msgs/msg/JointState topic of the measured states '
                        '(default: the one JointState topic not named like commands)')
    parser.add_argument('--commands', metavar='TOPIC', default=None,
                        help='command topic, JointState or std_msgs/msg/Float64MultiArray '
                        '(default: the one such topic named like commands, if any)')


def float_list(text: str) -> list[float]:
    """An argument's per-joint values: one number or a YAML list of them (``0.5``,
    ``[0.5, 1.2]``), as an argparse ``type``."""
    try:
        value = yaml_load(text)
    except yaml.YAMLError:
        raise argparse.ArgumentTypeError(f'{text!r} is not a number or a list') from None
    values = value if isinstance(value, list) else [value]
    try:
        return [float(v) for v in values]
    except (TypeError, ValueError):
        raise argparse.ArgumentTypeError(f'{text!r} is not a number or a list') from None


def print_json(data: Any) -> None:
    """One JSON object on stdout (numpy values converted)."""
    import numpy as np

    def default(value: Any) -> Any:
        if isinstance(value, np.ndarray):
            return value.tolist()
        if isinstance(value, np.generic):
            return value.item()
        raise TypeError(f'not JSON serialisable: {type(value).__name__}')
    def finite(value: Any) -> Any:
        # JSON has no NaN or infinity: a value that is not a number is null.
        if isinstance(value, float | np.floating) and not np.isfinite(value):
            return None
        if isinstance(value, np.ndarray):
            return finite(value.tolist())
        if isinstance(value, dict):
            return {k: finite(v) for k, v in value.items()}
        if isinstance(value, list | tuple):
            return [finite(v) for v in value]
        return value
    print(json.dumps(finite(data), default=default, allow_nan=False))


def format_joint_values(values: Iterable[float], fmt: str = '{:.6g}') -> str:
    return ', '.join(fmt.format(v) for v in values)
