# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
What ``make bench`` writes: the statistics of ``bench.json``, its goals, its printed table.

Schema of ``bench.json``
------------------------
Every figure is a *statistic*::

    {"median": float, "min": float, "max": float, "runs": [float, ...], "unit": str}

(the median, the extremes and every run's value, over the repeats; a run that could not
measure the figure is left out of ``runs``, and an empty ``runs`` gives nulls).

===============================  ===========================================================
key                              figure
===============================  ===========================================================
``realtime_inproc_1khz``         plant, controller, inverse in one process, one
                                 EventsExecutor, 1 kHz, law fuzzy; an object of statistics:
``realtime_3proc_500hz``         the same as three processes (the console scripts), 500 Hz
``realtime_3proc_1khz``          three processes, 1 kHz
``realtime_3proc_1khz_rt``       three loop processes + the recorder, 1 kHz, quiet, realtime
                                 options on (SCHED_FIFO 50 from process start, mlockall,
                                 /dev/cpu_dma_latency held at 0)
``realtime_3proc_1khz_loaded``   the same layout with both cores kept busy by two CPU-bound
                                 processes at normal priority, options off
``realtime_3proc_1khz_loaded_rt``  the same load, options on
``loop_load``                    the background load: processes, CPU share each got
``live_view_1khz_rt``            the 1 kHz 3-process loop (options on) without a live view,
                                 with the recorder serving a Foxglove client subscribed to
                                 every topic (``with_client``: ``run_graph --live``), and with
                                 a separate live_view node serving it
                                 (``with_client_live_view_node``)
  ``.achieved_rate_hz``          steps per second of wall time (Hz)
  ``.stale_fraction``            steps taken without the answer to the sample before (0..1)
  ``.rtt_p50_ms`` / ``p99`` /    round trip state -> force -> current -> plant (ms)
  ``.rtt_max_ms``
  ``.cpu_cores``                 CPU seconds of the graph's processes per wall second
                                 while the loop ran (1.0 = one core busy)
  ``.fallback``                  fail-safe steps (count)
``lockstep_inproc_steps_per_s``  lockstep, one process, the nodes on the intra-process bus
                                 (``mr_common.intra_process``; steps/s)
``lockstep_3proc_steps_per_s``   lockstep, three processes (steps/s)
``dds_hop_us``                   one bare DDS hop between two processes: half the round
                                 trip of a raw ping-pong with the loop's message, QoS and
                                 executor and no node code (``bench_dds_hop.py``; us)
``lockstep_3proc_three_bare_hops_steps_per_s``  1 / (3 x the median hop): what three
                                 such hops a step allow with no computation (steps/s);
                                 ``extra.dds_hop_rt_us`` and ``extra.lockstep_3proc_three_
                                 bare_rt_hops_steps_per_s``: the same with SCHED_FIFO, a core
                                 per process and cpu_dma_latency 0
``realtime_full_vehicle_composed_1khz``  the full vehicle (7 DOF, four corners) in one
                                 process: plant + a controller node per corner (passive),
                                 1 kHz; ``stale_fraction`` of the worst corner,
                                 ``achieved_rate_hz``, ``fallback`` (all corners),
                                 ``rtt_p99_ms`` (worst corner), ``cpu_cores``
``lockstep_full_vehicle_composed_steps_per_s``  the same graph in lockstep (steps/s)
``gwo_full_tuning_s``            30 wolves x 200 iterations x 3 roads of 10 s at 1 ms (s)
``gwo_speedup_vs_skfuzzy``       scikit-fuzzy compute() per step, extrapolated, / the above
``inverse_single_call_us``       one Elman predict() with 1-element arrays, as the ROS node
                                 calls it, force-band rules on (us)
``inverse_batch300_us_per_sample``  one Elman predict() for 300 plants, per plant (us)
``recommended_law_plus_inverse_us``  the project's law's one-sample call plus the Elman's
                                 predict_one: what the controller and inverse nodes compute
                                 per sample, messaging left out (us; goal <= 20)
