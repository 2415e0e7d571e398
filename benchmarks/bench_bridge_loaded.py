# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: the bridge's realtime loop on a busy machine: the serial line, the recorder, the layout.

``python benchmarks/bench_bridge_loaded.py [--repeats 3] [--duration 5] [--out results/bridge]``

The layout of ``run_graph --plant bridge --mode realtime --realtime-priority 50 --lock-memory
--cpu-dma-latency-us 0`` (virtual ECU, bridge, controller and inverse in their own
processes, fuzzy law, 1 kHz; the recorder in its own process at ``nice`` -10, run_graph's
default with those options) with both cores kept busy by two CPU-bound processes at normal
priority (``bench_graph.CpuLoad``, started and stopped here), in these variants, interleaved
(the host's speed drifts):

``recorder``             as run_graph runs it: slcan on the ECU's pseudo-terminal
``recorder_tcp``         slcan on a loopback TCP port instead (``--ecu-line tcp``)
``recorder_tcp_nice0``   the same with the recorder at nice 0 (as before ``--recorder-nice``)
``composed_tcp``         TCP, bridge + controller + inverse in one ``mrsus_container``
``composed_all_tcp``     TCP, the recorder in that container too (no DDS on the loop at all)
``no_recorder_tcp``      TCP, no recorder at all

Per run: the bridge's final report (its ``stats_file``: steps, rate, stale fraction, round
trip p50/p99/max, fail-safe steps, those before the first command), the CPU of the loop's
processes (bridge, controller, inverse, or their container: ``cpu_cores``,
``cpu_us_per_step``) and of every graph process (the recorder and the virtual ECU too:
``..._all``), the burners left out; the longest stall (``longest_stall``: the longest
interval between two steps, when it ended, and which threads ran and which waited for a
CPU in it, :mod:`sched_probe`); for the recorded variants the recorder's received and
missing counts. A run that fails is kept, with why (``graph``). Writes ``OUT/loaded.json``
(every run, and a summary per variant with its worst run); prints one line per run.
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

from bench_graph import CpuLoad, CpuWindow, is_burner, RT_OPTIONS  # noqa: E402
from sched_probe import SchedProbe, stall_cause  # noqa: E402

#: Statistics the bridge's final report gives per run (its ``stats_file``).
REPORT_KEYS = ('steps', 'achieved_rate_hz', 'stale_fraction', 'rtt_p50_ms', 'rtt_p99_ms',
               'rtt_max_ms', 'fallback', 'startup_fallback', 'step_gap_max_ms',
               'step_gap_max_at_s', 'rtt_max_at_s')
#: Processes off the loop's path: the recorder and the ECU (the hardware's stand-in).
_OFF_LOOP = ('recorder_node', 'virtual_ecu')


def _on_loop(cmdline: list[str]) -> bool:
    if is_burner(cmdline):
        return False
    if any('mrsus_container' in arg for arg in cmdline[:2]):
        return True  # the loop's nodes, whoever else it holds (a recorder composed with them)
    return not any(name in arg for arg in cmdline[:3] for name in _OFF_LOOP)

#: variant -> (recorder, ECU line, recorder niceness, processes composed)
VARIANTS = {
    'recorder': (True, 'pty', None, ()),
    'recorder_tcp': (True, 'tcp', None, ()),
    'recorder_tcp_nice0': (True, 'tcp', 0, ()),
    'composed_tcp': (True, 'tcp', None, ('bridge_node', 'controller_node', 'inverse_node')),
    'composed_all_tcp': (True, 'tcp', None, ('bridge_node', 'controller_node', 'inverse_node',
                                             'recorder_node')),
    'no_recorder_tcp': (False, 'tcp', None, ()),
}
_FINAL = re.compile(r'realtime: (\d+) steps, stale (\d+), fallback (\d+)')


