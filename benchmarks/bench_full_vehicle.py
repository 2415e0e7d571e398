# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Benchmark: the composed (one-process) full-vehicle graph, realtime at 1 kHz and lockstep.

Cases (each prints a row; all go to the JSON file ``--out``), every node in one process on
one EventsExecutor (:func:`mr_suspension_control.graph.full_vehicle.run_full_vehicle_in_process`),
the nodes talking over the intra-process bus (``mr_common.intra_process``), no recorder
unless named, the class C two-track road:

* ``realtime_passive_1khz``: the full-vehicle plant at 1 kHz and one controller node per
  corner (law passive) - the issue's ``realtime_full_vehicle_composed_1khz``;
* ``realtime_modal_1khz``: the modal law (one modal controller, four inverse nodes);
* ``lockstep_passive`` - the issue's ``lockstep_full_vehicle_composed_steps_per_s`` - and
  ``lockstep_modal``: steps per second of wall time;
* ``realtime_passive_1khz_loaded`` and ``..._loaded_rt``: the first case with both cores kept
  busy by two CPU-bound processes at normal priority (``bench_graph.CpuLoad``), realtime
  options off, then on (``bench_graph.RT_OPTIONS``: SCHED_FIFO 50 applied before
  ``rclpy.init``, mlockall, ``/dev/cpu_dma_latency`` 0); ``realtime_modal_1khz_loaded_rt``
  the modal law so; ``lockstep_passive_rt``: lockstep with the options on (no burners);
* ``..._dds``: the same case with the bus off (every message through the middleware, as
  before the bus), so what the bus contributes shows;
* ``realtime_modal_1khz_recorded``: the modal law with the recorder in the process,
  recording every topic (``run_graph --vehicle full`` records everything).

Figures per case: ``achieved_rate_hz`` (steps per wall second), ``stale_fraction`` (the
worst corner's), ``fallback`` (fail-safe steps, all corners), ``rtt_p99_ms`` (the worst
corner's), ``cpu_cores`` (CPU seconds of this process per wall second while the loop ran;
realtime only). Goals of the issue (not test thresholds): realtime 1 kHz stale <= 1 %,
lockstep >= 3000 steps/s. The machine is shared: the load average at the start and end
goes with the figures.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import platform
import sys
import tempfile
import threading
import time

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))  # bench_graph's CPU load and realtime options
CASES = {'realtime_passive_1khz': ('passive', 'realtime'),
         'realtime_modal_1khz': ('modal_skyhook', 'realtime'),
         'realtime_modal_1khz_dds': ('modal_skyhook', 'realtime'),
         'realtime_modal_1khz_recorded': ('modal_skyhook', 'realtime'),
         'lockstep_passive': ('passive', 'lockstep'),
         'lockstep_passive_dds': ('passive', 'lockstep'),
         'lockstep_modal': ('modal_skyhook', 'lockstep'),
         'lockstep_modal_dds': ('modal_skyhook', 'lockstep'),
         # both cores kept busy by two CPU-bound processes at normal priority; the realtime
         # options (SCHED_FIFO from before rclpy.init) last: they stay with this process
         'realtime_passive_1khz_loaded': ('passive', 'realtime'),
         'realtime_passive_1khz_loaded_rt': ('passive', 'realtime'),
         'realtime_modal_1khz_loaded_rt': ('modal_skyhook', 'realtime'),
         'lockstep_passive_rt': ('passive', 'lockstep')}


def _load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def run_case(law: str, mode: str, seconds: float, realtime: dict | None = None,
             intra_process: bool = True, record: str | None = None) -> dict:
    """One composed run; the plant's figures and this process's CPU while the loop ran."""
    from mr_damper_plant.full_vehicle import CORNERS
    from mr_suspension_control.graph.full_vehicle import (FullVehicleConfig,
                                                          run_full_vehicle_in_process)
    nodes: list = []
    cores: list[float] = []
    stop = threading.Event()

    def sample_cpu() -> None:  # the middle of the run: start-up and the end left out
        while not stop.is_set():
            plant = next((n for n in nodes if type(n).__name__ == 'FullVehicleNode'), None)
            if plant is not None and plant.stats[0].steps > 0:
                break
            time.sleep(0.01)
        if stop.wait(0.5):
            return
        t0, c0 = time.monotonic(), time.process_time()
        if stop.wait(max(0.2, seconds - 1.0)):
            return
        cores.append((time.process_time() - c0) / (time.monotonic() - t0))

    sampler = threading.Thread(target=sample_cpu, daemon=True)
    if mode == 'realtime':
        sampler.start()
    cfg = FullVehicleConfig(law=law, mode=mode, duration_s=seconds, seed=0,
                            speed_m_per_s=20.0, command_timeout_ms=20.0, settle_s=0.2,
                            realtime=dict(realtime or {}), intra_process=intra_process,
                            record=record)
    report = run_full_vehicle_in_process(cfg, timeout_s=600, nodes_out=nodes)
    stop.set()
    if mode == 'realtime':
        sampler.join(2)
    return {'law': law, 'mode': mode, 'achieved_rate_hz': report['achieved_rate_hz'],
            'steps': report['steps'], 'stale_fraction': report['stale_fraction_max_corner'],
            'fallback': report['fallback'],
            'rtt_p50_ms': max(report[f'{c}.rtt_p50_ms'] for c in CORNERS),
            'rtt_p99_ms': max(report[f'{c}.rtt_p99_ms'] for c in CORNERS),
            'cpu_cores': cores[0] if cores else None, 'wall_s': report['wall_s'],
            'intra_process': intra_process,
            'recorder': None if record is None else {
                k: report['recorder'][k] for k in ('received', 'written', 'missing')}}


