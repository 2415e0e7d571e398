# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
What ``make bench`` writes: the statistics of ``bench.json``, its goals, its printed table.

Schema of ``bench.json``
------------------------
Every figure is a *statistic*::

    {"worst": float, "min": float, "median": float, "max": float, "runs": [float, ...],
     "failed_runs": int, "unit": str}

over the repeats: the worst run (:func:`worst`: the largest stale fraction, round trip, time
or CPU, the smallest rate or throughput), the extremes, the median and every run's value. A
run that could not measure the figure is left out of ``runs``; a run whose benchmark process
failed is counted in ``failed_runs`` (its log tail in ``failures``), and an empty ``runs``
gives nulls. **Goals are judged on the worst run**, and a goal with a failed run is not met.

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
  ``.cpu_us_per_step``           the same per loop step: ``cpu_cores / achieved_rate_hz``
                                 (us of CPU per sample, all the loop's processes): the figure
                                 that carries from host to host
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
``recorder_headroom``            ``bench_recorder_headroom.py``: the largest rate (samples/s,
                                 six contract messages each) a recorder process took whole
                                 with one core kept busy, over the loop's 1 kHz
                                 (``headroom_x_loop``, goal >= 3), and every run (rate, rate
                                 achieved, received, missing, the recorder's cores)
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
``vehicle_1khz_loaded_rt``       ``bench_bridge_loaded.py``, ``--vehicle-repeats`` runs
                                 (default 10): the bridge layout at 1 kHz, virtual ECU over
                                 TCP, both cores kept busy, realtime options on, by variant:
                                 ``composed`` (bridge, controller, inverse and recorder in
                                 one ``mrsus_container``: the layout the README recommends
                                 for a car; with the recorder beside it, a separate process,
                                 10 runs gave a worst stale of 3.64 % against 0.90 %) and
                                 ``separate`` (each node its own process, the recorder
                                 too): ``stale_fraction``, ``rtt_p99_ms``,
                                 ``fallback``, ``cpu_us_per_step``, ``recordings_complete``,
                                 ``step_gap_max_ms`` (the longest stall: the longest interval
                                 between two steps) and ``worst_run_longest_stall`` (the run
                                 of the largest stale fraction: its longest stall, when, and
                                 which threads ran and waited for a CPU then)
``failures``                     every benchmark process that failed: what, repeat, status,
                                 the tail of its log (the bench goes on)
``goals``                        the issues' goals, met or not on the worst run
===============================  ===========================================================
"""
from __future__ import annotations

import statistics
import time
from typing import Any

import numpy as np

__all__ = ['stat', 'worst', 'larger_is_better', 'case_value', 'goals', 'soak_goals', 'table',
           'host_speed', 'REALTIME_KEYS', 'UNITS', 'FULL_VEHICLE_KEYS', 'GRAPH_CASES',
           'VEHICLE_KEYS', 'VEHICLE_VARIANTS']

REALTIME_KEYS = ('achieved_rate_hz', 'stale_fraction', 'rtt_p50_ms', 'rtt_p99_ms',
                 'rtt_max_ms', 'cpu_cores', 'cpu_us_per_step', 'fallback', 'startup_fallback',
                 'fallback_after_start')
UNITS = {'achieved_rate_hz': 'Hz', 'stale_fraction': 'fraction', 'rtt_p50_ms': 'ms',
         'rtt_p99_ms': 'ms', 'rtt_max_ms': 'ms', 'cpu_cores': 'cores', 'fallback': 'steps',
         'startup_fallback': 'steps', 'cpu_us_per_step': 'us', 'fallback_after_start': 'steps',
         'cpu_us_per_step_all': 'us', 'step_gap_max_ms': 'ms'}
FULL_VEHICLE_KEYS = ('achieved_rate_hz', 'stale_fraction', 'rtt_p99_ms', 'cpu_cores',
                     'cpu_us_per_step', 'fallback')
#: Units, and parts of a figure's name, of figures that are better when larger (their worst
#: run is the smallest); every other figure is worse when larger (stale fraction, round
#: trip, time, CPU, missing messages).
LARGER_IS_BETTER_UNITS = ('Hz', 'steps/s', 'messages/s', 'x')
LARGER_IS_BETTER_NAMES = ('steps_per_s', 'rate_hz', 'msgs_per_s', 'speedup', 'client_messages',
                          'recordings_complete', 'share_of')
#: The vehicle layout's variants in ``bench_bridge_loaded``: name in bench.json -> variant.
VEHICLE_VARIANTS = {'composed': 'composed_all_tcp', 'separate': 'recorder_tcp'}
VEHICLE_KEYS = ('stale_fraction', 'rtt_p99_ms', 'fallback', 'fallback_after_start',
                'cpu_us_per_step', 'cpu_us_per_step_all', 'achieved_rate_hz',
                'step_gap_max_ms')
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


def larger_is_better(name: str, unit: str) -> bool:
    """Whether the figure ``name`` (its dotted path) in ``unit`` is better when larger."""
    return unit in LARGER_IS_BETTER_UNITS or any(k in name for k in LARGER_IS_BETTER_NAMES)


def worst(entry: dict, name: str) -> float | None:
    """The worst run of a statistic: the smallest where larger is better, else the largest
    (from ``runs``; an entry written before ``runs`` existed falls back on min/max)."""
    runs = entry.get('runs') or [v for v in (entry.get('min'), entry.get('max')) if v is not None]
    if not runs:
        return None
    return min(runs) if larger_is_better(name, entry.get('unit', '')) else max(runs)


def stat(values: list[Any], unit: str, name: str = '', failed_runs: int = 0) -> dict[str, Any]:
    """The statistic of one figure over the repeats (see the module's schema); ``name``
    (the figure's key) decides which way is worse."""
    runs = [float(v) for v in values if v is not None and v == v]
    entry: dict[str, Any] = {'worst': None, 'min': None, 'median': None, 'max': None,
                             'runs': runs, 'failed_runs': int(failed_runs), 'unit': unit}
    if runs:
        entry.update(min=min(runs), median=statistics.median(runs), max=max(runs))
        entry['worst'] = worst(entry, name)
    return entry


def case_value(case: dict, key: str) -> Any:
    """One run's figure ``key`` of a case's JSON, the derived ``cpu_us_per_step`` included."""
    if key in case:
        return case[key]
    if key == 'cpu_us_per_step':
        cores, rate = case.get('cpu_cores'), case.get('achieved_rate_hz')
        return None if not cores or not rate else 1e6 * cores / rate
    if key == 'fallback_after_start' and case.get('fallback') is not None:
        return case['fallback'] - (case.get('startup_fallback') or 0)
    return None


def _worst(figures: dict, *keys: str) -> float | None:
    """The worst run of the statistic at ``keys``; NaN when one of its runs failed (so no
    goal judged on it is met), None when it was not measured."""
    node: Any = figures
    for key in keys:
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    if not isinstance(node, dict):
        return None
    if node.get('failed_runs'):
        return float('nan')
    return worst(node, '.'.join(keys))


def goals(figures: dict) -> dict[str, bool | None]:
    """The issues' goals, each judged on the worst run (a failed run: not met)."""
    def check(value: float | None, ok) -> bool | None:
        if value is None:
            return None
        return False if value != value else bool(ok(value))

    return {
        'realtime_inproc_1khz stale <= 1 %': check(
            _worst(figures, 'realtime_inproc_1khz', 'stale_fraction'), lambda v: v <= 0.01),
        'realtime_inproc_1khz RTT p99 <= 1 ms': check(
            _worst(figures, 'realtime_inproc_1khz', 'rtt_p99_ms'), lambda v: v <= 1.0),
        'realtime_3proc_500hz stale <= 1 %': check(
            _worst(figures, 'realtime_3proc_500hz', 'stale_fraction'), lambda v: v <= 0.01),
        'lockstep_inproc >= 20000 steps/s (fuzzy)': check(
            _worst(figures, 'lockstep_inproc_steps_per_s'), lambda v: v >= 2e4),
        'lockstep_3proc >= 5000 steps/s': check(
            _worst(figures, 'lockstep_3proc_steps_per_s'), lambda v: v >= 5e3),
        'realtime_3proc_1khz_rt stale <= 0.5 %': check(
            _worst(figures, 'realtime_3proc_1khz_rt', 'stale_fraction'), lambda v: v <= 0.005),
        'realtime_3proc_1khz_rt RTT p99 <= 0.7 ms': check(
            _worst(figures, 'realtime_3proc_1khz_rt', 'rtt_p99_ms'), lambda v: v <= 0.7),
        'realtime_3proc_1khz_loaded_rt stale <= 0.5 %': check(
            _worst(figures, 'realtime_3proc_1khz_loaded_rt', 'stale_fraction'),
            lambda v: v <= 0.005),
        'realtime_3proc_1khz_loaded_rt RTT p99 <= 0.7 ms': check(
            _worst(figures, 'realtime_3proc_1khz_loaded_rt', 'rtt_p99_ms'), lambda v: v <= 0.7),
        'realtime_3proc_1khz_loaded_rt no fallback after the first command': check(
            _worst(figures, 'realtime_3proc_1khz_loaded_rt', 'fallback_after_start'),
            lambda v: v == 0),
        'realtime_full_vehicle_composed_1khz stale <= 1 %': check(
            _worst(figures, 'realtime_full_vehicle_composed_1khz', 'stale_fraction'),
            lambda v: v <= 0.01),
        'realtime_full_vehicle_composed_1khz_loaded_rt stale <= 1 %': check(
            _worst(figures, 'extra', 'realtime_full_vehicle_composed_1khz_loaded_rt',
                    'stale_fraction'), lambda v: v <= 0.01),
        'lockstep_full_vehicle_composed >= 3000 steps/s': check(
            _worst(figures, 'lockstep_full_vehicle_composed_steps_per_s'),
            lambda v: v >= 3e3),
        'lockstep_full_vehicle_composed modal >= 3000 steps/s': check(
            _worst(figures, 'extra', 'lockstep_full_vehicle_composed_modal_steps_per_s'),
            lambda v: v >= 3e3),
        'realtime_full_vehicle_composed_1khz modal stale <= 1 %': check(
            _worst(figures, 'extra', 'realtime_full_vehicle_composed_1khz_modal',
                    'stale_fraction'), lambda v: v <= 0.01),
        'realtime_full_vehicle_composed_1khz modal, recorded, stale <= 1 %': check(
            _worst(figures, 'extra', 'realtime_full_vehicle_composed_1khz_modal_recorded',
                    'stale_fraction'), lambda v: v <= 0.01),
        'inverse single call < 20 us': check(
            _worst(figures, 'inverse_single_call_us'), lambda v: v < 20.0),
        "recommended law's call + the Elman <= 20 us": check(
            _worst(figures, 'recommended_law_plus_inverse_us'), lambda v: v <= 20.0),
        'lockstep_3proc >= 80 % of three bare DDS hops (same repeat)': check(
            _worst(figures, 'lockstep_3proc_share_of_bare_hops'), lambda v: v >= 0.8),
        'realtime_3proc_1khz_rt CPU per step <= 300 us': check(
            _worst(figures, 'realtime_3proc_1khz_rt', 'cpu_us_per_step'), lambda v: v <= 300.0),
        **vehicle_goals(figures.get('vehicle_1khz_loaded_rt')),
        **soak_goals(figures.get('soak_realtime_1khz')),
        "recorder headroom >= 3 x the loop's rate, one core kept busy": check(
            _worst(figures, 'recorder_headroom', 'headroom_x_loop'), lambda v: v >= 3.0),
        **time_goals(figures.get('settings')),
    }


def vehicle_goals(vehicle: dict | None) -> dict[str, bool | None]:
    """Issue 28's goals for the vehicle layout and the separate processes, under load."""
    if not vehicle:
        return {}

    def check(name: str, key: str, ok) -> bool | None:
        entry = vehicle.get(name, {}).get(key)
        if not entry:
            return None
        value = float('nan') if entry.get('failed_runs') else worst(entry, key)
        return None if value is None else (False if value != value else bool(ok(value)))

    composed = vehicle.get('composed', {})
    rec = composed.get('recordings_complete') or {}
    n = rec.get('runs', 0) + rec.get('failed_runs', 0)
    return {
        f'vehicle layout, loaded, options on: worst of {n} stale <= 0.5 %': check(
            'composed', 'stale_fraction', lambda v: v <= 0.005),
        f'vehicle layout: worst of {n} RTT p99 <= 0.7 ms': check(
            'composed', 'rtt_p99_ms', lambda v: v <= 0.7),
        'vehicle layout: no fail-safe fallback after the first command': check(
            'composed', 'fallback_after_start', lambda v: v == 0),
        f'vehicle layout: {n} of {n} recordings complete': (
            None if not n else rec.get('complete') == n),
        'vehicle layout: CPU per step <= 100 us': check(
            'composed', 'cpu_us_per_step', lambda v: v <= 100.0),
        'separate processes (bridge layout), loaded, options on: worst stale <= 1 %': check(
            'separate', 'stale_fraction', lambda v: v <= 0.01),
    }


def time_goals(settings: dict | None) -> dict[str, bool | None]:
    """The bench's own wall time: QUICK under 5 minutes, the full bench under 25."""
    if not settings or settings.get('bench_wall_s') is None or settings.get('skipped'):
        return {}  # a partial bench says nothing of the whole one's time
    limit = 300.0 if settings.get('quick') else 1500.0
    return {f"make bench{' QUICK=1' if settings.get('quick') else ''} under "
            f"{limit / 60:.0f} minutes": settings['bench_wall_s'] <= limit}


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
        'soak: nothing missing': (None if rec.get('missing') is None
                                  else str(rec['missing']) == '0'),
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
    if 'recorder_headroom' in figures:
        rows.append(('recorder_headroom.headroom_x_loop',
                     figures['recorder_headroom']['headroom_x_loop']))
    for variant, entry in figures.get('vehicle_1khz_loaded_rt', {}).items():
        if isinstance(entry, dict):
            for sub, value in entry.items():
                if isinstance(value, dict) and 'median' in value:
                    rows.append((f'vehicle_1khz_loaded_rt.{variant}.{sub}', value))
    width = max(len(name) for name, _ in rows) if rows else 10
    lines = [f"{'figure'.ljust(width)}  {'worst':>12s}  {'min':>12s}  {'median':>12s}  "
             f"{'max':>12s}  runs  unit"]
    for name, s in rows:
        unit = s['unit']
        runs = f"{len(s.get('runs', []))}" + (f"+{s['failed_runs']} failed"
                                              if s.get('failed_runs') else '')
        lines.append(f"{name.ljust(width)}  {_fmt(worst(s, name), unit):>12s}  "
                     f"{_fmt(s['min'], unit):>12s}  {_fmt(s['median'], unit):>12s}  "
                     f"{_fmt(s['max'], unit):>12s}  {runs:>4s}  "
                     f"{'%' if unit == 'fraction' else unit}")
    for variant, entry in figures.get('vehicle_1khz_loaded_rt', {}).items():
        stall = entry.get('worst_run_longest_stall') if isinstance(entry, dict) else None
        if stall:
            lines.append(f"vehicle_1khz_loaded_rt.{variant}: the worst run's longest stall "
                         f"{_fmt(stall.get('ms'), 'ms')} ms at {_fmt(stall.get('at_s'), 's')} s: "
                         f"{stall.get('cause')}")
    for failure in figures.get('failures', []):
        lines.append(f"FAILED: {failure['what']} (repeat {failure['repeat']}, status "
                     f"{failure['status']}): {failure['reason']}")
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

