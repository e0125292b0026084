"""Benchmarks of ``tdc campaign`` and of one MuJoCo run, as ratios measured in one run.

1. **Overhead per run, 1 worker**: a campaign of ``--overhead-runs`` arm_1dof runs in this
   process (spec → runs → ``tdc sim``'s path → summary → parquet row each) against bare
   :func:`tdc_control.sim.simulate` calls of the same runs (configs resolved beforehand);
   target <= 1.05.
2. **2 local workers vs 1**: ``--runs`` arm_1dof runs, in-process (``--workers 1``) and on a
   local pool of 2 (process start included, as a user meets it); target >= 1.7 on 2 cores.
3. **Dask vs local pool**: the same runs on a ``dask scheduler`` with two single-threaded
   ``dask worker`` processes on localhost (started and warmed first, as a running cluster
   is) against the local pool of 2; target >= 0.9 (throughput ratio).
4. **MuJoCo**: one 10 s ``simulate`` of a 7-joint Panda-class MuJoCo arm (arm6.xml with a
   7th joint, meshes skipped; TDCIM) against a bare ``mujoco.mj_step`` loop of the same
   model and timestep with a numpy PD + bias torque (``qfrc_bias``) at the same 1 ms
   period; target <= 1.5.

Each figure is the best of ``--repeats`` runs, the two sides in alternation.

    .venv/bin/python bench/bench_campaign.py [--runs 200] [--repeats 3] [--skip-dask]
"""

from __future__ import annotations

import argparse
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / 'src'))
sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(ROOT / 'test'))      # the process-group stop the tests use too

import mujoco  # noqa: E402
from arm7_model import arm7_configs, write_arm7  # noqa: E402
from support.process_group import stop_group  # noqa: E402
from timing import best_of_each  # noqa: E402

from tdc_control.campaign.engines import DaskCluster, InProcess, LocalPool  # noqa: E402
from tdc_control.campaign.execute import Task, simulate_run  # noqa: E402
from tdc_control.campaign.runner import run_campaign  # noqa: E402
from tdc_control.campaign.runs import expand  # noqa: E402
from tdc_control.campaign.spec import CampaignSpec, load_spec  # noqa: E402
from tdc_control.sim.simulate import simulate  # noqa: E402

MJ_DURATION_S = 10.0


def best_wall_and_cpu(fns: list[Callable[[], object]], repeats: int
                      ) -> list[tuple[float, float]]:
    """Per callable, the shortest wall time and the shortest CPU time of this process over
    ``repeats`` rounds in alternation: on a host shared with other work the CPU time is the
    steadier figure of in-process work (it leaves out the time others ran)."""
    best = [(float('inf'), float('inf'))] * len(fns)
    for _ in range(repeats):
        for index, fn in enumerate(fns):
            wall, cpu = time.perf_counter(), time.process_time()
            fn()
            wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
            best[index] = (min(best[index][0], wall), min(best[index][1], cpu))
    return best