def main(argv: list[str] | None = None) -> dict:
    """Run the cases (``--cases``), print a table, write ``--out``; return the figures."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', default='results/bench_full_vehicle.json')
    parser.add_argument('--realtime-s', type=float, default=5.0)
    parser.add_argument('--lockstep-s', type=float, default=5.0)
    parser.add_argument('--domain-id', type=int, default=None)
    parser.add_argument('--cases', default=','.join(CASES),
                        help=f'comma-separated, of {",".join(CASES)}')
    args = parser.parse_args(argv)
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    domain = args.domain_id if args.domain_id is not None else int(
        os.environ.get('ROS_DOMAIN_ID', '42'))
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    names = [c.strip() for c in args.cases.split(',') if c.strip()]
    if set(names) - set(CASES):
        parser.error(f'unknown case(s) {sorted(set(names) - set(CASES))}')
    if any(CASES[n][0] == 'modal_skyhook' for n in names):
        from mr_inverse_model.runtime import load_inverse
        load_inverse()  # a clear message if the shipped weights are missing
    figures: dict = {'machine': {'cpus': os.cpu_count(), 'python': platform.python_version(),
                                 'load_start': _load()}, 'cases': {}}
    from bench_graph import CpuLoad, RT_OPTIONS, run_case as run_recorded
    cases = figures['cases']
    for name in names:
        law, mode = CASES[name]
        seconds = args.realtime_s if mode == 'realtime' else args.lockstep_s
        print(f'{name}: {law}, {mode}, {seconds:g} s ...', flush=True)
        if name == 'lockstep_passive_rt':  # no burners: whatever else the machine runs
            run_recorded(cases, name, lambda: run_case(law, mode, seconds, RT_OPTIONS))
            cases[name]['realtime_options'] = RT_OPTIONS
        elif name.endswith('_loaded') or name.endswith('_loaded_rt'):
            options = RT_OPTIONS if name.endswith('_rt') else None
            with CpuLoad(2, seconds + 20.0) as load:
                run_recorded(cases, name, lambda: run_case(law, mode, seconds, options))
            cases[name]['loop_load'] = load.describe()
            cases[name]['realtime_options'] = options or {}
        elif name.endswith('_recorded'):
            with tempfile.TemporaryDirectory() as tmp:
                run_recorded(cases, name, lambda: run_case(
                    law, mode, seconds, record=str(Path(tmp) / 'run' / 'run.mcap')))
        else:
            run_recorded(cases, name, lambda: run_case(
                law, mode, seconds, intra_process=not name.endswith('_dds')))
    figures['machine']['load_end'] = _load()
    print()
    print(f"{'case':30s} {'rate (Hz | steps/s)':>20s} {'stale %':>8s} {'fallback':>9s} "
          f"{'RTT p99':>8s} {'CPU cores':>9s}")
    for name, f in figures['cases'].items():
        if 'achieved_rate_hz' not in f:
            print(f"{name:30s} FAILED: {f.get('failed')}")
            continue
        cores = f['cpu_cores']
        print(f"{name:30s} {f['achieved_rate_hz']:20.0f} {100 * f['stale_fraction']:8.2f} "
              f"{f['fallback']:9d} {f['rtt_p99_ms']:8.3f} "
              f"{'-' if cores is None else f'{cores:.2f}':>9s}")
    print(f"load average: start {figures['machine']['load_start']}, end "
          f"{figures['machine']['load_end']} on {figures['machine']['cpus']} CPUs")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(figures, indent=1, default=float) + '\n')
    print(f'wrote {out}')
    return figures


if __name__ == '__main__':
    main()
    sys.exit(0)
