"""What ``tdc analyze`` computes, from its parsed arguments (:mod:`tdc_control.commands.analyze`
parses them and prints the figures): paper 001's filtered-TDC loop on the azimuth stage
(margins, critical b̂, poles, ``--sweep``, Nyquist plot), paper 000's loop on a pure inertia
(critical M̄/M, ``--sweep``) and the linearised n-joint loop over a region and payloads.
"""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

import numpy as np

from tdc_control.analysis.choices import INERTIA_SWEEPS, LOOP_SWEEPS
from tdc_control.analysis.closed_loop import loop_spec_from_params
from tdc_control.analysis.pose import RegionAnalysis, analyze_region
from tdc_control.analysis.region import parse_payload, region_poses
from tdc_control.analysis.stability import (
    FilteredTdcLoop,
    analyze_filtered_tdc,
    analyze_inertia_loop,
    critical_b_hat,
    filtered_tdc_open_loop,
    plot_nyquist,
)
from tdc_control.analysis.tde_model import with_effort_argument
from tdc_control.latency.model import check_latency
from tdc_control.laws import LAWS, build_law
from tdc_control.laws.filtered_tdc import FilteredTdc
from tdc_control.laws.gains import TdcGains, tdcim_gains_from_ipid
from tdc_control.params import ConfigError, Params, apply_defaults, check_choice, positive_float
from tdc_control.progress import track
from tdc_plant_sim import build_plant
from tdc_plant_sim.arm_1dof import Arm1Dof
from tdc_plant_sim.azimuth_stage import AzimuthStage

DEG = math.pi / 180.0


def parse_sweep(text: str, names: tuple[str, ...]) -> tuple[str, np.ndarray]:
    """``NAME=START:STOP:N`` → (name, N values)."""
    name, sep, spec = text.partition('=')
    parts = spec.split(':')
    if not sep or len(parts) != 3:
        raise ConfigError(f'--sweep {text!r}: expected NAME=START:STOP:N, e.g. b_hat=5:26:5')
    check_choice('--sweep name', name.strip(), names)
    try:
        start, stop, count = float(parts[0]), float(parts[1]), int(parts[2])
    except ValueError:
        raise ConfigError(f'--sweep {text!r}: START and STOP must be numbers, N an integer'
                          ) from None
    if count < 1 or not (math.isfinite(start) and math.isfinite(stop)):
        raise ConfigError(f'--sweep {text!r}: N must be >= 1 and START, STOP finite')
    return name.strip(), np.linspace(start, stop, count)


def _poles(poles: np.ndarray) -> list[list[float]]:
    return [[float(p.real), float(p.imag)] for p in poles]


# ------------------------------------------------------------------ paper 001
def filtered_tdc_loop(law: FilteredTdc, plant: AzimuthStage, joint: int = 0) -> FilteredTdcLoop:
    """The loop of 001-eq. (14) for ``law``'s joint on ``plant`` (its present added mass)."""
    p = plant.params
    return FilteredTdcLoop(p.b, p.omega_n, p.zeta_n, float(law.b_hat[joint]),
                           float(law.omega_r[joint]), float(law.zeta_r[joint]),
                           float(law.omega_c[joint]), float(law.k_p[joint]),
                           float(law.k_d[joint]), law.sample_period, law.filter_placement)


def _loop_entry(loop: FilteredTdcLoop, unit: float) -> dict[str, Any]:
    result = analyze_filtered_tdc(loop)
    return {'b_hat': loop.b_hat / unit, 'omega_c': loop.omega_c,
            'gain_margin_db': result.gain_margin_db,
            'phase_margin_deg': result.phase_margin_deg,
            'phase_crossover_rad_s': result.phase_crossover_rad_s,
            'gain_crossover_rad_s': result.gain_crossover_rad_s,
            'stable': result.stable, 'poles': _poles(result.poles)}


def analyze_001(args: argparse.Namespace, controller: Params, plant_params: Params
                ) -> dict[str, Any]:
    plant = build_plant(plant_params)
    if not isinstance(plant, AzimuthStage):
        raise ConfigError(f'model: {plant_params.get("model")!r}: filtered_tdc is analysed on '
                          'the azimuth_stage plant (b, ω_n, ζ_n)')
    law = build_law({**controller, 'law': 'filtered_tdc'}, plant.n_joints)
    assert isinstance(law, FilteredTdc)
    loop = filtered_tdc_loop(law, plant)
    unit = DEG if args.deg else 1.0
    summary: dict[str, Any] = {
        'law': 'filtered_tdc', 'b_hat_unit': 'deg/(V*s^2)' if args.deg else 'rad/(V*s^2)',
        'plant': {'b': loop.b / unit, 'omega_n': loop.omega_n, 'zeta_n': loop.zeta_n,
                  'added_mass': plant.params.added_mass},
        'omega_r': loop.omega_r, 'zeta_r': loop.zeta_r, 'k_p': loop.k_p, 'k_d': loop.k_d,
        'sample_period': loop.sample_period, 'filter_placement': loop.filter_placement,
        'a_f1': loop.filter_coefficients[1]}
    summary.update(_loop_entry(loop, unit))
    summary['critical_b_hat'] = critical_b_hat(loop) / unit
    unfiltered = loop.with_(omega_c=math.inf)
    summary['critical_b_hat_unfiltered'] = critical_b_hat(unfiltered) / unit
    values: list[float] = []
    if args.sweep:
        name, grid = parse_sweep(args.sweep, LOOP_SWEEPS)
        scale = unit if name in ('b_hat', 'b') else 1.0
        sweep = []
        for value in track(grid, len(grid), f'sweep {name}', quiet=args.json):
            point = loop.with_(**{name: float(value) * scale})
            entry = {name: float(value), **_loop_entry(point, unit)}
            plain = analyze_filtered_tdc(point.with_(omega_c=math.inf))
            entry['unfiltered'] = {'gain_margin_db': plain.gain_margin_db,
                                   'phase_margin_deg': plain.phase_margin_deg,
                                   'stable': plain.stable}
            sweep.append(entry)
        summary['sweep_name'] = name
        summary['sweep'] = sweep
        if name == 'b_hat':
            values = [float(v) * unit for v in grid]
    if args.plot:
        b_hats = values if values else [loop.b_hat]
        curves = []
        for b_hat in b_hats:
            label = f'b̂ = {b_hat / unit:g} {"deg" if args.deg else "rad"}/(V·s²)'
            curves.append((f'{label}, w/o filter',
                           filtered_tdc_open_loop(loop.with_(b_hat=b_hat, omega_c=math.inf))))
            curves.append((f'{label}, w/ filter ({loop.filter_placement})',
                           filtered_tdc_open_loop(loop.with_(b_hat=b_hat))))
        plot_nyquist(curves, args.plot)
        summary['plot'] = args.plot
    return summary


