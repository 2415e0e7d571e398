"""Benchmark: the ROS 2 graph's loop - realtime and lockstep, one process and three - and MCAP writes.

Cases (each prints a row; all go to the JSON file ``--out``):

* realtime, one process, 1 kHz: plant, controller, inverse on one EventsExecutor
  (the force path state -> request -> current -> plant, law fuzzy);
* realtime, three processes (the console scripts), 500 Hz and 1 kHz;
* realtime, three node processes plus the recorder (the ``run_graph --mode realtime``
  layout) at 1 kHz: quiet with the realtime options on (``_rt``), and with both cores kept
  busy by a background load of two CPU-bound processes at normal priority (started and
  stopped here, bounded in time) with the options off (``_loaded``) and on (``_loaded_rt``);
  ``loop_load`` says what the load achieved;
* lockstep steps/s, one process and three processes (and one process with the recorder);
* MCAP writes per second (raw CDR into :class:`McapWriter`, zstd chunks).

Realtime cases also report ``cpu_cores``: CPU seconds (user + system) that the graph's
processes used per wall second while the loop ran (the middle of the run, start-up and
shutdown left out; the loaded cases' CPU burners not counted); 1.0 is one core busy.

A case that fails is recorded as failed (``failed``: why, beside what it measured) and the
others still run. The goals are judged by ``run_all.py`` (:func:`bench_figures.goals`, on
the worst run). The machine is shared: the load average at the start and end is recorded
with the figures.
"""
from __future__ import annotations

import argparse
from dataclasses import replace
import json
import os
from pathlib import Path
import platform
import sys
import tempfile
import threading
import time

HERE = Path(__file__).resolve().parent


def _load() -> list[float]:
    try:
        return [round(x, 2) for x in os.getloadavg()]
    except OSError:
        return []


#: The realtime options of the ``_rt`` cases (mr_common.runner.REALTIME_PARAMS).
RT_OPTIONS = {'realtime_priority': 50, 'lock_memory': True, 'cpu_dma_latency_us': 0}
_BURNER = ('import time, sys\n'
           'end = time.monotonic() + float(sys.argv[1])\n'
           'x = 0\n'
           'while time.monotonic() < end:\n'
           '    for _ in range(10000):\n'
           '        x += 1\n')


class CpuLoad:
    """``n`` CPU-bound processes at normal priority, each ending by itself after
    ``seconds`` and killed on exit; :attr:`share` is the CPU each got (1.0 = a whole core)."""

    def __init__(self, n: int, seconds: float) -> None:
        self.n, self.seconds = n, seconds
        self.procs: list = []
        self.share: float | None = None

    def __enter__(self) -> 'CpuLoad':
        import subprocess
        self.procs = [subprocess.Popen([sys.executable, '-c', _BURNER, str(self.seconds)])
                      for _ in range(self.n)]
        self._t0 = time.monotonic()
        time.sleep(0.5)  # let the scheduler see them busy before the loop starts
        return self

    def __exit__(self, *exc) -> None:
        wall = time.monotonic() - self._t0
        cpu = [c for c in (_proc_cpu_s(p.pid) for p in self.procs) if c is not None]
        self.share = (sum(cpu) / len(cpu) / wall) if cpu and wall > 0 else None
        for proc in self.procs:
            if proc.poll() is None:
                proc.kill()
            proc.wait()

    def describe(self) -> dict:
        return {'processes': self.n, 'kind': 'CPU-bound Python loop, normal priority',
                'bounded_s': self.seconds,
                'cpu_share_per_process': None if self.share is None else round(self.share, 3)}


def _weights(directory: Path) -> tuple[str, str]:
    """The shipped Elman weights ('' = the default), which every run of the graph uses."""
    from mr_inverse_model.runtime import load_inverse
    load_inverse()  # raises with a clear message if the shipped file is missing or corrupt
    return '', 'shipped Elman weights'


_TICK_S = 1.0 / os.sysconf('SC_CLK_TCK')


def _proc_cpu_s(pid: int) -> float | None:
    """utime + stime of a process (s), None if it is gone."""
    try:
        with open(f'/proc/{pid}/stat') as f:
            fields = f.read().rsplit(')', 1)[1].split()
        return (int(fields[11]) + int(fields[12])) * _TICK_S
    except (OSError, IndexError, ValueError):
        return None


