# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: the bridge's realtime loop on a busy machine, and what the recorder has to do with it.

``python benchmarks/bench_bridge_loaded.py [--repeats 2] [--duration 5] [--out results/bridge]``

The layout of ``run_graph --plant bridge --mode realtime --realtime-priority 50 --lock-memory
--cpu-dma-latency-us 0`` (virtual ECU, bridge, controller and inverse in their own
processes, fuzzy law, 1 kHz) with both cores kept busy by two CPU-bound processes at normal
priority (``bench_graph.CpuLoad``, started and stopped here), in three variants, interleaved:

``recorder``      as run_graph runs it, the recorder in its own process (normal priority)
``no_recorder``   no recorder at all
``recorder_tcp``  as the first, slcan on a loopback TCP port instead of the pseudo-terminal

Per run: the bridge's steps, stale commands and fail-safe fallbacks (its final log line), and
for the recorded variants the recorder's received and missing counts and the round trip p99
from the recording. Writes ``OUT/loaded.json``; prints one line per run.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import re
import sys
import tempfile
import time

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_graph import CpuLoad, RT_OPTIONS  # noqa: E402

VARIANTS = ('recorder', 'no_recorder', 'recorder_tcp')
_FINAL = re.compile(r'realtime: (\d+) steps, stale (\d+), fallback (\d+)')


def run_case(variant: str, duration_s: float, domain: int, work: Path) -> dict:
    """Run one variant under load; return the bridge's and the recorder's figures."""
    from mr_suspension_control.bridge_graph import run_separate_bridge
    from mr_suspension_control.graph import GraphConfig
    from mr_suspension_control.recording import load_run, read_summary, RECORDER_METADATA
    record = None if variant == 'no_recorder' else work / variant / f'{variant}.mcap'
    cfg = GraphConfig(law='fuzzy', mode='realtime', duration_s=duration_s, loop_rate_hz=1000.0,
                      record=None if record is None else str(record), overwrite=True,
                      command_timeout_ms=20.0, realtime=dict(RT_OPTIONS))
    logs = work / 'logs' / variant
    out: dict = {'variant': variant}
    with CpuLoad(2, duration_s + 40.0) as load:
        try:
            run_separate_bridge(cfg, domain, logs, timeout_s=120.0,
                                ecu_line='tcp' if variant.endswith('_tcp') else 'pty')
            out['graph'] = 'ok'
        except (RuntimeError, TimeoutError) as exc:  # a recorder that lost messages fails
            out['graph'] = ' '.join(str(exc).split())[:300]
    out['loop_load'] = load.describe()
    log = logs / 'fuzzy_bridge_node.log'
    found = _FINAL.findall(log.read_text(errors='replace')) if log.is_file() else []
    if found:
        steps, stale, fallback = (int(x) for x in found[-1])
        out.update(steps=steps, stale=stale, fallback=fallback,
                   stale_fraction=stale / steps if steps else None)
    if record is not None and record.is_file():
        meta = read_summary(record)['metadata'].get(RECORDER_METADATA, {})
        out['recorder'] = {k: meta.get(k) for k in ('received', 'missing')}
        try:
            out['rtt_p99_ms'] = load_run(record).loop().get('rtt_p99_ms')
        except Exception:  # noqa: BLE001 - a recording without the final report
            out['rtt_p99_ms'] = None
    return out


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog='bench_bridge_loaded',
                                     description=__doc__.split('\n')[1])
    parser.add_argument('--repeats', type=int, default=2)
    parser.add_argument('--duration', type=float, default=5.0, help='s per run')
    parser.add_argument('--out', type=Path, default=Path('results/bridge'))
    parser.add_argument('--domain-id', type=int, default=None)
    args = parser.parse_args(argv)
    if args.repeats < 1 or not args.duration > 0:
        parser.error('--repeats must be >= 1 and --duration > 0')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    domain = args.domain_id if args.domain_id is not None else int(
        os.environ.get('ROS_DOMAIN_ID', '42'))
    runs: list[dict] = []
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix='mrsus_bridge_loaded_') as tmp:
        for r in range(args.repeats):
            for variant in VARIANTS:  # interleaved: the host's speed drifts
                run = run_case(variant, args.duration, domain, Path(tmp) / str(r))
                run['repeat'] = r
                runs.append(run)
                print(json.dumps(run), flush=True)
    out = {'law': 'fuzzy', 'rate_hz': 1000.0, 'duration_s': args.duration,
           'realtime_options': RT_OPTIONS, 'load': 'two CPU-bound processes, normal priority',
           'runs': runs, 'wall_s': time.monotonic() - t0}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / 'loaded.json').write_text(json.dumps(out, indent=1) + '\n')
    for variant in VARIANTS:
        got = [f"{100 * r['stale_fraction']:.2f} %" for r in runs
               if r['variant'] == variant and r.get('stale_fraction') is not None]
        print(f'{variant:24s} stale {", ".join(got)}')
    return out


if __name__ == '__main__':
    main()
