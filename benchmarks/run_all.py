"""``make bench`` (``make bench OUT=DIR``): the benchmarks, repeated, a table, ``DIR/bench.json``.

Runs ``bench_graph.py`` (the ROS graph's loop: realtime and lockstep, one process and
three, MCAP writes), ``bench_gwo.py`` (the full grey-wolf tuning, ~1 min a run) and
``bench_inverse.py`` (the NumPy inverse-model run time), each ``--repeats`` times (default
3) as a separate process with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ROS domain
id of its own, and writes the figures with their spread. Each benchmark's own JSON of
every run is kept under ``DIR/raw/``. The schema of ``bench.json``, its goals and the
printed table are :mod:`bench_figures`.

Options: ``--out DIR`` (default results/bench), ``--repeats N``, ``--realtime-s`` and
``--lockstep-s`` (length of each graph case, default 5 s), ``--quick`` (``make bench
QUICK=1``: 1 repeat, 2 s cases, a GWO of 10 x 20: a smoke run whose GWO figure is not the
full tuning), ROS domain ids from ``MRSUS_BENCH_DOMAINS`` or ``ROS_DOMAIN_ID`` (an id, a
range A-B or a list; default 20-41),
``--skip gwo,inverse,graph,full_vehicle,soak``, ``--soak-s`` (the soak's length),
``--no-progress``. Progress (:mod:`mr_common.progress`, on standard error): a stage per
case, how many cases are done and the time left (a bar on a terminal, a line per case in a
log).
"""
from __future__ import annotations

import argparse
import itertools
import json
import os
from pathlib import Path
import platform
import subprocess
import sys
import tempfile
import time
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from mr_common import progress  # noqa: E402
from mr_common.progress import Progress  # noqa: E402

from bench_figures import (FULL_VEHICLE_KEYS, GRAPH_CASES, goals, host_speed,  # noqa: E402
                           REALTIME_KEYS, stat, table, UNITS)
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
            'load_average_start': [round(x, 2) for x in os.getloadavg()],
            'host_speed': host_speed()}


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
                        '--no-plots', '--no-progress'], stdout=f, stderr=subprocess.STDOUT,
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
    progress.add_argument(parser)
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

    per_repeat = sum(n for name, n in (('full_vehicle', 1), ('graph', 3), ('inverse', 1),
                                       ('gwo', 1)) if name not in skip)
    shown = Progress('run_all', 'benchmarks', args.repeats * per_repeat
                     + ('soak' not in skip), 'cases', enabled=not args.no_progress)
    with shown, tempfile.TemporaryDirectory(prefix='mrsus_bench_') as tmp:
        weights_dir = None
        weights_note = 'shipped Elman and BP weights'
        if {'gwo', 'inverse'} - skip and not _shipped_weights():
            shown.stage('no shipped inverse-model weights: training quick stand-ins')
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
                shown.stage(f'[{r + 1}/{args.repeats}] full vehicle, composed: realtime 1 kHz '
                            f'and lockstep, passive and modal')
                path = raw / f'full_vehicle_{r}.json'
                d = next(domain)
                _run([sys.executable, str(HERE / 'bench_full_vehicle.py'), '--out', str(path),
                      '--realtime-s', str(args.realtime_s), '--lockstep-s',
                      str(args.lockstep_s), '--domain-id', str(d)], d,
                     raw / f'full_vehicle_{r}.log', 900)
                full_runs.append(json.loads(path.read_text()))
                shown.update(1)
            if 'graph' not in skip:
                shown.stage(f'[{r + 1}/{args.repeats}] graph: realtime and lockstep, 1 and 3 '
                            f'processes, MCAP')
                path = raw / f'graph_{r}.json'
                d = next(domain)
                _run([sys.executable, str(HERE / 'bench_graph.py'), '--out', str(path),
                      '--realtime-s', str(args.realtime_s), '--lockstep-s',
                      str(args.lockstep_s), '--domain-id', str(d)], d,
                     raw / f'graph_{r}.log', 1800)
                graph_runs.append(json.loads(path.read_text()))
                shown.update(1)
                shown.stage(f'[{r + 1}/{args.repeats}] graph: the live view\'s cost at 1 kHz')
                path = raw / f'live_{r}.json'
                d = next(domain)
                _run([sys.executable, str(HERE / 'bench_graph.py'), '--live-view', '--out',
                      str(path), '--realtime-s', str(args.realtime_s), '--domain-id', str(d)],
                     d, raw / f'live_{r}.log', 900)
                live_runs.append(json.loads(path.read_text()))
                shown.update(1)
                shown.stage(f'[{r + 1}/{args.repeats}] graph: one bare DDS hop between two '
                            f'processes')
                path = raw / f'dds_hop_{r}.json'
                d = next(domain)
                _run([sys.executable, str(HERE / 'bench_dds_hop.py'), '--repeats', '1',
                      '--out', str(path)], d, raw / f'dds_hop_{r}.log', 300)
                hop_runs.append(json.loads(path.read_text()))
                shown.update(1)
            if 'inverse' not in skip:
                shown.stage(f'[{r + 1}/{args.repeats}] inverse-model run time')
                path = raw / f'inverse_{r}.json'
                d = next(domain)
                _run(_weights_wrapper(weights_dir, HERE / 'bench_inverse.py')
                     + ['--out', str(path)], d, raw / f'inverse_{r}.log', 1800)
                inverse_runs.append(json.loads(path.read_text()))
                shown.update(1)
            if 'gwo' not in skip:
                shown.stage(f'[{r + 1}/{args.repeats}] GWO full tuning (about a minute)')
                path = raw / f'gwo_{r}.json'
                d = next(domain)
                extra = (['--population', '10', '--iterations', '20', '--skfuzzy-steps', '100']
                         if args.quick else [])
                _run(_weights_wrapper(weights_dir, HERE / 'bench_gwo.py')
                     + ['--out', str(path), *extra], d, raw / f'gwo_{r}.log', 3600)
                gwo_runs.append(json.loads(path.read_text()))
                shown.update(1)

        if 'soak' not in skip:
            soak_s = args.soak_s or (120.0 if args.quick else 600.0)
            shown.stage(f'soak: the 3-process layout at 1 kHz for {soak_s:g} s')
            path = raw / 'soak.json'
            d = next(domain)
            _run([sys.executable, str(HERE / 'bench_soak.py'), '--out', str(path),
                  '--duration-s', str(soak_s), '--domain-id', str(d)], d, raw / 'soak.log',
                 soak_s + 600)
            figures['soak_realtime_1khz'] = json.loads(path.read_text())['cases'][
                'soak_realtime_1khz']
            shown.update(1)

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

    figures['goals'] = goals(figures)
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
    print(table(figures))
    print(f'\nrun_all: wrote {path} ({args.repeats} repeat(s), '
          f'{figures["settings"]["bench_wall_s"]:.0f} s)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