def _children(parent: int | None = None) -> list[int]:
    """Pids of the processes whose parent is ``parent`` (default: this process)."""
    me = os.getpid() if parent is None else parent
    pids = []
    for entry in os.listdir('/proc'):
        if entry.isdigit():
            try:
                with open(f'/proc/{entry}/stat') as f:
                    if int(f.read().rsplit(')', 1)[1].split()[1]) == me:
                        pids.append(int(entry))
            except (OSError, IndexError, ValueError):
                pass
    return pids


def _cmdline(pid: int) -> list[str]:
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as f:
            return [a.decode(errors='replace') for a in f.read().split(b'\0') if a]
    except OSError:
        return []


def is_burner(cmdline: list[str]) -> bool:
    """Whether a command line is one of :class:`CpuLoad`'s CPU burners."""
    return '-c' in cmdline and _BURNER in cmdline


class CpuWindow(threading.Thread):
    """CPU cores the graph used while its loop ran: sampled in a thread.

    ``started()`` says when the loop runs; then the CPU time of this process (``children``
    False) or of its child processes (True) is read ``skip_s`` later and again ``span_s``
    after that; ``cores`` = CPU seconds / wall seconds in between (None if not measured).
    """

    def __init__(self, started, span_s: float, children: bool, skip_s: float = 0.5,
                 select=None) -> None:
        super().__init__(daemon=True)
        self.started_fn, self.span_s, self.children, self.skip_s = started, span_s, children, skip_s
        self.select = select  # children: a predicate on the command line (list of str)
        self.cores: float | None = None
        self.stop = threading.Event()

    def _cpu(self, pids: list[int]) -> dict[int, float] | None:
        if not self.children:
            return {0: time.process_time()}
        values = {pid: _proc_cpu_s(pid) for pid in pids}
        return {pid: v for pid, v in values.items() if v is not None} or None

    def run(self) -> None:
        while not self.stop.is_set() and not self.started_fn():
            time.sleep(0.01)
        if self.stop.wait(self.skip_s):
            return
        pids = _children() if self.children else []
        if self.select is not None:
            pids = [pid for pid in pids if self.select(_cmdline(pid))]
        t0, c0 = time.monotonic(), self._cpu(pids)
        if self.stop.wait(self.span_s):
            return
        t1, c1 = time.monotonic(), self._cpu(pids)
        if c0 is not None and c1 is not None:
            # a short-lived helper (lifecycle_drive) that ended in between is not the loop's
            both = c0.keys() & c1.keys()
            if both:
                self.cores = sum(c1[pid] - c0[pid] for pid in both) / (t1 - t0)


def run_case(cases: dict, name: str, run) -> dict:
    """Run one case into ``cases[name]``: one that fails is recorded as failed (``failed``:
    why, beside what it measured) and the bench goes on."""
    try:
        cases[name] = run()
    except Exception as exc:  # noqa: BLE001 - any failure of a case is reported, not fatal
        cases[name] = {'failed': ' '.join(str(exc).split())[:500]}
    if cases[name].get('failed'):
        print(f"  {name} FAILED: {cases[name]['failed']}", flush=True)
    return cases[name]


def in_process(cfg) -> dict:
    from mr_suspension_control.graph.in_process import run_in_process
    nodes: list = []
    plant = [None]

    def started() -> bool:
        if plant[0] is None:
            plant[0] = next((n for n in nodes if type(n).__name__ == 'PlantNode'), None)
        return plant[0] is not None and plant[0].stats.steps > 0

    window = CpuWindow(started, span_s=max(0.2, cfg.duration_s - 1.0), children=False)
    if cfg.mode == 'realtime':
        window.start()
    result = run_in_process(cfg, timeout_s=600, nodes_out=nodes)
    window.stop.set()
    out = dict(result.plant)
    out['wall_s'] = result.wall_s
    out['intra_process'] = result.intra_process is not None
    if cfg.mode == 'realtime':
        window.join(2)
        out['cpu_cores'] = window.cores
    if result.recorder:
        out['recorder_received'] = result.recorder['received']
        out['recorder_written'] = result.recorder['written']
    return out