def arm_1dof_spec(directory: Path, runs: int, duration_s: float) -> CampaignSpec:
    """``runs`` arm_1dof runs: 4 M̄ × 2 latencies × runs/8 samples of mass and friction."""
    spec = {
        'controller': str(ROOT / 'config' / 'tdcim.yaml'),
        'plant': str(ROOT / 'config' / 'arm_1dof.yaml'),
        'duration': duration_s,
        'grid': {'m_bar': [[0.1], [0.3], [0.5], [0.6]], 'latency': [0.0, 0.0003]},
        'random': {'samples': max(1, runs // 8), 'seed': 1,
                   'mass': {'uniform': [0.8, 1.5]},
                   'coulomb_friction': {'uniform': [2.0, 8.0]}},
    }
    path = directory / f'spec_{runs}_{duration_s:g}.yaml'
    path.write_text(yaml.safe_dump(spec), encoding='utf-8')
    return load_spec(path)


def campaign_once(spec: CampaignSpec, engine: Any, scratch: Path) -> Callable[[], None]:
    def run() -> None:
        out = scratch / f'out-{time.monotonic_ns()}'
        outcome = run_campaign(spec, out, engine, quiet=True)
        assert outcome.done == spec.run_count and outcome.failed == 0, outcome
        shutil.rmtree(out)
    return run


def bare_simulations(spec: CampaignSpec) -> Callable[[], None]:
    """``simulate`` of each of the spec's runs, configs and latency models resolved first."""
    from tdc_control.campaign.execute import _local_file
    from tdc_control.latency.model import LatencyModel
    from tdc_control.sim.configs import load_configs
    resolved = []
    for run in expand(spec):
        controller, plant = load_configs(_local_file(spec.controller_text, 'c.yaml'),
                                         _local_file(spec.plant_text, 'p.yaml'), run.overrides)
        text = run.latency(spec)
        resolved.append((controller, plant, text, run.latency_seed(spec)))

    def run() -> None:
        for controller, plant, text, seed in resolved:
            latency = None if text is None else LatencyModel.parse(text, seed)
            simulate(controller, plant, spec.duration_s, (), latency)
    return run


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(('127.0.0.1', 0))
        return int(probe.getsockname()[1])


def start_dask(scratch: Path) -> tuple[str, list[subprocess.Popen[bytes]]]:
    from distributed import Client
    dask = str(Path(sys.executable).parent / 'dask')
    port = free_port()
    address = f'tcp://127.0.0.1:{port}'
    env = {**os.environ, 'PYTHONPATH': str(ROOT / 'src')}
    quiet = {'stdout': subprocess.DEVNULL, 'stderr': subprocess.DEVNULL,
             'start_new_session': True, 'env': env}
    processes = [subprocess.Popen([dask, 'scheduler', '--host', '127.0.0.1', '--port',
                                   str(port), '--no-dashboard'], **quiet)]  # type: ignore
    for _ in range(2):
        processes.append(subprocess.Popen(
            [dask, 'worker', address, '--nthreads', '1', '--no-nanny', '--no-dashboard',
             '--host', '127.0.0.1', '--local-directory', str(scratch / 'dask')],
            **quiet))  # type: ignore
    with Client(address, timeout=120, set_as_default=False) as client:
        client.wait_for_workers(2, timeout=120)
    return address, processes


def stop(processes: list[subprocess.Popen[bytes]]) -> None:
    for process in reversed(processes):
        stop_group(process)


def mujoco_pair(scratch: Path) -> tuple[Callable[[], None], Callable[[], None]]:
    """(``simulate`` of the 7-joint arm for 10 s, the bare mj_step loop of the same arm)."""
    model_path = write_arm7(scratch)
    controller, plant = arm7_configs(model_path)

    def tdc_sim() -> None:
        simulate(controller, plant, MJ_DURATION_S)

    model = mujoco.MjModel.from_xml_path(str(model_path))
    data = mujoco.MjData(model)
    substeps = round(0.001 / model.opt.timestep)
    ticks = round(MJ_DURATION_S / 0.001)
    start = np.array(plant['initial_position'])
    amplitude = np.array(controller['reference.amplitude'])
    frequency = np.array(controller['reference.frequency'])
    times = np.arange(ticks) * 0.001
    reference = start + amplitude * np.sin(2 * np.pi * frequency * times[:, None])
    k_p = np.array(controller['k_p']) * 4.0      # N·m/rad on the arm's inertia
    k_d = np.array(controller['k_d']) * 0.5

    def bare() -> None:
        mujoco.mj_resetData(model, data)
        data.qpos[:] = start
        mujoco.mj_forward(model, data)
        for k in range(ticks):
            data.qfrc_applied[:] = (k_p * (reference[k] - data.qpos) - k_d * data.qvel
                                    + data.qfrc_bias)
            mujoco.mj_step(model, data, nstep=substeps)
    return tdc_sim, bare


def overhead_figure(args: argparse.Namespace, small: CampaignSpec, scratch: Path) -> None:
    (campaign_s, campaign_cpu), (bare_s, bare_cpu) = best_wall_and_cpu(
        [campaign_once(small, InProcess(), scratch), bare_simulations(small)], args.repeats)
    print(f'1. overhead, {small.run_count} runs of {args.duration:g} s, 1 worker: campaign '
          f'{campaign_s:.3f} s, bare simulate {bare_s:.3f} s -> {campaign_s / bare_s:.3f}x '
          f'wall (target <= 1.05); CPU {campaign_cpu:.3f} s vs {bare_cpu:.3f} s -> '
          f'{campaign_cpu / bare_cpu:.3f}x, '
          f'{(campaign_cpu - bare_cpu) / small.run_count * 1e3:+.1f} ms per run')


def pool_figure(args: argparse.Namespace, big: CampaignSpec, scratch: Path) -> None:
    one_s, two_s = best_of_each([campaign_once(big, InProcess(), scratch),
                                 campaign_once(big, LocalPool(2), scratch)], args.repeats)
    print(f'2. {big.run_count} runs: 1 worker {one_s:.2f} s, local pool of 2 {two_s:.2f} s '
          f'-> speed-up {one_s / two_s:.2f}x (target >= 1.7)')


def dask_figure(args: argparse.Namespace, small: CampaignSpec, big: CampaignSpec,
                scratch: Path) -> None:
    address, processes = start_dask(scratch)
    try:
        dask = DaskCluster(address)
        campaign_once(small, dask, scratch)()        # the workers import and warm up
        dask_s, pool_s = best_of_each([campaign_once(big, dask, scratch),
                                       campaign_once(big, LocalPool(2), scratch)],
                                      args.repeats)
    finally:
        stop(processes)
    print(f'3. {big.run_count} runs: Dask scheduler + 2 workers {dask_s:.2f} s, local pool '
          f'of 2 {pool_s:.2f} s -> throughput {pool_s / dask_s:.2f}x (target >= 0.9)')


def mujoco_figure(args: argparse.Namespace, scratch: Path) -> None:
    tdc_sim, bare = mujoco_pair(scratch)
    tdc_sim()
    bare()
    (sim_s, sim_cpu), (bare_s, bare_cpu) = best_wall_and_cpu([tdc_sim, bare], args.repeats)
    print(f'4. MuJoCo 7-joint arm, {MJ_DURATION_S:g} s: simulate {sim_s:.3f} s, bare mj_step '
          f'+ numpy PD {bare_s:.3f} s -> {sim_s / bare_s:.2f}x wall (target <= 1.5); CPU '
          f'{sim_cpu:.3f} s vs {bare_cpu:.3f} s -> {sim_cpu / bare_cpu:.2f}x')


FIGURES = ('overhead', 'pool', 'dask', 'mujoco')


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split('\n\n')[0])
    parser.add_argument('--runs', type=int, default=200)
    parser.add_argument('--duration', type=float, default=2.0, help='s per arm_1dof run')
    parser.add_argument('--overhead-runs', type=int, default=40)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--only', choices=FIGURES, action='append',
                        help='run only this figure (repeatable)')
    parser.add_argument('--skip-dask', action='store_true')
    args = parser.parse_args()
    wanted = set(args.only or FIGURES) - ({'dask'} if args.skip_dask else set())
    scratch = Path(tempfile.mkdtemp(prefix='bench_campaign_'))
    try:
        print(f'host: {os.cpu_count()} cores, load {os.getloadavg()[0]:.2f} at start')
        small = arm_1dof_spec(scratch, args.overhead_runs, args.duration)
        big = arm_1dof_spec(scratch, args.runs, args.duration)
        simulate_run(Task(small, expand(small)[0]))         # compile / warm up
        if 'overhead' in wanted:
            overhead_figure(args, small, scratch)
        if 'pool' in wanted:
            pool_figure(args, big, scratch)
        if 'dask' in wanted:
            dask_figure(args, small, big, scratch)
        if 'mujoco' in wanted:
            mujoco_figure(args, scratch)
        print(f'host load {os.getloadavg()[0]:.2f} at the end')
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