``mcap_write_msgs_per_s``        raw CDR Vector3Stamped into McapWriter, zstd (messages/s)
``soak_realtime_1khz``           one run (not repeated) of ``bench_soak.py``: the 3-process
                                 + recorder layout at 1 kHz, options on, for 600 s (120 s with
                                 ``--quick``): ``rss.<node>`` resident memory after warm-up,
                                 at the end, ``growth_MB`` (goal <= 5), ``slope_MB_per_min``;
                                 ``loop`` stale fraction, p99, fallback; ``recorder`` received,
                                 written, missing (goal received = written)
``machine``                      cpu_model, cpu_cores, python, platform, load averages,
                                 ``host_speed`` (:func:`host_speed`: two fixed workloads
                                 timed, so runs on different hosts compare)
``settings``                     repeats, durations, weights used, wall time of the bench
``extra``                        further cases of bench_graph (lockstep with the recorder,
                                 the passive law), same statistics; the full vehicle with
                                 the modal law (modal controller + four inverse nodes):
                                 ``realtime_full_vehicle_composed_1khz_modal``,
                                 ``lockstep_full_vehicle_composed_modal_steps_per_s``; both
                                 cores kept busy by two CPU burners, realtime options off
                                 and on: ``realtime_full_vehicle_composed_1khz_loaded``,
                                 ``..._loaded_rt``, ``..._modal_loaded_rt``; lockstep
                                 with the options on:
                                 ``lockstep_full_vehicle_composed_rt_steps_per_s``; the
                                 intra-process bus off (every message through DDS):
                                 ``lockstep_inproc_dds_steps_per_s``,
                                 ``lockstep_full_vehicle_composed{,_modal}_dds_steps_per_s``,
                                 ``realtime_full_vehicle_composed_1khz_modal_dds``; the modal
                                 law with the recorder in the process:
                                 ``realtime_full_vehicle_composed_1khz_modal_recorded``
