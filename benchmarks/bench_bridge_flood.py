# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: a flood of foreign-id frames on the bridge's line, the loop at 1 kHz.

``python benchmarks/bench_bridge_flood.py [--repeats 3] [--flood-hz 20000] [--out results/bridge]``

The vehicle layout (virtual ECU over TCP, bridge + controller + inverse in one
``mrsus_container``, the recorder beside it, fuzzy law, 1 kHz, realtime options on) for
``--duration`` s; from 2 s of samples for 2 s the ECU's line also carries ``--flood-hz``
frames a second of an id no DBC of the project has (``virtual_ecu --flood-hz``: another
device on the bus). Per run, from the recording and the bridge's final report: the
samples recorded in the second before, the flood's two seconds and the second after (of
1000 a second; a recorder that fell behind lowers them too), those answered with a command, the foreign frames the
bridge counted, the frames it dropped over the rate, its worst diagnostics level and
its stale fraction. The red-team figure before the plant-role rework: 359 of 1000 samples
in the flood's first second. Writes ``OUT/flood.json`` (every run).
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import sys
import tempfile
import time

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_graph import RT_OPTIONS  # noqa: E402

FLOOD_AT_S = 2.0
FLOOD_FOR_S = 2.0
COMPOSE = ('bridge_node', 'controller_node', 'inverse_node')


def run_case(flood_hz: float, duration_s: float, domain: int, work: Path) -> dict:
    """Run the vehicle layout with a flood; return its figures."""
    import numpy as np

    from mr_suspension_control.graph.bridge import run_separate_bridge
    from mr_suspension_control.graph.in_process import GraphConfig
    from mr_suspension_control.recording.mcap_run import load_run
    record = work / 'run' / 'run.mcap'
    stats = work / 'bridge_stats.json'
    cfg = GraphConfig(law='fuzzy', mode='realtime', duration_s=duration_s, loop_rate_hz=1000.0,
                      record=str(record), overwrite=True, command_timeout_ms=20.0,
                      realtime=dict(RT_OPTIONS), compose=COMPOSE,
                      extra={'bridge_node': {'stats_file': str(stats), 'overwrite': True},
                             'virtual_ecu': {'flood_hz': flood_hz, 'flood_at': FLOOD_AT_S,
                                             'flood_for': FLOOD_FOR_S}})
    out: dict = {'flood_hz': flood_hz}
    try:
        run_separate_bridge(cfg, domain, work / 'logs', timeout_s=120.0, ecu_line='tcp')
        out['graph'] = 'ok'
    except (RuntimeError, TimeoutError) as exc:
        out['graph'] = ' '.join(str(exc).split())[:300]
    if stats.is_file():
        report = json.loads(stats.read_text())
        out.update({k: report.get(k) for k in ('steps', 'achieved_rate_hz', 'stale_fraction',
                                               'fallback', 'startup_fallback', 'worst_level')})
        out['bridge'] = {k: report.get(f'bridge.{k}') for k in (
            'frames_rx', 'unknown_id', 'overrun', 'dropped', 'bus_errors')}
    if record.is_file():
        run = load_run(record)
        t = (run.stamp_ns - run.stamp_ns[0]) * 1e-9
        windows = {'before': (FLOOD_AT_S - 1.0, FLOOD_AT_S),
                   'flood_first_s': (FLOOD_AT_S, FLOOD_AT_S + 1.0),
                   'flood_second_s': (FLOOD_AT_S + 1.0, FLOOD_AT_S + FLOOD_FOR_S),
                   'after': (FLOOD_AT_S + FLOOD_FOR_S, FLOOD_AT_S + FLOOD_FOR_S + 1.0)}
        out['samples'] = {}
        for name, (lo, hi) in windows.items():
            inside = (t >= lo) & (t < hi)
            out['samples'][name] = {'published': int(inside.sum()),
                                    'answered': int((inside & ~np.isnan(run.current)).sum())}
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog='bench_bridge_flood',
                                     description=__doc__.split('\n')[1])
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--flood-hz', type=float, default=20000.0)
    parser.add_argument('--duration', type=float, default=6.0, help='s of samples per run')
    parser.add_argument('--out', type=Path, default=Path('results/bridge'))
    parser.add_argument('--domain-id', type=int, default=None)
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.duration < FLOOD_AT_S + FLOOD_FOR_S + 1.0:
        parser.error(f'--repeats must be >= 1 and --duration >= '
                     f'{FLOOD_AT_S + FLOOD_FOR_S + 1.0:g} s')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    domain = args.domain_id if args.domain_id is not None else int(
        os.environ.get('ROS_DOMAIN_ID', '42'))
    runs = []
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix='mrsus_bridge_flood_') as tmp:
        for r in range(args.repeats):
            run = run_case(args.flood_hz, args.duration, domain, Path(tmp) / str(r))
            run['repeat'] = r
            runs.append(run)
            print(json.dumps(run), flush=True)
    flooded = [min(r['samples'][w]['published'] for w in ('flood_first_s', 'flood_second_s'))
               for r in runs if 'samples' in r]
    out = {'law': 'fuzzy', 'rate_hz': 1000.0, 'layout': 'vehicle: ' + ', '.join(COMPOSE)
           + ' in one container, recorder beside, ECU over TCP',
           'flood': {'hz': args.flood_hz, 'at_s': FLOOD_AT_S, 'for_s': FLOOD_FOR_S,
                     'id': '0x7FF'},
           'realtime_options': RT_OPTIONS, 'duration_s': args.duration, 'runs': runs,
           'worst_flood_second_samples': min(flooded) if flooded else None,
           'wall_s': round(time.monotonic() - t0, 1)}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / 'flood.json').write_text(json.dumps(out, indent=1) + '\n')
    print(f"worst flooded second: {out['worst_flood_second_samples']} of 1000 samples "
          f"published ({len(runs)} runs); wrote {args.out / 'flood.json'}")
    return out


if __name__ == '__main__':
    main()
