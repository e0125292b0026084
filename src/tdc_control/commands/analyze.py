"""``tdc analyze``: discrete stability of a configured loop (margins, critical gain, poles).

- ``filtered_tdc`` on the azimuth stage (paper 001, eq. 14, Fig. 4): gain and phase margins,
  the critical (smallest stable) b̂, the closed-loop poles; ``--sweep b_hat=A:B:N`` gives one
  entry per value, ``--plot FILE.png`` the Nyquist curves with and without the filter.
  b̂ is in rad/(V·s²) like the configs; ``--deg`` reads and prints it in the paper's
  deg/(V·s²) (``--deg --sweep b_hat=300:1500:5``).
- ``tdc``, ``tdcim``, ``ipid`` (and ``filtered_tdc``) on the configured plant, n joints
  (:mod:`tdc_control.analysis`): the linearised discrete closed loop at a frozen pose
  with the full M(q), joint damping, gravity stiffness, the transport ``--latency`` (exact
  fractional delay) and the effort the estimate uses (``--effort``, default the config's
  ``use_measured_effort``): spectral radius, stable or not, per joint the M̄ window with the
  others held (both edges, which binds and why), the scale window (all M̄ × c), the critical
  latency; over ``--region`` and ``--payload`` the worst pose and payload with the same
  figures, and ``--plot`` the spectral radius over the region.
- ``--inertia M`` (or the 1-DOF arm): also the paper-000 pure-inertia loop of joint 0, the
  critical ratio M̄/M and ``--sweep``.

This module parses the arguments and prints the figures;
:mod:`tdc_control.commands.analyze_figures` computes them.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable
from typing import Any

from tdc_control.analysis.choices import INERTIA_LAWS, INERTIA_SWEEPS, LOOP_SWEEPS
from tdc_control.commands.common import add_config_arguments, add_region_arguments, print_json
from tdc_control.commands.summaries import SUMMARIES
from tdc_control.params import ConfigError, check_choice

ANALYZED_LAWS = ('filtered_tdc',) + INERTIA_LAWS


def register(subparsers: Any) -> None:
    parser = subparsers.add_parser(
        'analyze', help=SUMMARIES['analyze'])
    add_config_arguments(parser, 'config/filtered_tdc.yaml', 'config/azimuth_stage.yaml')
    parser.add_argument('--law', choices=ANALYZED_LAWS,
                        help="analyse this law instead of the controller config's `law`")
    parser.add_argument('--inertia', type=float, metavar='M',
                        help="true inertia M (kg·m²) for tdc/tdcim/ipid (default: the plant's)")
    parser.add_argument('--sweep', metavar='NAME=START:STOP:N',
                        help='evaluate N values from START to STOP (linear), e.g. '
                        'b_hat=5.236:26.18:5; names: ' + ', '.join(LOOP_SWEEPS) + ' (001), '
                        + ', '.join(INERTIA_SWEEPS) + ' (000)')
    parser.add_argument('--deg', action='store_true',
                        help="b̂ and b in deg/(V·s²) (the paper's unit) for --sweep and output")
    parser.add_argument('--plot', metavar='FILE.png',
                        help='filtered_tdc on the azimuth stage: Nyquist plot of G(z) with and '
                        'without the filter; otherwise the spectral radius over the region')
    add_region_arguments(
        parser, "poses to analyse: POSE±RANGE (YAML lists, rad, e.g. '[0,0.5]±[0.3]'), "
        "'reference' (the configured reference along --duration), or a bag directory (its "
        'joint_states); default: the reference at t = 0', 32,
        "τ(k−1) of the estimate: the plant's reported (period-mean) effort or the commanded "
        'one (default: use_measured_effort of the controller config, true)')
    parser.add_argument('--json', action='store_true', help='print one JSON object')
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from tdc_control.analysis.plots import plot_region
    from tdc_control.commands.analyze_figures import analyze_000, analyze_001, analyze_loop
    from tdc_control.latency.model import check_latency
    from tdc_control.laws import LAWS
    from tdc_control.sim.configs import load_configs
    controller, plant = load_configs(args.controller, args.plant, args.overrides)
    law_name = args.law or controller.get('law', 'tdcim')
    check_choice('law', law_name, tuple(LAWS))
    if law_name not in ANALYZED_LAWS:
        raise ConfigError(f'law: {law_name!r}: tdc analyze handles {", ".join(ANALYZED_LAWS)}')
    if law_name == 'filtered_tdc' and plant.get('model') == 'azimuth_stage':
        summary = analyze_001(args, controller, plant)
        summary['loop'] = analyze_loop(args, law_name, controller, plant).summary()
        printers: list[Callable[[dict[str, Any]], None]] = [print_001]
    elif args.inertia is not None:
        summary = analyze_000(args, law_name, controller, plant)
        printers = [print_000]
    else:
        result = analyze_loop(args, law_name, controller, plant)
        summary = result.summary()
        printers = [print_loop]
        if plant.get('model', 'arm_1dof') == 'arm_1dof' or args.sweep:
            pure = analyze_000(args, law_name, controller, plant)
            summary = {**pure, **summary}     # (JSON: the loop's verdict, latency and all)
            # printed with its own verdict, which has no latency (the paper's bound)
            printers.insert(0, lambda _: print_000(
                pure, check_latency(args.latency, controller.get('sample_period', 0.001))))
        if args.plot:
            plot_region(result, args.plot)
            summary['plot'] = args.plot
    if args.json:
        print_json(summary)
    else:
        for printer in printers:
            printer(summary)
    return 0


def print_001(summary: dict[str, Any]) -> None:
    unit = summary['b_hat_unit']
    plant = summary['plant']
    print(f'filtered_tdc on azimuth_stage: b = {plant["b"]:.6g} {unit}, ω_n = '
          f'{plant["omega_n"]:.4g} rad/s, ζ_n = {plant["zeta_n"]:.4g}, added mass '
          f'{plant["added_mass"]:g} kg')
    print(f'  b̂ = {summary["b_hat"]:.6g} {unit}, ω_r = {summary["omega_r"]:g}, ζ_r = '
          f'{summary["zeta_r"]:g}, ω_c = {summary["omega_c"]:g} rad/s (a_f1 = '
          f'{summary["a_f1"]:.4g}, {summary["filter_placement"]}), K_p = {summary["k_p"]:.4g}, '
          f'K_d = {summary["k_d"]:.4g}, L = {summary["sample_period"] * 1e3:g} ms')
    print(f'  gain margin {summary["gain_margin_db"]:.3f} dB, phase margin '
          f'{summary["phase_margin_deg"]:.2f}°, {"stable" if summary["stable"] else "UNSTABLE"}')
    print(f'  critical b̂ (smallest stable): {summary["critical_b_hat"]:.6g} {unit} '
          f'(without filter: {summary["critical_b_hat_unfiltered"]:.6g})')
    print('  closed-loop poles: ' + ', '.join(f'{complex(*p):.5f}' for p in summary['poles']
                                               if abs(complex(*p)) > 1e-12))
    if 'sweep' in summary:
        name = summary['sweep_name']
        print(f'  {"":12} {"with filter":-^38}  {"without filter":-^26}')
        print(f'  {name:>12} {"GM [dB]":>9} {"PM [deg]":>9} {"max|pole|":>10} {"stable":>7}'
              f'  {"GM [dB]":>9} {"PM [deg]":>9} {"stable":>6}')
        for entry in summary['sweep']:
            radius = max(abs(complex(*p)) for p in entry['poles'])
            plain = entry['unfiltered']
            print(f'  {entry[name]:12.6g} {entry["gain_margin_db"]:9.3f} '
                  f'{entry["phase_margin_deg"]:9.2f} {radius:10.6f} {str(entry["stable"]):>7}'
                  f'  {plain["gain_margin_db"]:9.3f} {plain["phase_margin_deg"]:9.2f} '
                  f'{str(plain["stable"]):>6}')
    if 'plot' in summary:
        print(f'  Nyquist plot: {summary["plot"]}')


def print_000(summary: dict[str, Any], latency_s: float = 0.0) -> None:
    """The pure-inertia figures (paper 000); ``latency_s`` > 0: the analysis that follows
    has a latency, which these leave out: say so."""
    print(f'{summary["law"]} on a pure inertia M = {summary["inertia"]:g} kg·m²: M̄ = '
          f'{summary["m_bar"]:g}, K_D = {summary["k_d"]:g}, K_P = {summary["k_p"]:g}, '
          f'L = {summary["sample_period"] * 1e3:g} ms'
          + (', without the transport latency (see below for the loop with it)'
             if latency_s > 0 else ''))
    print(f'  M̄/M = {summary["inertia_ratio"]:.4g}: '
          f'{"stable" if summary["stable"] else "UNSTABLE"}; critical M̄/M = '
          f'{summary["critical_inertia_ratio"]:.6g} (M̄ < {summary["critical_m_bar"]:.6g})')
    print('  closed-loop poles: ' + ', '.join(f'{complex(*p):.5f}' for p in summary['poles']))
    if 'sweep' in summary:
        name = summary['sweep_name']
        print(f'  {name:>10} {"M̄/M":>8} {"crit M̄/M":>10} {"max|pole|":>10}  stable')
        for entry in summary['sweep']:
            radius = max(abs(complex(*p)) for p in entry['poles'])
            print(f'  {entry[name]:10.6g} {entry["inertia_ratio"]:8.4g} '
                  f'{entry["critical_inertia_ratio"]:10.6g} {radius:10.6f}  {entry["stable"]}')


def _window_text(window: dict[str, Any]) -> str:
    lower, upper = window['lower'], window['upper']
    if lower is None:
        return 'no stable M̄ (others held)'
    return f'{lower:.4g} < M̄ < {upper:.4g}'


def print_pose(figures: dict[str, Any], indent: str = '  ') -> None:
    edge = figures['unstable_edge']
    state = 'stable' if figures['stable'] else (
        f'UNSTABLE (M̄ beyond the {edge} edge)' if edge in ('upper', 'lower')
        else 'UNSTABLE (no common scaling of M̄ is stable)')
    print(f'{indent}pose {[round(v, 4) for v in figures["pose"]]}'
          + ('' if figures['payload'] is None else f', payload {figures["payload"]:g}')
          + f': spectral radius {figures["spectral_radius"]:.6f}, {state}')
    mode = figures['dominant_mode']
    moving = ', '.join(f'{name} {value:.2f}' for name, value in mode['joint_motion'].items()
                       if value >= 0.1)
    print(f'{indent}  dominant mode (largest |pole|): {mode["frequency_hz"]:.4g} Hz, '
          f'moves {moving}')
    low, high = figures['scale_window']
    if low is not None:
        print(f'{indent}  all M̄ × c stable for {low:.4g} < c < {high:.4g}')
    latency = figures['critical_latency_s']
    print(f'{indent}  critical latency at these gains: '
          + ('unstable without latency' if latency == 0 else f'{latency * 1e3:.4g} ms'
             if math.isfinite(latency) else '> 20 periods'))
    analysed = [w['m_bar'] for w in figures['windows']]
    if not figures['stable'] and figures['windows_others_held_at'] != analysed:
        held = ', '.join(f'{v:.4g}' for v in figures['windows_others_held_at'])
        print(f'{indent}  per-joint windows with the others held at M̄ = [{held}] (stable):')
    for window in figures['windows']:
        print(f'{indent}  {window["joint"]}: M̄ = {window["m_bar"]:.4g}, '
              f'{_window_text(window)} ({window["side"]}); {window["why"]}')


def print_loop(summary: dict[str, Any]) -> None:
    from tdc_control.analysis.tde_model import describe_estimate
    effort = describe_estimate(summary['tde_effort'], summary['loop_delay_s'])
    joints = len(summary['joints'])
    print(f'{summary["law"]}, {joints} joint{"s" if joints > 1 else ""}, L = '
          f'{summary["sample_period"] * 1e3:g} ms, latency {summary["latency_s"] * 1e3:g} ms, '
          f'τ(k−1) = {effort}; linearised loop (full M(q), damping, gravity '
          'stiffness):')
    print_pose(summary)
    region = summary['region']
    if region['poses'] > 1 or len(region['payloads']) > 1:
        where = 'stable everywhere' if region['stable_everywhere'] else 'UNSTABLE somewhere'
        print(f'  region: {region["poses"]} poses × {len(region["payloads"])} payloads, '
              f'max spectral radius {region["max_spectral_radius"]:.6f}, {where}; worst:')
        print_pose(region['worst'], '    ')
    if 'plot' in summary:
        print(f'  spectral radius plot: {summary["plot"]}')
