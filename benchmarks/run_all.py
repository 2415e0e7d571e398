"""``make bench`` (``make bench OUT=DIR``): the benchmarks, repeated, a table, ``DIR/bench.json``.

Runs, each ``--repeats`` times (default 3) as a separate process with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and a ROS domain id of its own:
``bench_full_vehicle.py`` (the 7-DOF graph composed), ``bench_graph.py`` (the ROS graph's
loop: realtime and lockstep, one process and three, MCAP writes; and ``--live-view``),
``bench_dds_hop.py`` (the bare-hop floor), ``bench_inverse.py`` (the inverse-model run
time), ``bench_gwo.py`` (the full grey-wolf tuning, ~1 min a run); then
``bench_bridge_loaded.py`` (the vehicle layout and the separate processes under load,
``--vehicle-repeats`` runs of each, default 10), ``bench_recorder_headroom.py`` (the rate
a separate recorder takes whole, one core kept busy) and ``bench_soak.py`` (one run). Each
benchmark's own JSON and log are kept under ``DIR/raw/``. A benchmark process that fails
is recorded in ``failures`` with its log's tail, its figures count it in ``failed_runs``,
and the bench goes on (exit status 1 at the end). The schema of ``bench.json``, its goals
(judged on the worst run) and the printed table are :mod:`bench_figures`.

Options: ``--out DIR`` (default results/bench), ``--repeats N``, ``--vehicle-repeats N``,
``--realtime-s`` and ``--lockstep-s`` (length of each graph case, default 5 s), ``--quick``
(``make bench QUICK=1``: 1 repeat, 2 s cases, 2 vehicle runs, a GWO of 10 x 20, a 120 s
soak: a smoke run whose GWO figure is not the full tuning), ROS domain ids from
``MRSUS_BENCH_DOMAINS`` or ``ROS_DOMAIN_ID`` (an id, a range A-B or a list; default 20-41),
``--skip`` (stages, of :data:`STAGES`), ``--soak-s`` (the soak's length),
``--no-progress``. Progress (:mod:`mr_common.progress`, on standard error): a stage per
benchmark process, how many are done and the time left (a bar on a terminal, a line per
process in a log).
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

from bench_figures import (case_value, FULL_VEHICLE_KEYS, GRAPH_CASES, goals,  # noqa: E402
                           host_speed, REALTIME_KEYS, stat, table, UNITS, VEHICLE_KEYS,
                           VEHICLE_VARIANTS)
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


class Stages:
    """The benchmark processes of one bench: each run, its JSON, and those that failed.

    A process that fails (non-zero status, a time-out, no JSON) is recorded in
    :attr:`failures` with the tail of its log, and the bench goes on.
    """

    def __init__(self) -> None:
        self.failures: list[dict[str, Any]] = []
        self.failed: dict[str, int] = {}

    def run(self, what: str, repeat: int | None, args: list[str], domain: int, log: Path,
            result: Path, timeout_s: float) -> dict | None:
        """Run one benchmark process (output to ``log``); its JSON ``result``, or None."""
        status: int | str
        try:
            with open(log, 'w') as out:
                status = subprocess.run(args, env=_env(domain), stdout=out,
                                        stderr=subprocess.STDOUT, timeout=timeout_s,
                                        cwd=HERE.parent).returncode
        except subprocess.TimeoutExpired:
            status = f'timed out after {timeout_s:g} s'
        finally:
            subprocess.run(['fastdds', 'shm', 'clean'], capture_output=True, timeout=30,
                           check=False)
        if status == 0 and result.is_file():
            try:
                return json.loads(result.read_text())
            except ValueError as exc:
                status = f'unreadable JSON: {exc}'
        lines = log.read_text(errors='replace').splitlines() if log.is_file() else []
        reason = ' | '.join(line.strip() for line in lines[-6:] if line.strip())[-600:]
        self.failures.append({'what': what, 'repeat': repeat, 'status': status,
                              'reason': reason or '(no output)', 'log': log.name})
        self.failed[what] = self.failed.get(what, 0) + 1
        print(f'  {what} FAILED (status {status}): {reason[-300:]}', flush=True)
        return None


def case_stat(runs: list[dict], case: str, key: str, failed_processes: int = 0,
              unit: str | None = None) -> dict[str, Any]:
    """The statistic of ``cases[case][key]`` over ``runs``; a run whose case failed, or a
    benchmark process that failed (``failed_processes``), counts in ``failed_runs``."""
    values, failed = [], failed_processes
    for run in runs:
        entry = run.get('cases', {}).get(case)
        if entry is None or entry.get('failed'):
            failed += 1
        if entry is not None:
            values.append(case_value(entry, key))
    return stat(values, unit or UNITS[key], f'{case}.{key}', failed)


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


#: The stages of a bench, in the order they run (``--skip`` takes these names).
STAGES = ('full_vehicle', 'graph', 'live', 'dds_hop', 'inverse', 'gwo', 'vehicle', 'headroom',
          'soak')


def _stats(runs: list[dict], failed: int, pairs, keys, unit=None) -> dict[str, Any]:
    """``{figure: {key: statistic}}`` for (figure, case) ``pairs``, every key of ``keys``."""
    return {figure: {k: case_stat(runs, case, k, failed, unit) for k in keys}
            for figure, case in pairs}


def _rate(runs: list[dict], failed: int, case: str) -> dict[str, Any]:
    return case_stat(runs, case, 'achieved_rate_hz', failed, 'steps/s')


def aggregate(runs: dict[str, list[dict]], failed: dict[str, int]) -> dict[str, Any]:
    """The figures of ``bench.json`` from every benchmark run (see :mod:`bench_figures`)."""
    figures: dict[str, Any] = {}
    extra: dict[str, Any] = {}
    graph, nf = runs['graph'], failed.get('graph', 0)
    if graph or nf:
        figures.update(_stats(graph, nf, GRAPH_CASES.items(), REALTIME_KEYS))
        loads = [g['loop_load'] for g in graph if g.get('loop_load')]
        if loads:
            figures['loop_load'] = {
                'processes': loads[0]['processes'], 'kind': loads[0]['kind'],
                'cpu_share_per_process': stat([x['cpu_share_per_process'] for x in loads],
                                              'cores')}
        figures['lockstep_inproc_steps_per_s'] = _rate(graph, nf, 'lockstep_1proc')
        figures['lockstep_3proc_steps_per_s'] = _rate(graph, nf, 'lockstep_3proc')
        figures['mcap_write_msgs_per_s'] = stat(
            [g['mcap_write']['messages_per_s'] for g in graph], 'messages/s',
            'mcap_write_msgs_per_s', nf)
        for key, case in (('lockstep_inproc_recorded_steps_per_s', 'lockstep_1proc_recorded'),
                          ('lockstep_inproc_passive_steps_per_s', 'lockstep_1proc_passive'),
                          ('lockstep_inproc_dds_steps_per_s', 'lockstep_1proc_dds')):
            extra[key] = _rate(graph, nf, case)
        extra['graph_inverse_weights'] = graph[0].get('inverse') if graph else None
    hops, nh = runs['dds_hop'], failed.get('dds_hop', 0)
    if hops or nh:
        figures['dds_hop_us'] = stat([h['hop_us']['median'] for h in hops], 'us', 'dds_hop_us',
                                     nh)
        figures['lockstep_3proc_three_bare_hops_steps_per_s'] = stat(
            [1e6 / (3 * h['hop_us']['median']) for h in hops], 'steps/s', '', nh)
        extra['pipe_hop_us'] = stat([h['pipe_hop_us']['median'] for h in hops], 'us', '', nh)
        extra['dds_hop_rt_us'] = stat([h['rt_hop_us']['median'] for h in hops], 'us', '', nh)
        extra['lockstep_3proc_three_bare_rt_hops_steps_per_s'] = stat(
            [1e6 / (3 * h['rt_hop_us']['median']) for h in hops], 'steps/s', '', nh)
    if graph and hops:
        # the same repeat's lockstep against its own floor (the host's speed drifts)
        shares = [case_value(g['cases'].get('lockstep_3proc', {}), 'achieved_rate_hz')
                  for g in graph]
        floors = [1e6 / (3 * h['hop_us']['median']) for h in hops]
        figures['lockstep_3proc_share_of_bare_hops'] = stat(
            [None if v is None else v / f for v, f in zip(shares, floors)], 'fraction',
            'lockstep_3proc_share_of_bare_hops', nf + nh)
    full, nv = runs['full_vehicle'], failed.get('full_vehicle', 0)
    if full or nv:
        figures.update(_stats(full, nv, (
            ('realtime_full_vehicle_composed_1khz', 'realtime_passive_1khz'),),
            FULL_VEHICLE_KEYS))
        extra.update(_stats(full, nv, (
            ('realtime_full_vehicle_composed_1khz_modal', 'realtime_modal_1khz'),
            ('realtime_full_vehicle_composed_1khz_loaded', 'realtime_passive_1khz_loaded'),
            ('realtime_full_vehicle_composed_1khz_loaded_rt', 'realtime_passive_1khz_loaded_rt'),
            ('realtime_full_vehicle_composed_1khz_modal_loaded_rt',
             'realtime_modal_1khz_loaded_rt'),
            ('realtime_full_vehicle_composed_1khz_modal_dds', 'realtime_modal_1khz_dds'),
            ('realtime_full_vehicle_composed_1khz_modal_recorded',
             'realtime_modal_1khz_recorded')), FULL_VEHICLE_KEYS))
        figures['lockstep_full_vehicle_composed_steps_per_s'] = _rate(full, nv,
                                                                      'lockstep_passive')
        for key, case in (('lockstep_full_vehicle_composed_rt_steps_per_s',
                           'lockstep_passive_rt'),
                          ('lockstep_full_vehicle_composed_modal_steps_per_s', 'lockstep_modal'),
                          ('lockstep_full_vehicle_composed_dds_steps_per_s',
                           'lockstep_passive_dds'),
                          ('lockstep_full_vehicle_composed_modal_dds_steps_per_s',
                           'lockstep_modal_dds')):
            extra[key] = _rate(full, nv, case)
        extra['realtime_full_vehicle_composed_1khz_modal_recorded']['recorder_missing'] = stat(
            [(g['cases'].get('realtime_modal_1khz_recorded', {}).get('recorder') or {}).get(
                'missing') for g in full], 'messages', 'recorder_missing', nv)
    live, nl = runs['live'], failed.get('live', 0)
    if live or nl:
        figures['live_view_1khz_rt'] = {
            variant: {k: case_stat(live, case, k, nl)
                      for k in ('stale_fraction', 'rtt_p99_ms', 'fallback')}
            for variant, case in (('without', 'realtime_3proc_1khz_rt'),
                                  ('with_client', 'realtime_3proc_1khz_rt_live'),
                                  ('with_client_live_view_node',
                                   'realtime_3proc_1khz_rt_live_node'))}
        for variant, case in (('client_messages', 'realtime_3proc_1khz_rt_live'),
                              ('client_messages_live_view_node',
                               'realtime_3proc_1khz_rt_live_node')):
            figures['live_view_1khz_rt'][variant] = stat(
                [(g['cases'].get(case, {}).get('live_view') or {}).get('client_messages')
                 for g in live], 'messages', 'client_messages', nl)
    gwo, ng = runs['gwo'], failed.get('gwo', 0)
    if gwo or ng:
        figures['gwo_full_tuning_s'] = stat([g['gwo_full_tuning_s'] for g in gwo], 's', '', ng)
        figures['gwo_speedup_vs_skfuzzy'] = stat([g['gwo_speedup_vs_skfuzzy'] for g in gwo],
                                                 'x', 'speedup', ng)
        extra['gwo_us_per_plant_step'] = stat([g['gwo_us_per_plant_step'] for g in gwo], 'us',
                                              '', ng)
        extra['skfuzzy_us_per_plant_step'] = stat(
            [g['skfuzzy_us_per_plant_step'] for g in gwo], 'us', '', ng)
    inverse, ni = runs['inverse'], failed.get('inverse', 0)
    if inverse or ni:
        band = [g['cases']['elman_band'] for g in inverse]
        figures['inverse_single_call_us'] = stat([c['one_call_array_args_us'] for c in band],
                                                 'us', '', ni)
        figures['inverse_batch300_us_per_sample'] = stat(
            [c['batch_300_us_per_row'] for c in band], 'us', '', ni)
        if inverse and all('laws' in g for g in inverse):
            rec = inverse[0]['laws']['recommended']
            figures['recommended_law_plus_inverse_us'] = stat(
                [g['laws'][rec]['law_plus_inverse_us'] or g['laws'][rec]['law_call_us']
                 for g in inverse], 'us', '', ni)
        extra['inverse_single_call_float_args_us'] = stat(
            [c['one_call_float_args_us'] for c in band], 'us', '', ni)
    vehicle, nw = runs['vehicle'], failed.get('vehicle', 0)
    if vehicle or nw:
        figures['vehicle_1khz_loaded_rt'] = vehicle_figures(
            vehicle[0]['runs'] if vehicle else [], nw)
    headroom, nr = runs['headroom'], failed.get('headroom', 0)
    if headroom or nr:
        figures['recorder_headroom'] = {
            'headroom_x_loop': stat([h['headroom_x_loop'] for h in headroom], 'x',
                                    'headroom_x_loop', nr),
            'busy_processes': headroom[0]['busy_processes'] if headroom else None,
            'messages_per_sample': headroom[0]['messages_per_sample'] if headroom else None,
            'runs': [run for h in headroom for run in h['runs']]}
    soak = runs['soak']
    if soak:
        figures['soak_realtime_1khz'] = soak[0]['cases']['soak_realtime_1khz']
    if extra:
        figures['extra'] = extra
    return figures


def vehicle_figures(runs: list[dict], failed_processes: int = 0) -> dict[str, Any]:
    """Per variant of :data:`VEHICLE_VARIANTS`: the statistics of ``bench_bridge_loaded``'s
    runs (a run whose graph failed counts in ``failed_runs``; every run's figures kept)."""
    out: dict[str, Any] = {}
    for name, variant in VEHICLE_VARIANTS.items():
        mine = [r for r in runs if r.get('variant') == variant]
        nf = failed_processes + sum(1 for r in mine if r.get('graph') != 'ok')
        entry = {k: stat([case_value(r, k) for r in mine], UNITS.get(k, 'us'),
                         f'vehicle.{k}', nf) for k in VEHICLE_KEYS}
        complete = [1.0 if (r.get('recorder') or {}).get('missing') == '0' else 0.0
                    for r in mine]
        entry['recordings_complete'] = {'complete': int(sum(complete)), 'runs': len(mine),
                                        'failed_runs': failed_processes}
        judged = [r for r in mine if r.get('stale_fraction') is not None]
        if judged:
            worst_run = max(judged, key=lambda r: r['stale_fraction'])
            entry['worst_run_longest_stall'] = {
                'repeat': worst_run.get('repeat'), 'stale_fraction': worst_run['stale_fraction'],
                **(worst_run.get('longest_stall') or {'cause': 'not measured'})}
        entry['variant'] = variant
        out[name] = entry
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='run_all', description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('results/bench'))
    parser.add_argument('--repeats', type=int, default=None,
                        help='repeats of each case (default 3, 1 with --quick)')
    parser.add_argument('--vehicle-repeats', type=int, default=10,
                        help='runs of each vehicle-layout variant (default 10, 2 with --quick)')
    parser.add_argument('--realtime-s', type=float, default=5.0)
    parser.add_argument('--lockstep-s', type=float, default=5.0)
    parser.add_argument('--quick', action='store_true',
                        help='smoke run: 1 repeat (unless --repeats), 2 s graph cases, a small '
                        'GWO, a tenth of the inverse-model calls')
    parser.add_argument('--skip', default='', help='comma-separated: ' + ', '.join(STAGES))
    parser.add_argument('--soak-s', type=float, default=None,
                        help='length of the soak case (default 600 s, 120 s with --quick)')
    progress.add_argument(parser)
    args = parser.parse_args(argv)
    if args.quick:
        args.repeats = 1 if args.repeats is None else args.repeats
        args.realtime_s, args.lockstep_s = 2.0, 2.0
        args.vehicle_repeats = min(args.vehicle_repeats, 2)
    args.repeats = 3 if args.repeats is None else args.repeats
    skip = {s.strip() for s in args.skip.split(',') if s.strip()}
    unknown = skip - set(STAGES)
    if unknown or args.repeats < 1 or args.vehicle_repeats < 1:
        parser.error(f'bad --skip {sorted(unknown)} (choose from {", ".join(STAGES)}), '
                     f'--repeats {args.repeats} or --vehicle-repeats {args.vehicle_repeats}')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    out: Path = args.out
    raw = out / 'raw'
    raw.mkdir(parents=True, exist_ok=True)
    t_start = time.monotonic()
    figures: dict[str, Any] = {'machine': machine()}
    domains = bench_domains()
    domain = itertools.cycle(domains)
    stages = Stages()
    runs: dict[str, list[dict]] = {name: [] for name in STAGES}

    def stage(what: str, r: int | None, script: list[str], timeout_s: float) -> None:
        """Run one benchmark process; ``{domain}`` in ``script`` is its ROS domain id."""
        tag = what if r is None else f'{what}_{r}'
        d = next(domain)
        # bench_bridge_loaded writes DIR/loaded.json; the others the file they are given
        out_arg, result = ((raw / tag, raw / tag / 'loaded.json') if what == 'vehicle'
                           else (raw / f'{tag}.json', raw / f'{tag}.json'))
        script = [str(d) if a == '{domain}' else a for a in script]
        got = stages.run(what, r, script + ['--out', str(out_arg)], d, raw / f'{tag}.log',
                         result, timeout_s)
        if got is not None:
            runs[what].append(got)
        shown.update(1)

    per_repeat = sum(n for name, n in (('full_vehicle', 1), ('graph', 3), ('inverse', 1),
                                       ('gwo', 1)) if name not in skip)
    shown = Progress('run_all', 'benchmarks', args.repeats * per_repeat
                     + sum(name not in skip for name in ('vehicle', 'headroom', 'soak')),
                     'processes',
                     enabled=not args.no_progress)

    py = [sys.executable]
    with shown, tempfile.TemporaryDirectory(prefix='mrsus_bench_') as tmp:
        weights_dir = None
        weights_note = 'shipped Elman and BP weights'
        if {'gwo', 'inverse'} - skip and not _shipped_weights():
            shown.stage('no shipped inverse-model weights: training quick stand-ins')
            weights_dir = _train_weights(Path(tmp), raw / 'train_inverse.log')
            weights_note = 'stand-in weights (train_inverse --epochs 3 --duration-s 5)'
        lengths = ['--realtime-s', str(args.realtime_s), '--lockstep-s', str(args.lockstep_s)]
        for r in range(args.repeats):
            n = f'[{r + 1}/{args.repeats}]'
            if 'full_vehicle' not in skip:
                shown.stage(f'{n} full vehicle, composed: realtime 1 kHz and lockstep, '
                            'passive and modal')
                stage('full_vehicle', r, py + [str(HERE / 'bench_full_vehicle.py'), *lengths,
                                               '--domain-id', '{domain}'], 900)
            if 'graph' not in skip:
                shown.stage(f'{n} graph: realtime and lockstep, 1 and 3 processes, MCAP')
                stage('graph', r, py + [str(HERE / 'bench_graph.py'), *lengths,
                                        '--domain-id', '{domain}'], 1800)
                shown.stage(f"{n} graph: the live view's cost at 1 kHz")
                stage('live', r, py + [str(HERE / 'bench_graph.py'), '--live-view',
                                       '--realtime-s', str(args.realtime_s), '--domain-id',
                                       '{domain}'], 900)
                shown.stage(f'{n} graph: one bare DDS hop between two processes')
                stage('dds_hop', r, py + [str(HERE / 'bench_dds_hop.py'), '--repeats', '1'],
                      300)
            if 'inverse' not in skip:
                shown.stage(f'{n} inverse-model run time')
                calls = ['--calls', '2000', '--batch-calls', '300', '--repeats', '3'] \
                    if args.quick else []
                stage('inverse', r, _weights_wrapper(weights_dir, HERE / 'bench_inverse.py')
                      + calls, 1800)
            if 'gwo' not in skip:
                shown.stage(f'{n} GWO full tuning (about a minute)')
                extra = (['--population', '10', '--iterations', '20', '--skfuzzy-steps', '100']
                         if args.quick else [])
                stage('gwo', r, _weights_wrapper(weights_dir, HERE / 'bench_gwo.py') + extra,
                      3600)
        if 'vehicle' not in skip:
            shown.stage(f'vehicle layout under load: {args.vehicle_repeats} runs of each of '
                        f'{", ".join(VEHICLE_VARIANTS)}')
            stage('vehicle', None, py + [
                str(HERE / 'bench_bridge_loaded.py'), '--repeats', str(args.vehicle_repeats),
                '--variants', ','.join(VEHICLE_VARIANTS.values()), '--duration',
                str(args.realtime_s), '--domain-id', '{domain}'],
                len(VEHICLE_VARIANTS) * args.vehicle_repeats * (args.realtime_s + 120.0))
        if 'headroom' not in skip:
            shown.stage("recorder headroom: the contract's topics at rising rates, one core "
                        'kept busy')
            rates = ['--rates', '1000,3000', '--duration', '2'] if args.quick else []
            stage('headroom', None, py + [str(HERE / 'bench_recorder_headroom.py'), *rates,
                                          '--domain-id', '{domain}'], 900)
        if 'soak' not in skip:
            soak_s = args.soak_s or (120.0 if args.quick else 600.0)
            shown.stage(f'soak: the 3-process layout at 1 kHz for {soak_s:g} s')
            stage('soak', None, py + [str(HERE / 'bench_soak.py'), '--duration-s', str(soak_s),
                                      '--domain-id', '{domain}'], soak_s + 600)

    figures.update(aggregate(runs, stages.failed))
    if stages.failures:
        figures['failures'] = stages.failures
    figures['machine']['load_average_end'] = [round(x, 2) for x in os.getloadavg()]
    figures['settings'] = {'repeats': args.repeats, 'vehicle_repeats': args.vehicle_repeats,
                           'realtime_s': args.realtime_s, 'lockstep_s': args.lockstep_s,
                           'quick': args.quick, 'skipped': sorted(skip),
                           'weights': weights_note,
                           'statistic': 'the worst run, min, median and max beside it',
                           'domain_ids': f'{domains}, one per benchmark run in turn',
                           'bench_wall_s': round(time.monotonic() - t_start, 1)}
    figures['goals'] = goals(figures)
    path = out / 'bench.json'
    path.write_text(json.dumps(figures, indent=1) + '\n')
    print()
    print(table(figures))
    print(f'\nrun_all: wrote {path} ({args.repeats} repeat(s), '
          f'{figures["settings"]["bench_wall_s"]:.0f} s, {len(stages.failures)} failed '
          'benchmark process(es))')
    return 1 if stages.failures else 0


if __name__ == '__main__':
    sys.exit(main())