``goals``                        the issue's goals, met or not on the medians
===============================  ===========================================================
"""
from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

__all__ = ['stat', 'goals', 'soak_goals', 'table', 'host_speed', 'REALTIME_KEYS', 'UNITS', 'FULL_VEHICLE_KEYS',
           'GRAPH_CASES']

REALTIME_KEYS = ('achieved_rate_hz', 'stale_fraction', 'rtt_p50_ms', 'rtt_p99_ms',
                 'rtt_max_ms', 'cpu_cores', 'fallback', 'startup_fallback')
UNITS = {'achieved_rate_hz': 'Hz', 'stale_fraction': 'fraction', 'rtt_p50_ms': 'ms',
         'rtt_p99_ms': 'ms', 'rtt_max_ms': 'ms', 'cpu_cores': 'cores', 'fallback': 'steps',
         'startup_fallback': 'steps'}
FULL_VEHICLE_KEYS = ('achieved_rate_hz', 'stale_fraction', 'rtt_p99_ms', 'cpu_cores',
                     'fallback')
GRAPH_CASES = {'realtime_inproc_1khz': 'realtime_1proc_1000Hz',
               'realtime_3proc_500hz': 'realtime_3proc_500Hz',
               'realtime_3proc_1khz': 'realtime_3proc_1000Hz',
               'realtime_3proc_1khz_rt': 'realtime_3proc_1khz_rt',
               'realtime_3proc_1khz_loaded': 'realtime_3proc_1khz_loaded',
               'realtime_3proc_1khz_loaded_rt': 'realtime_3proc_1khz_loaded_rt'}


def host_speed(repeats: int = 3) -> dict[str, Any]:
    """
    Time two fixed workloads, so benches on different hosts can be compared (best of repeats).

    ``python_loop_1e7_s``: a pure-Python loop of 10**7 additions (what the nodes' per-sample
    Python costs scale with); ``numpy_matmul_256_x20_s``: 20 products of two 256 x 256
    float64 matrices (what the batch loops scale with; single-threaded BLAS or not, as the
    host has it). Seeded, so every host times the same arithmetic.
    """
    def python_loop() -> None:
        total = 0
        for i in range(10_000_000):
            total += i

    rng = np.random.default_rng(0)
    a, b = rng.standard_normal((256, 256)), rng.standard_normal((256, 256))

    def matmul() -> None:
        for _ in range(20):
            a @ b

    out = {}
    for name, work in (('python_loop_1e7_s', python_loop), ('numpy_matmul_256_x20_s', matmul)):
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            work()
            times.append(time.perf_counter() - t0)
        out[name] = round(min(times), 4)
    return out


def stat(values: list[Any], unit: str) -> dict[str, Any]:
    runs = [float(v) for v in values if v is not None and v == v]
    if not runs:
        return {'median': None, 'min': None, 'max': None, 'runs': [], 'unit': unit}
    return {'median': statistics.median(runs), 'min': min(runs), 'max': max(runs),
            'runs': runs, 'unit': unit}


def _median(figures: dict, *keys: str) -> float | None:
    node: Any = figures
    for key in keys:
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node.get('median') if isinstance(node, dict) else None


def goals(figures: dict) -> dict[str, bool | None]:
    def check(value: float | None, ok) -> bool | None:
        return None if value is None else bool(ok(value))

    return {
        'realtime_inproc_1khz stale <= 1 %': check(
            _median(figures, 'realtime_inproc_1khz', 'stale_fraction'), lambda v: v <= 0.01),
        'realtime_inproc_1khz RTT p99 <= 1 ms': check(
            _median(figures, 'realtime_inproc_1khz', 'rtt_p99_ms'), lambda v: v <= 1.0),
        'realtime_3proc_500hz stale <= 1 %': check(
            _median(figures, 'realtime_3proc_500hz', 'stale_fraction'), lambda v: v <= 0.01),
        'lockstep_inproc >= 20000 steps/s (fuzzy)': check(
            _median(figures, 'lockstep_inproc_steps_per_s'), lambda v: v >= 2e4),
        'lockstep_3proc >= 5000 steps/s': check(
            _median(figures, 'lockstep_3proc_steps_per_s'), lambda v: v >= 5e3),
        'realtime_3proc_1khz_rt stale <= 0.5 %': check(
            _median(figures, 'realtime_3proc_1khz_rt', 'stale_fraction'), lambda v: v <= 0.005),
        'realtime_3proc_1khz_rt RTT p99 <= 0.7 ms': check(
            _median(figures, 'realtime_3proc_1khz_rt', 'rtt_p99_ms'), lambda v: v <= 0.7),
        'realtime_3proc_1khz_loaded_rt stale <= 0.5 %': check(
            _median(figures, 'realtime_3proc_1khz_loaded_rt', 'stale_fraction'),
            lambda v: v <= 0.005),
        'realtime_3proc_1khz_loaded_rt RTT p99 <= 0.7 ms': check(
            _median(figures, 'realtime_3proc_1khz_loaded_rt', 'rtt_p99_ms'), lambda v: v <= 0.7),
        'realtime_3proc_1khz_loaded_rt no fallback after the first command': check(
            _median(figures, 'realtime_3proc_1khz_loaded_rt', 'fallback'),
            lambda v: v - (_median(figures, 'realtime_3proc_1khz_loaded_rt',
                                   'startup_fallback') or 0) == 0),
        'realtime_full_vehicle_composed_1khz stale <= 1 %': check(
            _median(figures, 'realtime_full_vehicle_composed_1khz', 'stale_fraction'),
            lambda v: v <= 0.01),
        'realtime_full_vehicle_composed_1khz_loaded_rt stale <= 1 %': check(
            _median(figures, 'extra', 'realtime_full_vehicle_composed_1khz_loaded_rt',
                    'stale_fraction'), lambda v: v <= 0.01),
        'lockstep_full_vehicle_composed >= 3000 steps/s': check(
            _median(figures, 'lockstep_full_vehicle_composed_steps_per_s'),
            lambda v: v >= 3e3),
        'lockstep_full_vehicle_composed modal >= 3000 steps/s': check(
            _median(figures, 'extra', 'lockstep_full_vehicle_composed_modal_steps_per_s'),
            lambda v: v >= 3e3),
        'realtime_full_vehicle_composed_1khz modal stale <= 1 %': check(
            _median(figures, 'extra', 'realtime_full_vehicle_composed_1khz_modal',
                    'stale_fraction'), lambda v: v <= 0.01),
        'realtime_full_vehicle_composed_1khz modal, recorded, stale <= 1 %': check(
            _median(figures, 'extra', 'realtime_full_vehicle_composed_1khz_modal_recorded',
                    'stale_fraction'), lambda v: v <= 0.01),
        'inverse single call < 20 us': check(
            _median(figures, 'inverse_single_call_us'), lambda v: v < 20.0),
        "recommended law's call + the Elman <= 20 us": check(
            _median(figures, 'recommended_law_plus_inverse_us'), lambda v: v <= 20.0),
        **soak_goals(figures.get('soak_realtime_1khz')),
    }


def soak_goals(soak: dict | None) -> dict[str, bool | None]:
    if not soak:
        return {}
    growth = [r.get('growth_MB') for r in soak.get('rss', {}).values()]
    rec = soak.get('recorder', {})
    return {
        'soak: every node RSS growth <= 5 MB': (None if not growth or None in growth
                                                 else max(growth) <= 5.0),
        'soak: recorder received = written': (None if rec.get('received') is None
                                              else str(rec['received']) == str(rec['written'])),
    }


def _fmt(value: float | None, unit: str) -> str:
    if value is None:
        return '-'
    if unit == 'fraction':
        return f'{100 * value:.2f} %'
    if unit == 'steps':
        return f'{value:.0f}'
    if abs(value) >= 1000:
        return f'{value:,.0f}'
    if abs(value) >= 10:
        return f'{value:.1f}'
    return f'{value:.3f}'


def table(figures: dict) -> str:
    rows: list[tuple[str, dict]] = []
    for key in GRAPH_CASES:
        if key in figures:
            for sub in REALTIME_KEYS:
                rows.append((f'{key}.{sub}', figures[key][sub]))
    if 'realtime_full_vehicle_composed_1khz' in figures:
        for sub in FULL_VEHICLE_KEYS:
            rows.append((f'realtime_full_vehicle_composed_1khz.{sub}',
                         figures['realtime_full_vehicle_composed_1khz'][sub]))
    for key in ('lockstep_inproc_steps_per_s', 'lockstep_3proc_steps_per_s', 'dds_hop_us',
                'lockstep_3proc_three_bare_hops_steps_per_s',
                'lockstep_full_vehicle_composed_steps_per_s',
                'gwo_full_tuning_s', 'gwo_speedup_vs_skfuzzy', 'inverse_single_call_us',
                'inverse_batch300_us_per_sample', 'recommended_law_plus_inverse_us',
                'mcap_write_msgs_per_s'):
        if key in figures:
            rows.append((key, figures[key]))
    for key, value in figures.get('extra', {}).items():
        if isinstance(value, dict) and 'median' in value:
            rows.append((f'extra.{key}', value))
    width = max(len(name) for name, _ in rows) if rows else 10
    lines = [f"{'figure'.ljust(width)}  {'median':>12s}  {'min':>12s}  {'max':>12s}  unit"]
    for name, s in rows:
        unit = s['unit']
        lines.append(f"{name.ljust(width)}  {_fmt(s['median'], unit):>12s}  "
                     f"{_fmt(s['min'], unit):>12s}  {_fmt(s['max'], unit):>12s}  "
                     f"{'%' if unit == 'fraction' else unit}")
    soak = figures.get('soak_realtime_1khz')
    if soak:
        loop = soak['loop']
        lines.append(f"soak_realtime_1khz ({soak['duration_s']:g} s, one run): stale "
                     f"{_fmt(loop.get('stale_fraction'), 'fraction')}, p99 "
                     f"{loop.get('rtt_p99_ms')} ms, fallback {loop.get('fallback')}, recorder "
                     f"received {soak['recorder'].get('received')} written "
                     f"{soak['recorder'].get('written')} missing "
                     f"{soak['recorder'].get('missing')}")
        for name, r in soak['rss'].items():
            lines.append(f"  {name}: RSS {r.get('start_MB')} -> {r.get('end_MB')} MB, growth "
                         f"{r.get('growth_MB')} MB ({r.get('slope_MB_per_min')} MB/min)")
    m = figures['machine']
    lines.append(f"machine: {m['cpu_model']}, {m['cpu_cores']} cores, Python {m['python']}, "
                 f"{m['platform']}; load average {m['load_average_start']} -> "
                 f"{m.get('load_average_end')}")
    for goal, met in figures.get('goals', {}).items():
        lines.append(f"goal {goal}: {'-' if met is None else ('met' if met else 'NOT met')}")
    return '\n'.join(lines)

