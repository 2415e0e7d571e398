"""``make bench`` (``make bench OUT=DIR``): the benchmarks, repeated, a table, ``DIR/bench.json``.

Runs ``bench_graph.py`` (the ROS graph's loop: realtime and lockstep, one process and
three, MCAP writes), ``bench_gwo.py`` (the full grey-wolf tuning, ~1 min a run) and
``bench_inverse.py`` (the NumPy inverse-model run time), each ``--repeats`` times (default
3) as a separate process with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ROS domain
id of its own, and writes the figures with their spread. Each benchmark's own JSON of
every run is kept under ``DIR/raw/``.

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
``machine``                      cpu_model, cpu_cores, python, platform, load averages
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

Options: ``--out DIR`` (default results/bench), ``--repeats N``, ``--realtime-s`` and
``--lockstep-s`` (length of each graph case, default 5 s), ``--quick`` (``make bench
QUICK=1``: 1 repeat, 2 s cases, a GWO of 10 x 20: a smoke run whose GWO figure is not the
full tuning), ROS domain ids from ``MRSUS_BENCH_DOMAINS`` or ``ROS_DOMAIN_ID`` (an id, a
range A-B or a list; default 20-41),
``--skip gwo,inverse,graph,full_vehicle,soak``, ``--soak-s`` (the soak's length).
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
from pathlib import Path
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

HERE = Path(__file__).resolve().parent
#: ROS domain ids of the benchmark runs, one per run in turn: 20-41, clear of env.sh's 42 (a
#: demo), the tests' 60-101, and below 102 (higher ids reach Linux's ephemeral ports).
DEFAULT_DOMAINS = range(20, 42)


def bench_domains(env: dict[str, str] | None = None) -> list[int]:
    """Domain ids the benchmark runs take in turn: ``MRSUS_BENCH_DOMAINS`` or ``ROS_DOMAIN_ID``
    as an id or a range ``A-B`` (inclusive) or a comma list, else :data:`DEFAULT_DOMAINS`
    (also when ``ROS_DOMAIN_ID`` is only env.sh's default, the demo's 42)."""
    env = os.environ if env is None else env
    text = env.get('MRSUS_BENCH_DOMAINS') or (
        '' if env.get('MRSUS_DOMAIN_DEFAULTED') else env.get('ROS_DOMAIN_ID', ''))
    ids: list[int] = []
    try:
        for part in text.split(','):
            part = part.strip()
            if not part:
                continue
            lo, sep, hi = part.partition('-')
            ids += list(range(int(lo), int(hi) + 1)) if sep else [int(lo)]
    except ValueError:
        raise SystemExit(f'run_all: error: bad ROS domain ids {text!r}; give N, A-B or a '
                         'comma list') from None
    if any(not 0 <= i <= 232 for i in ids):
        raise SystemExit(f'run_all: error: ROS domain ids must lie in 0-232, got {text!r}')
    return ids or list(DEFAULT_DOMAINS)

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


def stat(values: list[Any], unit: str) -> dict[str, Any]:
    runs = [float(v) for v in values if v is not None and v == v]
    if not runs:
        return {'median': None, 'min': None, 'max': None, 'runs': [], 'unit': unit}
    return {'median': statistics.median(runs), 'min': min(runs), 'max': max(runs),
            'runs': runs, 'unit': unit}


def machine() -> dict[str, Any]:
    model = platform.processor() or ''
    try:
        for line in Path('/proc/cpuinfo').read_text().splitlines():
            if line.lower().startswith('model name'):
                model = line.split(':', 1)[1].strip()
                break
    except OSError:
        pass
    try:
        affinity = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        affinity = os.cpu_count()
    return {'cpu_model': model, 'cpu_cores': os.cpu_count(), 'cpu_cores_usable': affinity,
            'python': platform.python_version(), 'platform': platform.platform(),
            'load_average_start': [round(x, 2) for x in os.getloadavg()]}


def _env(domain: int) -> dict[str, str]:
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain)
    env.setdefault('PYTHONUNBUFFERED', '1')
    return env


def _run(args: list[str], domain: int, log: Path, timeout_s: float) -> None:
    """Run one benchmark process; its output goes to ``log`` (tail shown on failure)."""
    with open(log, 'w') as out:
        proc = subprocess.run(args, env=_env(domain), stdout=out, stderr=subprocess.STDOUT,
                              timeout=timeout_s, cwd=HERE.parent)
    if proc.returncode != 0:
        tail = '\n'.join(log.read_text(errors='replace').splitlines()[-25:])
        raise RuntimeError(f'{" ".join(args[:3])} failed (status {proc.returncode}):\n{tail}')
    subprocess.run(['fastdds', 'shm', 'clean'], capture_output=True, timeout=30, check=False)


def _weights_wrapper(weights_dir: Path | None, script: Path) -> list[str]:
    """The command that runs ``script`` with the inverse-model weights of ``weights_dir``
    standing in for the shipped ones (None: the shipped weights)."""
    if weights_dir is None:
        return [sys.executable, str(script)]
    code = ('import runpy, sys; from pathlib import Path; '
            'import mr_inverse_model.weight_files as w; d = Path(sys.argv[1]); '
            'w.weights_dir = lambda: d; sys.argv = sys.argv[2:]; '
            'runpy.run_path(sys.argv[0], run_name="__main__")')
    return [sys.executable, '-c', code, str(weights_dir), str(script)]


def _shipped_weights() -> bool:
    try:
        from mr_inverse_model.runtime import load_inverse
        from mr_inverse_model.weight_files import default_weights_path
        load_inverse()
        load_inverse(default_weights_path('bp'))
        return True
    except Exception:  # noqa: BLE001 - any failure: train a stand-in
        return False


def _train_weights(directory: Path, log: Path) -> Path:
    """Quick stand-in weights (3 epochs on 5 s of data) when none are shipped."""
    out = directory / 'weights'
    with open(log, 'w') as f:
        subprocess.run(['train_inverse', '--out', str(out), '--epochs', '3', '--duration-s', '5',
                        '--no-plots', '--quiet'], stdout=f, stderr=subprocess.STDOUT,
                       check=True, timeout=1800)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='run_all', description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('results/bench'))
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--realtime-s', type=float, default=5.0)
    parser.add_argument('--lockstep-s', type=float, default=5.0)
    parser.add_argument('--quick', action='store_true',
                        help='smoke run: 1 repeat, 2 s graph cases, a small GWO')
    parser.add_argument('--skip', default='',
                        help='comma-separated: graph, gwo, inverse, full_vehicle, soak')
    parser.add_argument('--soak-s', type=float, default=None,
                        help='length of the soak case (default 600 s, 120 s with --quick)')
    args = parser.parse_args(argv)
    if args.quick:
        args.repeats, args.realtime_s, args.lockstep_s = 1, 2.0, 2.0
    skip = {s.strip() for s in args.skip.split(',') if s.strip()}
    unknown = skip - {'graph', 'gwo', 'inverse', 'full_vehicle', 'soak'}
    if unknown or args.repeats < 1:
        parser.error(f'bad --skip {sorted(unknown)} or --repeats {args.repeats}')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    out: Path = args.out
    raw = out / 'raw'
    raw.mkdir(parents=True, exist_ok=True)
    t_start = time.monotonic()
    figures: dict[str, Any] = {'machine': machine()}
    domains = bench_domains()
    domain = itertools.cycle(domains)

    with tempfile.TemporaryDirectory(prefix='mrsus_bench_') as tmp:
        weights_dir = None
        weights_note = 'shipped Elman and BP weights'
        if {'gwo', 'inverse'} - skip and not _shipped_weights():
            print('no shipped inverse-model weights: training quick stand-ins ...', flush=True)
            weights_dir = _train_weights(Path(tmp), raw / 'train_inverse.log')
            weights_note = 'stand-in weights (train_inverse --epochs 3 --duration-s 5)'

        graph_runs: list[dict] = []
        live_runs: list[dict] = []
        hop_runs: list[dict] = []
        gwo_runs: list[dict] = []
        inverse_runs: list[dict] = []
        full_runs: list[dict] = []
        for r in range(args.repeats):
            if 'full_vehicle' not in skip:
                print(f'[{r + 1}/{args.repeats}] full vehicle, composed: realtime 1 kHz and '
                      f'lockstep, passive and modal ...', flush=True)
                path = raw / f'full_vehicle_{r}.json'
                d = next(domain)
                _run([sys.executable, str(HERE / 'bench_full_vehicle.py'), '--out', str(path),
                      '--realtime-s', str(args.realtime_s), '--lockstep-s',
                      str(args.lockstep_s), '--domain-id', str(d)], d,
                     raw / f'full_vehicle_{r}.log', 900)
                full_runs.append(json.loads(path.read_text()))
            if 'graph' not in skip:
                print(f'[{r + 1}/{args.repeats}] graph: realtime and lockstep, 1 and 3 '
                      f'processes, MCAP ...', flush=True)
                path = raw / f'graph_{r}.json'
                d = next(domain)
                _run([sys.executable, str(HERE / 'bench_graph.py'), '--out', str(path),
                      '--realtime-s', str(args.realtime_s), '--lockstep-s',
                      str(args.lockstep_s), '--domain-id', str(d)], d,
                     raw / f'graph_{r}.log', 1800)
                graph_runs.append(json.loads(path.read_text()))
                print(f'[{r + 1}/{args.repeats}] graph: the live view\'s cost at 1 kHz ...',
                      flush=True)
                path = raw / f'live_{r}.json'
                d = next(domain)
                _run([sys.executable, str(HERE / 'bench_graph.py'), '--live-view', '--out',
                      str(path), '--realtime-s', str(args.realtime_s), '--domain-id', str(d)],
                     d, raw / f'live_{r}.log', 900)
                live_runs.append(json.loads(path.read_text()))
                print(f'[{r + 1}/{args.repeats}] graph: one bare DDS hop between two '
                      f'processes ...', flush=True)
                path = raw / f'dds_hop_{r}.json'
                d = next(domain)
                _run([sys.executable, str(HERE / 'bench_dds_hop.py'), '--repeats', '1',
                      '--out', str(path)], d, raw / f'dds_hop_{r}.log', 300)
                hop_runs.append(json.loads(path.read_text()))
            if 'inverse' not in skip:
                print(f'[{r + 1}/{args.repeats}] inverse-model run time ...', flush=True)
                path = raw / f'inverse_{r}.json'
                d = next(domain)
                _run(_weights_wrapper(weights_dir, HERE / 'bench_inverse.py')
                     + ['--out', str(path)], d, raw / f'inverse_{r}.log', 1800)
                inverse_runs.append(json.loads(path.read_text()))
            if 'gwo' not in skip:
                print(f'[{r + 1}/{args.repeats}] GWO full tuning (about a minute) ...',
                      flush=True)
                path = raw / f'gwo_{r}.json'
                d = next(domain)
                extra = (['--population', '10', '--iterations', '20', '--skfuzzy-steps', '100']
                         if args.quick else [])
                _run(_weights_wrapper(weights_dir, HERE / 'bench_gwo.py')
                     + ['--out', str(path), *extra], d, raw / f'gwo_{r}.log', 3600)
                gwo_runs.append(json.loads(path.read_text()))

        if 'soak' not in skip:
            soak_s = args.soak_s or (120.0 if args.quick else 600.0)
            print(f'soak: the 3-process layout at 1 kHz for {soak_s:g} s ...', flush=True)
            path = raw / 'soak.json'
            d = next(domain)
            _run([sys.executable, str(HERE / 'bench_soak.py'), '--out', str(path),
                  '--duration-s', str(soak_s), '--domain-id', str(d)], d, raw / 'soak.log',
                 soak_s + 600)
            figures['soak_realtime_1khz'] = json.loads(path.read_text())['cases'][
                'soak_realtime_1khz']

    if graph_runs:
        for key, case in GRAPH_CASES.items():
            if all(case in g['cases'] for g in graph_runs):
                figures[key] = {k: stat([g['cases'][case].get(k) for g in graph_runs], UNITS[k])
                                for k in REALTIME_KEYS}
        loads = [g['loop_load'] for g in graph_runs if g.get('loop_load')]
        if loads:
            figures['loop_load'] = {
                'processes': loads[0]['processes'], 'kind': loads[0]['kind'],
                'cpu_share_per_process': stat([x['cpu_share_per_process'] for x in loads],
                                              'cores')}
        figures['lockstep_inproc_steps_per_s'] = stat(
            [g['cases']['lockstep_1proc']['achieved_rate_hz'] for g in graph_runs], 'steps/s')
        figures['lockstep_3proc_steps_per_s'] = stat(
            [g['cases']['lockstep_3proc']['achieved_rate_hz'] for g in graph_runs], 'steps/s')
        figures['mcap_write_msgs_per_s'] = stat(
            [g['mcap_write']['messages_per_s'] for g in graph_runs], 'messages/s')
        figures['extra'] = {
            'lockstep_inproc_recorded_steps_per_s': stat(
                [g['cases']['lockstep_1proc_recorded']['achieved_rate_hz'] for g in graph_runs],
                'steps/s'),
            'lockstep_inproc_passive_steps_per_s': stat(
                [g['cases']['lockstep_1proc_passive']['achieved_rate_hz'] for g in graph_runs],
                'steps/s'),
            'lockstep_inproc_dds_steps_per_s': stat(
                [g['cases']['lockstep_1proc_dds']['achieved_rate_hz'] for g in graph_runs],
                'steps/s'),
            'graph_inverse_weights': graph_runs[0].get('inverse'),
        }
    if hop_runs:
        figures['dds_hop_us'] = stat([h['hop_us']['median'] for h in hop_runs], 'us')
        figures['lockstep_3proc_three_bare_hops_steps_per_s'] = stat(
            [1e6 / (3 * h['hop_us']['median']) for h in hop_runs], 'steps/s')
        figures.setdefault('extra', {})['pipe_hop_us'] = stat(
            [h['pipe_hop_us']['median'] for h in hop_runs], 'us')
        figures['extra']['dds_hop_rt_us'] = stat(
            [h['rt_hop_us']['median'] for h in hop_runs], 'us')
        figures['extra']['lockstep_3proc_three_bare_rt_hops_steps_per_s'] = stat(
            [1e6 / (3 * h['rt_hop_us']['median']) for h in hop_runs], 'steps/s')
    if full_runs:
        for key, case in (('realtime_full_vehicle_composed_1khz', 'realtime_passive_1khz'),
                          ('realtime_full_vehicle_composed_1khz_modal', 'realtime_modal_1khz')):
            entry = {k: stat([g['cases'][case].get(k) for g in full_runs], UNITS[k])
                     for k in FULL_VEHICLE_KEYS}
            if key.endswith('_modal'):
                figures.setdefault('extra', {})[key] = entry
            else:
                figures[key] = entry
        for key, case in (('realtime_full_vehicle_composed_1khz_loaded',
                           'realtime_passive_1khz_loaded'),
                          ('realtime_full_vehicle_composed_1khz_loaded_rt',
                           'realtime_passive_1khz_loaded_rt'),
                          ('realtime_full_vehicle_composed_1khz_modal_loaded_rt',
                           'realtime_modal_1khz_loaded_rt')):
            if all(case in g['cases'] for g in full_runs):
                figures.setdefault('extra', {})[key] = {
                    k: stat([g['cases'][case].get(k) for g in full_runs], UNITS[k])
                    for k in FULL_VEHICLE_KEYS}
        figures['lockstep_full_vehicle_composed_steps_per_s'] = stat(
            [g['cases']['lockstep_passive']['achieved_rate_hz'] for g in full_runs], 'steps/s')
        if all('lockstep_passive_rt' in g['cases'] for g in full_runs):
            figures.setdefault('extra', {})['lockstep_full_vehicle_composed_rt_steps_per_s'] = (
                stat([g['cases']['lockstep_passive_rt']['achieved_rate_hz'] for g in full_runs],
                     'steps/s'))
        figures.setdefault('extra', {})['lockstep_full_vehicle_composed_modal_steps_per_s'] = (
            stat([g['cases']['lockstep_modal']['achieved_rate_hz'] for g in full_runs],
                 'steps/s'))
        for key, case in (('lockstep_full_vehicle_composed_dds_steps_per_s',
                           'lockstep_passive_dds'),
                          ('lockstep_full_vehicle_composed_modal_dds_steps_per_s',
                           'lockstep_modal_dds')):
            if all(case in g['cases'] for g in full_runs):
                figures['extra'][key] = stat(
                    [g['cases'][case]['achieved_rate_hz'] for g in full_runs], 'steps/s')
        for key, case in (('realtime_full_vehicle_composed_1khz_modal_dds',
                           'realtime_modal_1khz_dds'),
                          ('realtime_full_vehicle_composed_1khz_modal_recorded',
                           'realtime_modal_1khz_recorded')):
            if all(case in g['cases'] for g in full_runs):
                figures['extra'][key] = {
                    k: stat([g['cases'][case].get(k) for g in full_runs], UNITS[k])
                    for k in FULL_VEHICLE_KEYS}
        if all('realtime_modal_1khz_recorded' in g['cases'] for g in full_runs):
            figures['extra']['realtime_full_vehicle_composed_1khz_modal_recorded'][
                'recorder_missing'] = stat(
                    [g['cases']['realtime_modal_1khz_recorded']['recorder']['missing']
                     for g in full_runs], 'messages')
    if live_runs:
        figures['live_view_1khz_rt'] = {
            variant: {k: stat([g['cases'][case].get(k) for g in live_runs], UNITS[k])
                      for k in ('stale_fraction', 'rtt_p99_ms', 'fallback')}
            for variant, case in (('without', 'realtime_3proc_1khz_rt'),
                                  ('with_client', 'realtime_3proc_1khz_rt_live'),
                                  ('with_client_live_view_node',
                                   'realtime_3proc_1khz_rt_live_node'))}
        for variant, case in (('client_messages', 'realtime_3proc_1khz_rt_live'),
                              ('client_messages_live_view_node',
                               'realtime_3proc_1khz_rt_live_node')):
            figures['live_view_1khz_rt'][variant] = stat(
                [g['cases'][case]['live_view']['client_messages'] for g in live_runs],
                'messages')
    if gwo_runs:
        figures['gwo_full_tuning_s'] = stat([g['gwo_full_tuning_s'] for g in gwo_runs], 's')
        figures['gwo_speedup_vs_skfuzzy'] = stat([g['gwo_speedup_vs_skfuzzy'] for g in gwo_runs],
                                                 'x')
        figures.setdefault('extra', {})['gwo_us_per_plant_step'] = stat(
            [g['gwo_us_per_plant_step'] for g in gwo_runs], 'us')
        figures['extra']['skfuzzy_us_per_plant_step'] = stat(
            [g['skfuzzy_us_per_plant_step'] for g in gwo_runs], 'us')
    if inverse_runs:
        figures['inverse_single_call_us'] = stat(
            [g['cases']['elman_band']['one_call_array_args_us'] for g in inverse_runs], 'us')
        figures['inverse_batch300_us_per_sample'] = stat(
            [g['cases']['elman_band']['batch_300_us_per_row'] for g in inverse_runs], 'us')
        if all('laws' in g for g in inverse_runs):
            rec = inverse_runs[0]['laws']['recommended']
            figures['recommended_law_plus_inverse_us'] = stat(
                [g['laws'][rec]['law_plus_inverse_us'] or g['laws'][rec]['law_call_us']
                 for g in inverse_runs], 'us')
        figures.setdefault('extra', {})['inverse_single_call_float_args_us'] = stat(
            [g['cases']['elman_band']['one_call_float_args_us'] for g in inverse_runs], 'us')

    figures['goals'] = _goals(figures)
    figures['machine']['load_average_end'] = [round(x, 2) for x in os.getloadavg()]
    figures['settings'] = {'repeats': args.repeats, 'realtime_s': args.realtime_s,
                           'lockstep_s': args.lockstep_s, 'quick': args.quick,
                           'skipped': sorted(skip), 'weights': weights_note,
                           'statistic': 'median, min and max over the repeats',
                           'domain_ids': f'{domains}, one per benchmark run in turn',
                           'bench_wall_s': round(time.monotonic() - t_start, 1)}
    path = out / 'bench.json'
    path.write_text(json.dumps(figures, indent=1) + '\n')
    print()
    print(_table(figures))
    print(f'\nrun_all: wrote {path} ({args.repeats} repeat(s), '
          f'{figures["settings"]["bench_wall_s"]:.0f} s)')
    return 0


def _median(figures: dict, *keys: str) -> float | None:
    node: Any = figures
    for key in keys:
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node.get('median') if isinstance(node, dict) else None


def _goals(figures: dict) -> dict[str, bool | None]:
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
        **_soak_goals(figures.get('soak_realtime_1khz')),
    }


def _soak_goals(soak: dict | None) -> dict[str, bool | None]:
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


def _table(figures: dict) -> str:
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


if __name__ == '__main__':
    sys.exit(main())
