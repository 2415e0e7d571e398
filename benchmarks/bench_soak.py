"""Benchmark: soak, the ``run_graph --mode realtime`` layout at 1 kHz for minutes.

``python benchmarks/bench_soak.py --out FILE [--duration-s 600] [--domain-id N]``
(``make bench`` runs it once: 600 s, or 120 s with ``QUICK=1``).

Case ``soak_realtime_1khz``: plant, controller and inverse as three processes (the console
scripts, law fuzzy, realtime options on and falling back with a warning where refused) plus
the recorder, for ``--duration-s``. A thread samples the resident memory (``VmRSS``) of every
node process every ``--sample-s`` seconds. What it shows, to prove nothing leaks:

* ``rss.<node>``: resident memory after the warm-up (``--warmup-s``: compiled kernels,
  DDS discovery and the first history buffers are in by then), at the loop's end, their
  difference ``growth_MB`` and the least-squares slope over the samples after the warm-up
  (``slope_MB_per_min``); the goal is ``growth_MB`` <= 5 for each node; what the node
  held after the loop (final report, exit) is ``after_loop_MB``, and ``series`` every
  sample;
* the loop: stale fraction, achieved rate, round-trip p99, fail-safe steps;
* the recorder: messages received, written and missing (received = written is the goal;
  ``missing`` is 0 when every message the plant published arrived).

Nothing leaves the loopback (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, the domain id
given); the run is bounded by ``--duration-s`` and stops by itself.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import sys
import tempfile
import threading
import time

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_graph import _children, _load, RT_OPTIONS, separate  # noqa: E402

NODES = ('plant_node', 'controller_node', 'inverse_node', 'recorder_node')
#: The issue's goal: no node's resident memory grows by more than this over the soak (MB).
RSS_GROWTH_GOAL_MB = 5.0


def rss_mb(pid: int) -> float | None:
    """Resident memory of a process (MB), None if it is gone."""
    try:
        with open(f'/proc/{pid}/status') as f:
            for line in f:
                if line.startswith('VmRSS:'):
                    return int(line.split()[1]) / 1024.0
    except (OSError, ValueError, IndexError):
        return None
    return None


def node_of(pid: int) -> str | None:
    """Which node a child process runs (from its command line), or None."""
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as f:
            words = f.read().split(b'\0')
    except OSError:
        return None
    for word in words:
        name = os.path.basename(word.decode(errors='replace'))
        if name in NODES:
            return name
    return None


class RssSampler(threading.Thread):
    """Sample the resident memory of the node processes until stopped."""

    def __init__(self, started, period_s: float) -> None:
        super().__init__(daemon=True)
        self.started_fn, self.period_s = started, period_s
        self.samples: dict[str, list[tuple[float, float]]] = {}
        self.stop = threading.Event()
        self.t0: float | None = None

    def run(self) -> None:
        while not self.stop.is_set() and not self.started_fn():
            time.sleep(0.05)
        self.t0 = time.monotonic()
        while not self.stop.is_set():
            now = time.monotonic() - self.t0
            for pid in _children():
                name = node_of(pid)
                value = rss_mb(pid) if name else None
                if value is not None:
                    self.samples.setdefault(name, []).append((round(now, 2), round(value, 3)))
            self.stop.wait(self.period_s)


def summarise_rss(samples: list[tuple[float, float]], warmup_s: float,
                  until_s: float = float('inf')) -> dict:
    """
    Start (after warm-up), end, growth and slope of one node's samples while the loop ran.

    ``until_s``: the loop's end (its duration after the start); a sample after it sees the
    node's final report and exit (measured: the plant's RSS flat for 114 s, then 8 MB up
    in its last 0.2 s), which is no growth over the soak. It is kept as ``after_loop_MB``.
    """
    after = [(t, v) for t, v in samples if warmup_s <= t <= until_s]
    later = [v for t, v in samples if t > until_s]
    if len(after) < 2:
        return {'samples': len(samples), 'note': 'too few samples after the warm-up'}
    ts = [t for t, _ in after]
    vs = [v for _, v in after]
    t_mean, v_mean = sum(ts) / len(ts), sum(vs) / len(vs)
    denom = sum((t - t_mean) ** 2 for t in ts)
    slope = sum((t - t_mean) * (v - v_mean) for t, v in after) / denom if denom else 0.0
    return {'start_MB': vs[0], 'end_MB': vs[-1], 'peak_MB': max(vs),
            'growth_MB': round(vs[-1] - vs[0], 3), 'slope_MB_per_min': round(60.0 * slope, 4),
            'after_loop_MB': max(later) if later else None,
            'samples': len(samples), 'from_s': ts[0], 'to_s': ts[-1],
            # the series itself: a step (a buffer doubling) and a leak (a slope) look alike
            # in growth_MB alone
            'series': [list(sample) for sample in samples]}


def soak(duration_s: float, domain: int, warmup_s: float, sample_s: float) -> dict:
    from mr_suspension_control.graph.in_process import GraphConfig
    with tempfile.TemporaryDirectory(prefix='mrsus_soak_') as tmp:
        work = Path(tmp)
        cfg = GraphConfig(law='fuzzy', mode='realtime', duration_s=duration_s,
                          loop_rate_hz=1000.0, settle_s=0.2, command_timeout_ms=20.0,
                          realtime=dict(RT_OPTIONS), record=str(work / 'soak' / 'soak.mcap'))
        plant_log = work / 'logs' / 'soak' / f'{cfg.law}_plant_node.log'

        def started() -> bool:
            try:
                return 'peers matched; running' in plant_log.read_text(errors='replace')
            except OSError:
                return False

        sampler = RssSampler(started, sample_s)
        sampler.start()
        try:
            out = separate(cfg, domain, work, 'soak', timeout_s=duration_s + 300.0)
        finally:
            sampler.stop.set()
            sampler.join(5)
    rss = {name: summarise_rss(s, warmup_s, duration_s)
           for name, s in sorted(sampler.samples.items())}
    recorder = out.get('recorder', {})
    received, written = recorder.get('received'), recorder.get('written')
    case = {
        'duration_s': duration_s, 'warmup_s': warmup_s, 'sample_s': sample_s,
        'loop': {k: out.get(k) for k in ('achieved_rate_hz', 'stale_fraction', 'rtt_p50_ms',
                                         'rtt_p99_ms', 'rtt_max_ms', 'steps', 'stale',
                                         'fallback')},
        'cpu_cores': out.get('cpu_cores'),
        'rss': rss,
        'recorder': recorder,
        'goals': {
            f'rss_growth_le_{RSS_GROWTH_GOAL_MB:g}MB': {
                name: (r.get('growth_MB') is not None
                       and r['growth_MB'] <= RSS_GROWTH_GOAL_MB) for name, r in rss.items()},
            'recorder_received_eq_written': (received is not None
                                             and str(received) == str(written)),
        },
    }
    return case


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='bench_soak', description=__doc__.splitlines()[0])
    parser.add_argument('--out', default='results/bench_soak.json')
    parser.add_argument('--duration-s', type=float, default=600.0)
    parser.add_argument('--warmup-s', type=float, default=None,
                        help='memory baseline this long after the loop starts (default: '
                             '10 %% of the duration, at least 10 s)')
    parser.add_argument('--sample-s', type=float, default=2.0)
    parser.add_argument('--domain-id', type=int, default=None)
    args = parser.parse_args(argv)
    if not 10.0 <= args.duration_s <= 7200.0:
        parser.error(f'--duration-s must lie in [10, 7200], got {args.duration_s:g}')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    domain = args.domain_id if args.domain_id is not None else int(
        os.environ.get('ROS_DOMAIN_ID', '43'))
    warmup = args.warmup_s if args.warmup_s is not None else max(10.0, 0.1 * args.duration_s)
    load_start = _load()
    case = soak(args.duration_s, domain, warmup, args.sample_s)
    result = {'machine': {'cpus': os.cpu_count(), 'load_start': load_start,
                          'load_end': _load()},
              'cases': {'soak_realtime_1khz': case}}
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(result, indent=1) + '\n')
    loop = case['loop']
    print(f"soak_realtime_1khz: {args.duration_s:g} s, stale "
          f"{100 * (loop['stale_fraction'] or 0):.3f} %, p99 {loop['rtt_p99_ms']} ms, "
          f"fallback {loop['fallback']}; recorder {case['recorder']}")
    for name, r in case['rss'].items():
        print(f"  {name:16s} RSS {r.get('start_MB')} -> {r.get('end_MB')} MB "
              f"(growth {r.get('growth_MB')} MB, {r.get('slope_MB_per_min')} MB/min)")
    return 0


if __name__ == '__main__':
    sys.exit(main())
