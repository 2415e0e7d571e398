"""Benchmark: the ROS 2 graph's loop - realtime and lockstep, one process and three - and MCAP writes.

Cases (each prints a row; all go to the JSON file ``--out``):

* realtime, one process, 1 kHz: plant, controller, inverse on one EventsExecutor
  (the force path state -> request -> current -> plant, law fuzzy);
* realtime, three processes (the console scripts), 500 Hz and 1 kHz;
* lockstep steps/s, one process and three processes (and one process with the recorder);
* MCAP writes per second (raw CDR into :class:`McapWriter`, zstd chunks).

Goals from the issue (not test thresholds): 1 kHz in one process stale <= 1 % and
round-trip p99 <= 1 ms; three processes at 500 Hz stale <= 1 %; lockstep in one
process >= 10 000 steps/s. The machine is shared: the load average at the start and
end is recorded with the figures.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _load() -> list[float]:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return []


def _weights(directory: Path) -> tuple[str, str]:
    """('' , 'shipped') if the shipped Elman weights exist, else a random Elman file of the
    same format (same cost per call) and 'random test weights'."""
    sys.path.insert(0, str(HERE.parent / 'tests'))
    from test_graph_support import has_shipped_weights, write_test_weights
    if has_shipped_weights():
        return '', 'shipped Elman weights'
    return write_test_weights(directory), 'random Elman weights (none shipped yet)'


def in_process(cfg) -> dict:
    from mr_suspension_control.graph import run_in_process
    result = run_in_process(cfg, timeout_s=600)
    out = dict(result.plant)
    out['wall_s'] = result.wall_s
    if result.recorder:
        out['recorder_received'] = result.recorder['received']
        out['recorder_written'] = result.recorder['written']
    return out


def separate(cfg, domain: int, work: Path) -> dict:
    from mr_suspension_control.run_graph import run_separate
    stats = work / f'{cfg.mode}_{int(cfg.loop_rate_hz)}.json'
    cfg = replace(cfg, extra={'plant_node': {'stats_file': str(stats)}})
    t0 = time.monotonic()
    run_separate(cfg, domain, work / 'logs', timeout_s=600)
    out = json.loads(stats.read_text())
    out['wall_s'] = time.monotonic() - t0
    return out


def mcap_rate(n: int = 200_000) -> dict:
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.serialization import serialize_message

    from mr_suspension_control.recording import McapWriter
    msg = Vector3Stamped()
    msg.vector.x, msg.vector.y, msg.vector.z = 0.001, -0.02, 150.0
    data = serialize_message(msg)
    with tempfile.TemporaryDirectory() as tmp:
        writer = McapWriter(Path(tmp) / 'bench.mcap')
        channel = writer.add_channel('/damper/state', 'geometry_msgs/msg/Vector3Stamped')
        t0 = time.perf_counter()
        for i in range(n):
            writer.write(channel, data, i)
        writer.close()
        dt = time.perf_counter() - t0
        size = (Path(tmp) / 'bench.mcap').stat().st_size
    return {'messages': n, 'seconds': dt, 'messages_per_s': n / dt, 'bytes': size}


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', default='results/bench_graph.json')
    parser.add_argument('--realtime-s', type=float, default=5.0,
                        help='simulated (= wall) seconds of each realtime case')
    parser.add_argument('--lockstep-s', type=float, default=5.0,
                        help='simulated seconds of each lockstep case')
    parser.add_argument('--domain-id', type=int, default=None)
    parser.add_argument('--skip-processes', action='store_true')
    args = parser.parse_args(argv)

    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    domain = args.domain_id if args.domain_id is not None else int(
        os.environ.get('ROS_DOMAIN_ID', '42'))
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    from mr_suspension_control.graph import GraphConfig

    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        weights, source = _weights(work)
        figures: dict = {'machine': {'cpus': os.cpu_count(), 'python': platform.python_version(),
                                     'load_start': _load()},
                         'law': 'fuzzy', 'inverse': source, 'cases': {}}
        cases = figures['cases']
        rt = GraphConfig(law='fuzzy', mode='realtime', duration_s=args.realtime_s, settle_s=0.2,
                         command_timeout_ms=20.0, weights=weights or None)
        ls = GraphConfig(law='fuzzy', mode='lockstep', duration_s=args.lockstep_s, settle_s=0.2,
                         weights=weights or None)
        print('realtime, 1 process, 1000 Hz ...', flush=True)
        cases['realtime_1proc_1000Hz'] = in_process(replace(rt, loop_rate_hz=1000.0))
        print('lockstep, 1 process ...', flush=True)
        cases['lockstep_1proc'] = in_process(ls)
        print('lockstep, 1 process, with the recorder ...', flush=True)
        cases['lockstep_1proc_recorded'] = in_process(replace(ls, record=str(work / 'ls.mcap')))
        print('lockstep, 1 process, passive law (no inverse; messaging cost only) ...',
              flush=True)
        cases['lockstep_1proc_passive'] = in_process(replace(ls, law='passive',
                                                             with_inverse=False))
        if not args.skip_processes:
            for rate in (500.0, 1000.0):
                print(f'realtime, 3 processes, {rate:g} Hz ...', flush=True)
                cases[f'realtime_3proc_{int(rate)}Hz'] = separate(
                    replace(rt, loop_rate_hz=rate), domain, work)
            print('lockstep, 3 processes ...', flush=True)
            cases['lockstep_3proc'] = separate(ls, domain, work)
    print('MCAP writes ...', flush=True)
    figures['mcap_write'] = mcap_rate()
    figures['machine']['load_end'] = _load()

    print()
    print(f"{'case':34s} {'rate (Hz | steps/s)':>20s} {'RTT p50':>8s} {'p99':>8s} "
          f"{'max':>8s} {'stale %':>8s} {'fallback':>9s}")
    for name, f in cases.items():
        print(f"{name:34s} {f['achieved_rate_hz']:20.0f} {f['rtt_p50_ms']:8.3f} "
              f"{f['rtt_p99_ms']:8.3f} {f['rtt_max_ms']:8.2f} {100 * f['stale_fraction']:8.2f} "
              f"{f['fallback']:9d}")
    m = figures['mcap_write']
    print(f"MCAP write: {m['messages_per_s']:.0f} messages/s ({m['messages']} Vector3Stamped, "
          f"{m['bytes'] / 1e6:.1f} MB zstd)")
    print(f"load average: start {figures['machine']['load_start']}, end "
          f"{figures['machine']['load_end']} on {figures['machine']['cpus']} CPUs")
    goals = {
        'realtime_1proc_1000Hz stale <= 1 %': cases['realtime_1proc_1000Hz']['stale_fraction']
        <= 0.01,
        'realtime_1proc_1000Hz RTT p99 <= 1 ms': cases['realtime_1proc_1000Hz']['rtt_p99_ms']
        <= 1.0,
        'lockstep_1proc >= 10000 steps/s': cases['lockstep_1proc']['achieved_rate_hz'] >= 1e4,
    }
    if 'realtime_3proc_500Hz' in cases:
        goals['realtime_3proc_500Hz stale <= 1 %'] = (
            cases['realtime_3proc_500Hz']['stale_fraction'] <= 0.01)
    figures['goals_met'] = goals
    for goal, met in goals.items():
        print(f"  goal {goal}: {'met' if met else 'NOT met'}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(figures, indent=1, default=float) + '\n')
    print(f'wrote {out}')
    return figures


if __name__ == '__main__':
    main()
