"""``tdc gains``: TDCIM ↔ iPID gains by paper 000, Table 1, as a ready-to-use params YAML."""

from __future__ import annotations

import argparse
from typing import Any

from tdc_control.commands.common import float_list, print_json
from tdc_control.commands.summaries import SUMMARIES
from tdc_control.params import ConfigError
from tdc_control.params_files import dump_params_yaml


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        'gains', help=SUMMARIES['gains'])
    parser.add_argument('--sample-period', type=float, default=0.001, metavar='L',
                        help='sample period L in seconds (default 0.001)')
    parser.add_argument('--m-bar', type=float_list, help='M̄ per joint, e.g. 0.5 or [0.5, 1.2]')
    parser.add_argument('--k-d', type=float_list, help='K_D per joint')
    parser.add_argument('--k-p', type=float_list, help='K_P per joint')
    parser.add_argument('--from-ipid', action='store_true',
                        help='convert iPID gains (--k, --t-d, --t-i) to TDCIM ones')
    parser.add_argument('--k', type=float_list, help='iPID K per joint')
    parser.add_argument('--t-d', type=float_list, help='iPID T_D per joint (s)')
    parser.add_argument('--t-i', type=float_list, help='iPID T_I per joint (s)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tdc_control.laws import ipid_gains_from_tdcim, tdcim_gains_from_ipid
    period = args.sample_period
    m_bar: Any
    k_d: Any
    k_p: Any
    if args.from_ipid:
        missing = [f for f in ('k', 't_d', 't_i') if getattr(args, f) is None]
        if missing:
            flags = ', '.join('--' + name.replace('_', '-') for name in missing)
            raise ConfigError(f'--from-ipid needs {flags}')
        k, t_d, t_i = args.k, args.t_d, args.t_i
        m_bar, k_d, k_p = tdcim_gains_from_ipid(k, t_d, t_i, period)
    else:
        m_bar = args.m_bar if args.m_bar is not None else [0.5]
        k_d = args.k_d if args.k_d is not None else [20.0]
        k_p = args.k_p if args.k_p is not None else [100.0]
        k, t_d, t_i = ipid_gains_from_tdcim(m_bar, k_d, k_p, period)
    params = {'law': 'ipid', 'sample_period': period, 'm_bar': m_bar, 'k_d': k_d,
              'k_p': k_p, 'ipid.k': k, 'ipid.t_d': t_d, 'ipid.t_i': t_i}
    if args.json:
        print_json({key.replace('ipid.', 'ipid_'): value for key, value in params.items()})
    else:
        print('# Paper 000, Table 1: K = M̄·K_D/L², T_D = 1/K_D, T_I = K_D/K_P')
        print(dump_params_yaml(params), end='')
    return 0
