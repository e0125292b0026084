"""The n-joint loop analysis (tdc_control.analysis) against the laws, the plants and the
nonlinear simulation, and ``tdc analyze`` / ``tdc tune`` on coupled arms.

Validation (marked slow): on the coupled 2-link arm, arm6 and two arms of our own
(test/models: cobot7, z-y-z-y-z-y-z with collinear axes at q = 0; pitch4, yaw + three parallel
pitch joints, outstretched at q = 0), the analysis gives the scale window of M̄ = c·diag M(q₀)
(all joints at once, the coupled loop's edges); 15 % inside each edge the nonlinear run
(``tdc_control.sim``, MuJoCo RK4 at 0.1 ms) is clean, 15 % outside it chatters or diverges,
for both edges of TDCIM and the upper edge of TDC, without and with a 0.3 ms latency.
"Inside" is 0.85× the upper edge and 1.15× the lower one. The chatter criterion
(loop_validation.Verdict) is the high-frequency (> 10 Hz) effort RMS from an FFT over the
second and third seconds: growing or violent is chatter, decaying or negligible is clean.
The models have viscous damping but no Coulomb friction, which the linear analysis leaves out.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from support.cli import run_analyze
from support.loop_validation import (
    CONFIG,
    MODELS,
    PERIOD,
    Case,
    arm6_resolved,
    arm_2link_case,
    high_frequency_rms,
    mujoco_case,
    rms_error,
    run,
)

from tdc_control import cli
from tdc_control.analysis.closed_loop import ClosedLoop, LoopSpec
from tdc_control.analysis.law_models import law_model
from tdc_control.analysis.linear_plant import LinearPlant, delayed_zoh, linearise
from tdc_control.analysis.stability import (
    FilteredTdcLoop,
    analyze_filtered_tdc,
    critical_inertia_ratio,
    lowest_stable_ratio,
)
from tdc_control.analysis.tune import tune_loop
from tdc_control.analysis.windows import m_bar_window, scale_window
from tdc_control.latency.model import LatencyModel
from tdc_control.laws import FilteredTdc, build_law
from tdc_control.params_files import load_params_file
from tdc_plant_sim import build_plant

UNIT = LinearPlant(np.eye(1), np.zeros((1, 1)), np.zeros((1, 1)))


def loop_for(plant: LinearPlant, law: str, m_bar: object, k_d: object, k_p: object,
             latency: float = 0.0, measured: bool = True) -> ClosedLoop:
    n = plant.n_joints
    params = {'law': law, 'sample_period': PERIOD, 'm_bar': m_bar, 'k_d': k_d, 'k_p': k_p}
    return ClosedLoop(plant, LoopSpec(law_model(build_law(params, n)), latency, measured))


@pytest.mark.parametrize('law', ['tdc', 'tdcim', 'ipid'])
def test_pure_inertia_windows_are_the_paper_000_bounds(law: str) -> None:
    loop = loop_for(UNIT, law, [0.5], [20.0], [100.0], measured=False)
    window = m_bar_window(loop, 0)
    assert window.upper == pytest.approx(critical_inertia_ratio(law, 20.0, 100.0, PERIOD),
                                         rel=1e-8)
    assert window.lower == pytest.approx(lowest_stable_ratio(law, 20.0, 100.0, PERIOD),
                                         rel=1e-5)
    assert window.contains and window.binding() == 'upper'


def test_filtered_tdc_loop_matches_the_paper_001_transfer_function() -> None:
    """Filtered TDC on the azimuth stage: ρ of the state matrix = the largest closed-loop
    pole of 001-eq. (14), for both filter placements and b̂ on both sides of the edge."""
    stage = build_plant({'model': 'azimuth_stage'})
    plant = linearise(stage, [0.0])
    p = stage.params
    for placement in ('tde_loop', 'command'):
        for b_hat in (300.0 * math.pi / 180, 1500.0 * math.pi / 180):
            law = FilteredTdc(1, PERIOD, b_hat=b_hat, filter_placement=placement)
            loop = ClosedLoop(plant, LoopSpec(law_model(law), 0.0, False))
            reference = analyze_filtered_tdc(FilteredTdcLoop(
                p.b, p.omega_n, p.zeta_n, b_hat, 20.0, 1.0, 500.0, float(law.k_p[0]),
                float(law.k_d[0]), PERIOD, placement))
            assert loop.radius() == pytest.approx(np.abs(reference.poles).max(), rel=1e-6)


@pytest.mark.parametrize('law', ['tdc', 'tdcim', 'ipid'])
@pytest.mark.parametrize('latency,measured', [(0.0, True), (0.0004, True), (0.0004, False),
                                              (0.0017, True)])
def test_state_matrix_is_the_law_on_the_exact_plant(law: str, latency: float,
                                                    measured: bool) -> None:
    """X(k+1) = F·X(k) reproduces, sample for sample, the real law object stepping an exactly
    discretised coupled plant through a delay line (the command applied ``latency`` after
    its sample, the reported effort the period's mean)."""
    mass = np.array([[1.2, 0.4], [0.4, 0.3]])
    plant = LinearPlant(mass, np.diag([0.8, 0.2]), np.array([[-2.0, 0.5], [0.5, 1.0]]))
    m_bar = np.array([0.3, 0.08])
    params = {'law': law, 'sample_period': PERIOD, 'm_bar': m_bar, 'k_d': [20.0, 15.0],
              'k_p': [100.0, 60.0]}
    obj = build_law(params, 2)
    loop = ClosedLoop(plant, LoopSpec(law_model(obj), latency, measured))
    a, b = plant.state_space()
    phi, g0, g1, m, frac = delayed_zoh(a, b, PERIOD, latency)
    whole = delayed_zoh(a, b, PERIOD, 0.0)[1]
    # Both start at rest at 0 and see the same disturbance torque w(k) (random for 20
    # periods, then none) added at the plant over each whole period.
    f = loop.matrix()
    inject = np.zeros((f.shape[0], 2))
    inject[:4] = whole
    disturbance = np.random.default_rng(5).normal(size=(80, 2)) * 5.0
    disturbance[20:] = 0.0
    x = np.zeros(f.shape[0])
    obj.reset(np.zeros(2), np.zeros(2))
    state = np.zeros(4)
    taus = [np.zeros(2)] * (m + 3)           # τ(k−1), τ(k−2), …
    for w in disturbance:
        applied = (frac / PERIOD * taus[m + 1] + (1 - frac / PERIOD) * taus[m]) if (
            measured and (m or frac)) else taus[0]
        tau = obj.step(np.zeros(2), state[:2], None, None, applied)
        newest = [tau] + taus
        state = phi @ state + g0 @ newest[m] + g1 @ newest[m + 1] + whole @ w
        taus = newest[:-1]
        x = f @ x + inject @ w
        np.testing.assert_allclose(x[:4], state, rtol=1e-8,
                                   atol=1e-10 * max(1.0, np.abs(state).max()))
    assert np.abs(state[:2]).max() > 1e-6            # the disturbance did move the arm


def test_sim_latency_reproduces_the_predicted_window() -> None:
    """TDCIM on the pure inertia with 0.3 ms latency and the reported effort: stable at
    0.85× the predicted upper edge, unstable at 1.15×; with the commanded effort the
    analysis finds no stable M̄ at all and the run at M̄ = 0.3 diverges."""
    loop = loop_for(UNIT, 'tdcim', [0.5], [20.0], [100.0], 0.0003, measured=True)
    upper = m_bar_window(loop, 0).upper
    assert upper is not None and 0.5 < upper < 0.625
    commanded = loop_for(UNIT, 'tdcim', [0.5], [20.0], [100.0], 0.0003, measured=False)
    assert not m_bar_window(commanded, 0).exists
    controller = load_params_file(CONFIG / 'tdcim.yaml')
    plant = load_params_file(CONFIG / 'arm_1dof.yaml')
    plant.update({'gravity': 0.0, 'viscous_friction': 0.0, 'coulomb_friction': 0.0})
    peaks = {}
    for name, m_bar, measured in (('inside', 0.85 * upper, True), ('outside', 1.15 * upper,
                                                                   True),
                                  ('commanded', 0.3, False)):
        from tdc_control.sim.simulate import simulate
        result = simulate({**controller, 'm_bar': [m_bar], 'use_measured_effort': measured,
                           'effort_limit': [1e6]}, plant, 3.0,
                          latency=LatencyModel('constant', 0.0003))
        peaks[name] = high_frequency_rms(result.effort, 2.0, 3.0)
    assert peaks['inside'] < 0.05
    assert peaks['outside'] > 100.0 and peaks['commanded'] > 100.0


# ------------------------------------------------------------------ tdc analyze
def test_analyze_arm6_needs_no_inertia_and_names_the_edge(tmp_path, capsys) -> None:
    """arm6 at its configured pose: M(q) from mj_fullM, no --inertia; the config's M̄ is
    below the lower edge of the coupled loop (say so), 2× it is inside."""
    base = ['--controller', str(CONFIG / 'tdcim_arm6.yaml'), '--plant',
            str(CONFIG / 'arm6.yaml')]
    out = run_analyze(base, capsys)
    assert out['stable'] is False and out['unstable_edge'] == 'lower'
    low, high = out['scale_window']
    assert 1.0 < low < 2.0 < high
    assert len(out['windows']) == 6 and all(w['lower'] is not None for w in out['windows'])
    doubled = [2 * v for v in out['m_bar_analysed']]
    plot = tmp_path / 'rho.png'
    out = run_analyze([*base, '--set', f'm_bar={doubled}', '--region',
                       '[0,0.2,0.3,0,-0.8,0]±[0.05]', '--samples', '4', '--payload', '0:5',
                       '--latency', '0.0001', '--plot', str(plot)], capsys)
    assert out['stable'] is True and out['unstable_edge'] is None
    assert 0.0001 < out['critical_latency_s'] < 0.01
    region = out['region']
    assert region['poses'] == 4 and region['payloads'] == [0.0, 2.5, 5.0]
    assert np.array(region['spectral_radius']).shape == (3, 4)
    assert region['worst']['spectral_radius'] == pytest.approx(region['max_spectral_radius'])
    assert plot.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
    for window in out['windows']:
        assert window['side'] == 'inside' and window['binding'] in ('upper', 'lower')
        assert window['why'].startswith(f'{window["binding"]} edge')


def test_analyze_upper_edge_and_latency_on_the_paper_arm(capsys) -> None:
    """The 1-DOF arm of paper 000 with the section-4 gains: M̄ = 0.7 is beyond the upper
    edge; with the reported effort the critical latency at M̄ = 0.5 is below that at 0.3."""
    base = ['--controller', str(CONFIG / 'tdcim.yaml'), '--plant', str(CONFIG / 'arm_1dof.yaml')]
    out = run_analyze([*base, '--set', 'm_bar=[0.7]'], capsys)
    assert out['stable'] is False and out['unstable_edge'] == 'upper'
    latency = {}
    for m_bar in (0.5, 0.3):
        out = run_analyze([*base, '--set', f'm_bar=[{m_bar}]'], capsys)
        latency[m_bar] = out['critical_latency_s']
    assert 0.0003 < latency[0.5] < latency[0.3] < 0.001
    out = run_analyze([*base, '--latency', str(0.5 * (latency[0.5] + latency[0.3]))], capsys)
    assert out['stable'] is False and out['unstable_edge'] == 'upper'
    out = run_analyze([*base, '--set', 'm_bar=[0.3]', '--latency',
                       str(0.5 * (latency[0.5] + latency[0.3]))], capsys)
    assert out['stable'] is True
    out = run_analyze([*base, '--latency', '0.0003', '--effort', 'commanded'], capsys)
    assert out['stable'] is False
    # printed: the pure-inertia bound (no latency) keeps its own verdict, and says it has no
    # latency; the loop with the latency has its own
    assert cli.main(['analyze', *base, '--latency', '0.0008']) == 0
    printed = capsys.readouterr().out.splitlines()
    assert printed[0].endswith('without the transport latency (see below for the loop with it)')
    assert printed[1].startswith('  M̄/M = 0.5: stable; critical M̄/M = 0.62')
    assert any('spectral radius' in line and 'UNSTABLE' in line for line in printed), printed


# ------------------------------------------------------------------ validation
def _cases(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Case]:
    arm6 = arm6_resolved(tmp_path_factory.mktemp('arm6'))
    return {
        'arm_2link': arm_2link_case(),
        'arm6': mujoco_case('arm6', arm6, [f'joint{j}' for j in range(1, 7)],
                            [0.0, 0.2, 0.3, 0.0, -0.8, 0.0], [30.0] * 3 + [40.0] * 3,
                            [225.0] * 3 + [400.0] * 3),
        'cobot7': mujoco_case('cobot7', MODELS / 'cobot7.xml',
                              [f'joint{j}' for j in range(1, 8)], [0.0] * 7, [10.0] * 7,
                              [25.0] * 7),
        'pitch4': mujoco_case('pitch4', MODELS / 'pitch4.xml',
                              ['yaw', 'shoulder', 'elbow', 'wrist'], [0.0] * 4, [20.0] * 4,
                              [100.0] * 4),
    }


@pytest.fixture(scope='module')
def cases(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Case]:
    return _cases(tmp_path_factory)


@pytest.mark.slow
@pytest.mark.parametrize('model', ['arm_2link', 'arm6', 'cobot7', 'pitch4'])
@pytest.mark.parametrize('law,edge', [('tdcim', 'upper'), ('tdcim', 'lower'), ('tdc', 'upper')])
@pytest.mark.parametrize('latency', [0.0, 0.0003])
def test_predicted_edges_hold_in_the_nonlinear_simulation(cases, model: str, law: str,
                                                          edge: str, latency: float,
                                                          tmp_path, monkeypatch) -> None:
    monkeypatch.chdir(tmp_path)              # MuJoCo logs a diverging run to MUJOCO_LOG.TXT
    case = cases[model]
    plant = build_plant(case.plant)
    linear = linearise(plant, case.pose)
    direction = np.diag(linear.mass).copy()
    loop = loop_for(linear, law, direction, case.k_d, case.k_p, latency)
    window = scale_window(loop)
    assert window.exists, f'{model}: no stable scale of diag M for {law}'
    c = window.upper if edge == 'upper' else window.lower
    assert c is not None and 0 < c < math.inf
    inside, outside = (0.85, 1.15) if edge == 'upper' else (1.15, 0.85)
    clean = run(case, law, inside * c * direction, latency)
    bad = run(case, law, outside * c * direction, latency)
    assert clean.clean, (model, law, edge, latency, clean)
    assert bad.chatters, (model, law, edge, latency, bad)


@pytest.mark.slow
def test_per_joint_windows_with_the_others_held(cases) -> None:
    """pitch4, TDCIM: each joint's own edges (the others at their M̄) hold in simulation."""
    case = cases['pitch4']
    linear = linearise(build_plant(case.plant), case.pose)
    m_bar = 0.155 * np.diag(linear.mass)
    loop = loop_for(linear, 'tdcim', m_bar, case.k_d, case.k_p)
    for joint in (1, 3):
        window = m_bar_window(loop, joint)
        assert window.contains
        for edge, value, inside, outside in (('upper', window.upper, 0.85, 1.15),
                                             ('lower', window.lower, 1.15, 0.85)):
            assert value is not None and 0 < value < math.inf
            for factor, expect_clean in ((inside, True), (outside, False)):
                trial = m_bar.copy()
                trial[joint] = factor * value
                verdict = run(case, 'tdcim', trial)
                assert (verdict.clean if expect_clean else verdict.chatters), (
                    joint, edge, factor, verdict)


@pytest.mark.slow
@pytest.mark.parametrize('model,region,payload', [
    ('cobot7', [0.0, 0.3, 0.0, -0.6, 0.0, 0.4, 0.0], (0.0, 4.0)),
    ('pitch4', [0.0, -0.3, 0.6, 0.3], (0.0, 3.0)),
])
def test_tuned_m_bar_is_clean_over_region_and_payload(cases, model: str, region: list[float],
                                                      payload: tuple[float, float]) -> None:
    """`tune_loop` over pose ± 0.3 rad, the payload range and 0.2 ms latency; poses and
    payloads sampled (not the tune's own) run clean with it, with latency, and track at
    least as well as a hand-picked M̄ (a quarter of diag M at the centre, the usual rule).
    On pitch4 no M̄ exists at K_D = 20, K_P = 100: the tune says so, and its K_P remedy
    (K_D at the same damping ratio) is what the rest of the test then uses."""
    case = cases[model]
    plant = build_plant(case.plant)
    centre = np.array(region)
    half = np.full(centre.size, 0.3)
    from tdc_control.analysis.region import box_samples
    poses = box_samples(centre - half, centre + half, 10)
    payloads = [payload[0], payload[1]]
    result = tune_loop(plant, 'tdcim', case.k_d, case.k_p, PERIOD, poses, payloads,
                       latency=0.0002, margin=0.2, remedies=model == 'pitch4',
                       box=(centre, half))
    if model == 'pitch4':
        assert not result.feasible
        import re
        match = re.search(r'K_P × ([0-9.]+) =', ' '.join(result.remedies))
        assert match, result.remedies
        factor = float(match.group(1))
        case = replace(case, k_d=list(np.asarray(case.k_d) * math.sqrt(factor)),
                       k_p=list(np.asarray(case.k_p) * factor))
        result = tune_loop(plant, 'tdcim', case.k_d, case.k_p, PERIOD, poses, payloads,
                           latency=0.0002, margin=0.2, remedies=False)
    assert result.feasible, result.summary()
    tuned = result.m_bar
    rng = np.random.default_rng(7)
    hand = 0.25 * np.diag(linearise(build_plant(case.plant), centre).mass)
    tuned_rms, hand_rms = [], []
    for _ in range(3):
        pose = centre + rng.uniform(-1.0, 1.0, centre.size) * half
        mass = float(rng.uniform(*payload))
        changes = {'mujoco.payload_mass': mass}
        verdict = run(case, 'tdcim', tuned, 0.0002, plant_changes=changes, pose=pose)
        assert verdict.clean, (pose, mass, verdict)
        tuned_rms.append(rms_error(case, 'tdcim', tuned, pose, changes, 0.1))
        hand_rms.append(rms_error(case, 'tdcim', hand, pose, changes, 0.1))
    assert np.mean(tuned_rms) <= np.mean(hand_rms)


def test_models_are_strongly_coupled_at_their_aligned_pose(cases) -> None:
    for model in ('cobot7', 'pitch4'):
        mass = linearise(build_plant(cases[model].plant), cases[model].pose).mass
        d = np.sqrt(np.diag(mass))
        normalised = mass / np.outer(d, d)
        assert np.abs(normalised - np.eye(len(d))).max() > 0.5, model


def test_tune_with_gains_predicts_no_worse_tracking() -> None:
    """--gains: the bandwidth is chosen too; its predicted cost is at most the given gains'."""
    plant = build_plant({**load_params_file(CONFIG / 'arm_2link.yaml')})
    from tdc_control.analysis.region import box_samples
    poses = box_samples([0.0, 0.2], [0.6, 0.8], 6)
    fixed = tune_loop(plant, 'tdcim', [10.0], [25.0], PERIOD, poses, [None], remedies=False)
    chosen = tune_loop(plant, 'tdcim', [10.0], [25.0], PERIOD, poses, [None], gains=True,
                       remedies=False)
    assert fixed.feasible and chosen.feasible
    assert chosen.cost <= fixed.cost
    low, high = chosen.scale_window
    assert low * (1 + chosen.margin) <= 1.0 + 1e-9 and high >= (1 + chosen.margin) - 1e-9