def separate(cfg, domain: int, work: Path, tag: str | None = None,
             tolerate: tuple[str, ...] = (), timeout_s: float = 600.0) -> dict:
    from mr_suspension_control.graph.separate import run_separate
    tag = tag or f'{cfg.mode}_{int(cfg.loop_rate_hz)}'
    stats = work / f'{tag}.json'
    extra = {node: dict(p) for node, p in cfg.extra.items()}
    # The bench owns its work folder: a repeat replaces its own earlier file.
    extra.setdefault('plant_node', {}).update({'stats_file': str(stats), 'overwrite': True})
    cfg = replace(cfg, extra=extra)
    logs = work / 'logs' / tag
    plant_log = logs / f'{cfg.law}_plant_node.log'

    def started() -> bool:
        try:
            return 'peers matched; running' in plant_log.read_text(errors='replace')
        except OSError:
            return False

    # The loaded cases' CPU burners are this process's children too: not the graph's.
    window = CpuWindow(started, span_s=max(0.2, cfg.duration_s - 1.0), children=True,
                       select=lambda cmdline: not is_burner(cmdline))
    if cfg.mode == 'realtime':
        window.start()
    t0 = time.monotonic()
    failed = None
    codes: dict = {}
    try:
        codes = run_separate(cfg, domain, logs, timeout_s=timeout_s, tolerate=tolerate)
    except (RuntimeError, TimeoutError) as exc:  # recorded as failed, with what it measured
        failed = ' '.join(str(exc).split())[:500]
    finally:
        window.stop.set()
    if not stats.is_file():
        raise RuntimeError(failed or f'{tag}: the plant wrote no statistics')
    out = json.loads(stats.read_text())
    if failed:
        out['failed'] = failed
    if cfg.record:
        from mr_suspension_control.recording.mcap_run import (read_summary, RECORDER_METADATA,
                                                              RecordingError)
        try:
            rec = read_summary(cfg.record)['metadata'].get(RECORDER_METADATA, {})
        except (RecordingError, OSError) as exc:
            rec = {'missing': f'unreadable: {exc}'}
        out['recorder'] = {k: rec.get(k) for k in ('received', 'written', 'missing')}
        out['recorder']['exit_status'] = codes.get('recorder_node')
    out['wall_s'] = time.monotonic() - t0
    if cfg.mode == 'realtime':
        window.join(2)
        out['cpu_cores'] = window.cores
    return out


class FoxgloveClient(threading.Thread):
    """A WebSocket client subscribed to every channel the live view advertises."""

    def __init__(self, port: int, seconds: float) -> None:
        super().__init__(daemon=True)
        self.port, self.seconds = port, seconds
        self.messages = 0
        self.channels = 0

    def run(self) -> None:
        import asyncio

        import websockets

        async def session() -> None:
            deadline = time.monotonic() + self.seconds
            while time.monotonic() < deadline:  # the server may not listen yet
                try:
                    ws = await websockets.connect(f'ws://127.0.0.1:{self.port}',
                                                  subprotocols=['foxglove.sdk.v1'])
                    break
                except OSError:
                    await asyncio.sleep(0.2)
            else:
                return
            async with ws:
                while time.monotonic() < deadline:
                    try:
                        msg = await asyncio.wait_for(ws.recv(), timeout=0.5)
                    except asyncio.TimeoutError:
                        continue
                    if isinstance(msg, str):
                        data = json.loads(msg)
                        if data.get('op') == 'advertise':  # one op or one per channel
                            subs = [{'id': self.channels + i + 1, 'channelId': c['id']}
                                    for i, c in enumerate(data['channels'])]
                            self.channels += len(subs)
                            await ws.send(json.dumps({'op': 'subscribe',
                                                      'subscriptions': subs}))
                    else:
                        self.messages += 1
        try:
            asyncio.run(session())
        except websockets.ConnectionClosed:
            pass  # the live view stopped at the end of the case