def run_case(variant: str, duration_s: float, domain: int, work: Path) -> dict:
    """Run one variant under load; return the bridge's and the recorder's figures."""
    from mr_suspension_control.graph.bridge import run_separate_bridge
    from mr_suspension_control.graph.in_process import GraphConfig
    from mr_suspension_control.recording.mcap_run import load_run, read_summary, RECORDER_METADATA
    from mr_suspension_control.graph.separate import RECORDER_NICE
    recorded, line, nice, compose = VARIANTS[variant]
    nice = RECORDER_NICE if nice is None else nice
    record = work / variant / f'{variant}.mcap' if recorded else None
    logs = work / 'logs' / variant
    stats = logs / 'bridge_stats.json'
    cfg = GraphConfig(law='fuzzy', mode='realtime', duration_s=duration_s, loop_rate_hz=1000.0,
                      record=None if record is None else str(record), overwrite=True,
                      command_timeout_ms=20.0, realtime=dict(RT_OPTIONS), compose=compose,
                      recorder_realtime={'nice': nice} if nice else {},
                      extra={'bridge_node': {'stats_file': str(stats), 'overwrite': True}})
    out: dict = {'variant': variant, 'ecu_line': line, 'compose': list(compose),
                 'recorder_nice': nice if recorded else None}

    def started() -> bool:
        return any('peers matched; running' in log.read_text(errors='replace')
                   for log in logs.glob('*.log'))

    # CPU of the loop's processes (bridge, controller, inverse; container) and of all the
    # graph's (the recorder and the virtual ECU too), the burners left out of both.
    span = max(0.2, duration_s - 1.0)
    loop_cpu = CpuWindow(started, span, children=True, select=_on_loop)
    all_cpu = CpuWindow(started, span, children=True, select=lambda c: not is_burner(c))
    probe = SchedProbe()
    with CpuLoad(2, duration_s + 40.0) as load:
        loop_cpu.start()
        all_cpu.start()
        probe.start()
        try:
            run_separate_bridge(cfg, domain, logs, timeout_s=120.0, ecu_line=line)
            out['graph'] = 'ok'
        except (RuntimeError, TimeoutError) as exc:  # a recorder that lost messages fails
            out['graph'] = ' '.join(str(exc).split())[:300]
        finally:
            for window in (loop_cpu, all_cpu, probe):
                window.stop.set()
                window.join(2)
    out['loop_load'] = load.describe()
    if stats.is_file():
        report = json.loads(stats.read_text())
        out.update({k: report.get(k) for k in REPORT_KEYS})
        out['longest_stall'] = longest_stall(report, probe)
    else:  # no report (the bridge failed): its final log line, if any
        text = ''.join(log.read_text(errors='replace') for log in sorted(logs.glob('*.log')))
        found = _FINAL.findall(text)
        if found:
            steps, stale, fallback = (int(x) for x in found[-1])
            out.update(steps=steps, fallback=fallback,
                       stale_fraction=stale / steps if steps else None)
    out['probe_cpu_s'] = round(probe.cpu_s, 3)  # the stall probe's own, in this process
    out['cpu_cores'] = loop_cpu.cores
    out['cpu_cores_all'] = all_cpu.cores
    rate = out.get('achieved_rate_hz') or cfg.loop_rate_hz
    out['cpu_us_per_step'] = None if loop_cpu.cores is None else 1e6 * loop_cpu.cores / rate
    out['cpu_us_per_step_all'] = (None if all_cpu.cores is None
                                  else 1e6 * all_cpu.cores / rate)
    if record is not None and record.is_file():
        meta = read_summary(record)['metadata'].get(RECORDER_METADATA, {})
        out['recorder'] = {k: meta.get(k) for k in ('received', 'missing')}
        if out.get('rtt_p99_ms') is None:
            try:
                out['rtt_p99_ms'] = load_run(record).loop().get('rtt_p99_ms')
            except Exception:  # noqa: BLE001 - a recording without the final report
                out['rtt_p99_ms'] = None
    return out


def longest_stall(report: dict, probe: SchedProbe) -> dict:
    """The run's longest interval between two steps, when it ended and what ran in it."""
    gap_ms, at_s = report.get('step_gap_max_ms'), report.get('step_gap_max_at_s')
    start = report.get('loop_start_monotonic_ns')
    out = {'ms': gap_ms, 'at_s': at_s}
    if start is None or gap_ms is None or at_s is None or gap_ms != gap_ms or at_s != at_s:
        return {**out, 'cause': 'not reported'}
    end = int(start + at_s * 1e9)
    return {**out, **stall_cause(probe, end - int(gap_ms * 1e6), end)}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog='bench_bridge_loaded',
                                     description=__doc__.split('\n')[1])
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--variants', default=','.join(VARIANTS),
                        help=f'comma-separated, of {", ".join(VARIANTS)}')
    parser.add_argument('--duration', type=float, default=5.0, help='s per run')
    parser.add_argument('--out', type=Path, default=Path('results/bridge'))
    parser.add_argument('--domain-id', type=int, default=None)
    args = parser.parse_args(argv)
    if args.repeats < 1 or not args.duration > 0:
        parser.error('--repeats must be >= 1 and --duration > 0')
    variants = [v.strip() for v in args.variants.split(',') if v.strip()]
    unknown = [v for v in variants if v not in VARIANTS]
    if unknown or not variants:
        parser.error(f'unknown variant(s) {unknown}; choose from {", ".join(VARIANTS)}')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    domain = args.domain_id if args.domain_id is not None else int(
        os.environ.get('ROS_DOMAIN_ID', '42'))
    runs: list[dict] = []
    t0 = time.monotonic()
    with tempfile.TemporaryDirectory(prefix='mrsus_bridge_loaded_') as tmp:
        for r in range(args.repeats):
            for variant in variants:  # interleaved: the host's speed drifts
                run = run_case(variant, args.duration, domain, Path(tmp) / str(r))
                run['repeat'] = r
                runs.append(run)
                print(json.dumps(run), flush=True)
    summary = {}
    for variant in variants:
        got = [r for r in runs if r['variant'] == variant and r.get('stale_fraction') is not None]
        stale = sorted(100 * r['stale_fraction'] for r in got)
        summary[variant] = {
            'stale_percent': [round(x, 2) for x in stale],
            'stale_percent_median': round(stale[len(stale) // 2], 2) if stale else None,
            'stale_percent_worst': round(stale[-1], 2) if stale else None,
            'recordings_complete': sum(1 for r in got if (r.get('recorder') or {}).get('missing')
                                       == '0'),
            'runs_ok': sum(1 for r in runs if r['variant'] == variant and r['graph'] == 'ok'),
            'runs': sum(1 for r in runs if r['variant'] == variant)}
    out = {'law': 'fuzzy', 'rate_hz': 1000.0, 'duration_s': args.duration,
           'realtime_options': RT_OPTIONS, 'load': 'two CPU-bound processes, normal priority',
           'summary': summary, 'runs': runs, 'wall_s': time.monotonic() - t0}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / 'loaded.json').write_text(json.dumps(out, indent=1) + '\n')
    for variant, row in summary.items():
        print(f"{variant:20s} stale {', '.join(f'{x:.2f} %' for x in row['stale_percent'])}; "
              f"runs ok {row['runs_ok']}/{row['runs']}")
    return out


if __name__ == '__main__':
    main()