# ------------------------------------------------------------------ paper 000
def _inertia(args: argparse.Namespace, plant_params: Params) -> float:
    if args.inertia is not None:
        return float(args.inertia)
    plant = build_plant(plant_params)
    if isinstance(plant, Arm1Dof):
        return plant.params.inertia_kg_m2
    raise ConfigError(f'model: {plant_params.get("model")!r}: give the true inertia with '
                      '--inertia M (the pure-inertia analysis knows M of arm_1dof only)')


def _tdc_gains(law_name: str, controller: Params) -> tuple[float, float, float, float]:
    """(M̄, K_D, K_P, L) of joint 0; an iPID given as (K, T_D, T_I) is mapped by Table 1."""
    params = apply_defaults(controller, LAWS[law_name].specs())
    period = positive_float('sample_period', params['sample_period'])
    if law_name == 'ipid' and np.size(params['ipid.k']) > 0:
        m_bar, k_d, k_p = tdcim_gains_from_ipid(params['ipid.k'], params['ipid.t_d'],
                                                params['ipid.t_i'], period)
    else:
        gains = TdcGains(1, np.atleast_1d(params['m_bar'])[:1],
                         np.atleast_1d(params['k_d'])[:1], np.atleast_1d(params['k_p'])[:1])
        m_bar, k_d, k_p = gains.m_bar, gains.k_d, gains.k_p
    return float(m_bar[0]), float(k_d[0]), float(k_p[0]), period


def _inertia_entry(law_name: str, m_bar: float, inertia: float, k_d: float, k_p: float,
                   period: float) -> dict[str, Any]:
    result = analyze_inertia_loop(law_name, m_bar, inertia, k_d, k_p, period)
    return {'m_bar': m_bar, 'inertia': inertia, 'k_d': k_d, 'k_p': k_p,
            'inertia_ratio': result.inertia_ratio, 'stable': result.stable,
            'critical_inertia_ratio': result.critical_inertia_ratio,
            'critical_m_bar': result.critical_inertia_ratio * inertia,
            'poles': _poles(result.poles)}


def analyze_000(args: argparse.Namespace, law_name: str, controller: Params,
                plant_params: Params) -> dict[str, Any]:
    m_bar, k_d, k_p, period = _tdc_gains(law_name, controller)
    inertia = _inertia(args, plant_params)
    summary: dict[str, Any] = {'law': law_name, 'sample_period': period}
    summary.update(_inertia_entry(law_name, m_bar, inertia, k_d, k_p, period))
    if args.sweep:
        name, grid = parse_sweep(args.sweep, INERTIA_SWEEPS)
        base = {'m_bar': m_bar, 'inertia': inertia, 'k_d': k_d, 'k_p': k_p}
        sweep = []
        for value in track(grid, len(grid), f'sweep {name}', quiet=args.json):
            point = {**base, name: float(value)}
            sweep.append({name: float(value), **_inertia_entry(
                law_name, point['m_bar'], point['inertia'], point['k_d'], point['k_p'],
                period)})
        summary['sweep_name'] = name
        summary['sweep'] = sweep
    return summary


# ------------------------------------------------------------------ n joints
def analyze_loop(args: argparse.Namespace, law_name: str, controller: Params,
                 plant_params: Params) -> RegionAnalysis:
    """The linearised loop of the configured law over the region and payloads."""
    plant = build_plant(plant_params)
    latency = check_latency(args.latency, controller.get('sample_period', 0.001))
    params = with_effort_argument({**controller, 'law': law_name}, args.effort,
                                  getattr(args, 'loop_delay', None), latency)
    law = build_law(params, plant.n_joints)
    spec = loop_spec_from_params(law, params, latency)
    poses, _ = region_poses(args.region, params, plant.joint_names, args.samples,
                            positive_float('--duration', args.duration))
    warn_start(args.region, params, plant)
    return analyze_region(plant, spec, poses, parse_payload(args.payload))


def warn_start(region: str | None, controller: Params, plant: Any) -> None:
    """The start gap of ``--region reference`` on stderr (``tdc analyze``, ``tdc tune``)."""
    from tdc_control.reference.blend import region_start_warning
    warning = region_start_warning(region, controller, plant)
    if warning:
        print(f'start: {warning}', file=sys.stderr)