def live_view_cost(args, domain: int) -> dict:
    """The 1 kHz 3-process loop (options on) without and with a live view and a client."""
    import subprocess

    from mr_suspension_control.graph.in_process import GraphConfig
    from mr_suspension_control.graph.separate import graph_env, node_command
    port = 8799
    cases: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        cfg = GraphConfig(law='fuzzy', mode='realtime', duration_s=args.realtime_s,
                          settle_s=0.2, command_timeout_ms=20.0, loop_rate_hz=1000.0,
                          realtime=dict(RT_OPTIONS), record=str(work / 'a' / 'a.mcap'))
        print('realtime, 3 processes + recorder, 1 kHz, options on, no live view ...',
              flush=True)
        run_case(cases, 'realtime_3proc_1khz_rt',
                 lambda: separate(cfg, domain, work, 'no_live'))
        # run_graph --live: the recorder feeds what it receives (no extra reader) to the
        # invocation's one server (recording.live_hub), here started as run_graph does.
        from mr_suspension_control.recording.live_hub import contract_channels, LiveHub
        print('the same with the recorder feeding run_graph\'s server, a Foxglove client '
              'subscribed to everything ...', flush=True)
        hub = LiveHub('127.0.0.1', port, domain, ['controller_node'],
                      topics=contract_channels())
        client = FoxgloveClient(port, args.realtime_s + 30.0)
        client.start()
        try:
            run_case(cases, 'realtime_3proc_1khz_rt_live', lambda: separate(
                replace(cfg, record=str(work / 'b' / 'b.mcap'), extra={'recorder_node': {
                    'live_port': port, 'live_feed': hub.feed_address}}), domain, work, 'live'))
            client.join(1)
        finally:
            hub.stop()
        cases['realtime_3proc_1khz_rt_live']['live_view'] = {
            'client_channels': client.channels, 'client_messages': client.messages}
        # A separate live_view node (a graph without a recorder): one more reader per topic.
        print('the same with a live_view node and the client ...', flush=True)
        with open(work / 'live.log', 'w') as log:
            live = subprocess.Popen(node_command('live_view', {'port': port + 1}),
                                    env=graph_env(domain), stdout=log, stderr=subprocess.STDOUT)
        client = FoxgloveClient(port + 1, args.realtime_s + 30.0)
        client.start()
        try:
            run_case(cases, 'realtime_3proc_1khz_rt_live_node', lambda: separate(
                replace(cfg, record=str(work / 'c' / 'c.mcap')), domain, work, 'live_node'))
        finally:
            live.send_signal(2)
            live.wait(10)
        client.join(1)
        cases['realtime_3proc_1khz_rt_live_node']['live_view'] = {
            'client_channels': client.channels, 'client_messages': client.messages}
    figures = {'machine': {'cpus': os.cpu_count(), 'load': _load()}, 'cases': cases}
    for name, f in cases.items():
        if 'stale_fraction' not in f:
            print(f"{name:32s} FAILED: {f.get('failed')}")
            continue
        print(f"{name:32s} stale {100 * f['stale_fraction']:.2f} %  p99 {f['rtt_p99_ms']:.3f} "
              f"ms  fallback {f['fallback']}" + (f"  FAILED: {f['failed']}"
                                                 if f.get('failed') else ''))
    for name in ('realtime_3proc_1khz_rt_live', 'realtime_3proc_1khz_rt_live_node'):
        print(f"{name}: client {cases[name]['live_view']}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(figures, indent=1, default=float) + '\n')
    print(f'wrote {out}')
    return figures


def mcap_rate(n: int = 200_000) -> dict:
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.serialization import serialize_message

    from mr_suspension_control.recording.mcap_run import McapWriter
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
    parser.add_argument('--live-view', action='store_true',
                        help='only the live-view cost: the 1 kHz 3-process loop (options on) '
                        'without, then with live_view serving a connected Foxglove client')
    args = parser.parse_args(argv)

    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    domain = args.domain_id if args.domain_id is not None else int(
        os.environ.get('ROS_DOMAIN_ID', '42'))
    os.environ['ROS_DOMAIN_ID'] = str(domain)
    from mr_suspension_control.graph.in_process import GraphConfig

    if args.live_view:
        return live_view_cost(args, domain)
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
        run_case(cases, 'realtime_1proc_1000Hz',
                 lambda: in_process(replace(rt, loop_rate_hz=1000.0)))
        print('lockstep, 1 process ...', flush=True)
        run_case(cases, 'lockstep_1proc', lambda: in_process(ls))
        print('lockstep, 1 process, the intra-process bus off (all through DDS) ...',
              flush=True)
        run_case(cases, 'lockstep_1proc_dds',
                 lambda: in_process(replace(ls, intra_process=False)))
        print('lockstep, 1 process, with the recorder ...', flush=True)
        run_case(cases, 'lockstep_1proc_recorded',
                 lambda: in_process(replace(ls, record=str(work / 'ls' / 'ls.mcap'))))
        print('lockstep, 1 process, passive law (no inverse; messaging cost only) ...',
              flush=True)
        run_case(cases, 'lockstep_1proc_passive',
                 lambda: in_process(replace(ls, law='passive', with_inverse=False)))
        if not args.skip_processes:
            for rate in (500.0, 1000.0):
                print(f'realtime, 3 processes, {rate:g} Hz ...', flush=True)
                run_case(cases, f'realtime_3proc_{int(rate)}Hz',
                         lambda: separate(replace(rt, loop_rate_hz=rate), domain, work))
            print('lockstep, 3 processes ...', flush=True)
            run_case(cases, 'lockstep_3proc', lambda: separate(ls, domain, work))
            # The run_graph --mode realtime layout: three loop processes and the recorder.
            layout = replace(rt, loop_rate_hz=1000.0)
            rt_on = replace(layout, realtime=dict(RT_OPTIONS))
            print('realtime, 3 processes + recorder, 1 kHz, realtime options on ...',
                  flush=True)
            run_case(cases, 'realtime_3proc_1khz_rt', lambda: separate(
                replace(rt_on, record=str(work / 'rt' / 'rt.mcap')), domain, work, 'rt'))
            for name, cfg in (('realtime_3proc_1khz_loaded', layout),
                              ('realtime_3proc_1khz_loaded_rt', rt_on)):
                print(f'realtime, 3 processes + recorder, 1 kHz, two CPU burners, options '
                      f'{"on" if cfg.realtime else "off"} ...', flush=True)
                # The recorder runs at normal priority beside the burners, off the loop's
                # path; what it loses there is reported, not fatal to the case.
                with CpuLoad(2, args.realtime_s + 40.0) as load:
                    run_case(cases, name, lambda: separate(
                        replace(cfg, record=str(work / name / f'{name}.mcap')), domain, work,
                        name, tolerate=('recorder_node',)))
                cases[name]['loop_load'] = load.describe()
                figures['loop_load'] = load.describe()
    print('MCAP writes ...', flush=True)
    figures['mcap_write'] = mcap_rate()
    figures['machine']['load_end'] = _load()

    print()
    print(f"{'case':34s} {'rate (Hz | steps/s)':>20s} {'RTT p50':>8s} {'p99':>8s} "
          f"{'max':>8s} {'stale %':>8s} {'fallback':>9s} {'CPU cores':>9s}")
    for name, f in cases.items():
        if 'achieved_rate_hz' not in f:
            print(f"{name:34s} FAILED: {f.get('failed')}")
            continue
        cores = f.get('cpu_cores')
        print(f"{name:34s} {f['achieved_rate_hz']:20.0f} {f['rtt_p50_ms']:8.3f} "
              f"{f['rtt_p99_ms']:8.3f} {f['rtt_max_ms']:8.2f} {100 * f['stale_fraction']:8.2f} "
              f"{f['fallback']:9d} {'-' if cores is None else f'{cores:.2f}':>9s}"
              + (f"  FAILED: {f['failed']}" if f.get('failed') else ''))
    m = figures['mcap_write']
    print(f"MCAP write: {m['messages_per_s']:.0f} messages/s ({m['messages']} Vector3Stamped, "
          f"{m['bytes'] / 1e6:.1f} MB zstd)")
    print(f"load average: start {figures['machine']['load_start']}, end "
          f"{figures['machine']['load_end']} on {figures['machine']['cpus']} CPUs")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(figures, indent=1, default=float) + '\n')
    print(f'wrote {out}')
    return figures


if __name__ == '__main__':
    main()
