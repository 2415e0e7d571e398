# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: the recorder's headroom, the sample rate a separate-process recorder takes whole.

``python benchmarks/bench_recorder_headroom.py [--rates 1000,2000,3000,4000,6000]
[--duration 4] [--busy 1] [--repeats 1] [--out FILE] [--domain-id N]``

A source (this process, one rclpy node) publishes the quarter car's realtime contract
topics, six messages a sample (``body/velocity``, ``damper/state``,
``damper/force_request``, ``damper/current_command``, ``body/acceleration``,
``wheel/dynamic_load``), at R samples a second for ``--duration`` s, with the QoS of the
loop's publishers (:func:`mr_common.topics.publisher_qos`), ``diagnostics`` at 10 Hz, and
ends with a plant's final report (role ``plant``, ``complete``, the published counts), as
the plant and the bridge do. ``recorder_node`` in its own process (as ``run_graph`` starts
it beside a realtime loop: nice :data:`~mr_suspension_control.graph.separate.RECORDER_NICE`,
``stop_on_complete``) records them while ``--busy`` CPU-bound processes at normal priority
keep cores busy. Rates run from the lowest up, ``--repeats`` times each.

Per run: samples published, the rate the source achieved, the recorder's received and
missing counts (from the MCAP's ``mrsus_recorder`` metadata), its exit status and CPU
(cores), and whether the recording is whole (``missing`` 0, ``received`` equal to what
was published). A run whose source fell more than 2 % short of its rate measures the
source, not the recorder: it is kept and marked ``source_limited``.

The figure, ``headroom_x_loop``: the largest rate at which every run of it and of every
lower rate was whole (a source-limited run counts for the rate it achieved), divided by
the loop's 1000 samples a second (the worst run decides; 0 when even the lowest rate lost
messages); the goal is 3 or more. Writes ``--out`` (JSON: every run, and the
figure).
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import resource
import subprocess
import sys
import tempfile
import time

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

from bench_graph import _proc_cpu_s, CpuLoad  # noqa: E402

#: The loop's sample rate the headroom is a multiple of (samples/s).
LOOP_RATE_HZ = 1000.0
#: A source this far below its rate measured itself, not the recorder.
SOURCE_SHORTFALL = 0.02
DIAGNOSTICS_PERIOD_S = 0.1


def _source_topics():
    from mr_common import topics as t
    return (t.BODY_VELOCITY, t.DAMPER_STATE, t.FORCE_REQUEST, t.CURRENT_COMMAND,
            t.BODY_ACCELERATION, t.WHEEL_LOAD)


def _encoders():
    """Per topic, a function of (stamp ns, k) that gives the serialised message."""
    from mr_common import topics as t, wire
    from rclpy.serialization import serialize_message

    def raw(make):
        def encode(stamp: int, k: int) -> bytes:
            msg = make(stamp, k)
            return msg if isinstance(msg, bytes) else serialize_message(msg)
        return encode
    return {
        t.BODY_VELOCITY: raw(lambda s, k: wire.encode_twist_linear_z(s, 1e-3 * k)),
        t.DAMPER_STATE: raw(lambda s, k: wire.encode_vector3_stamped(s, 1e-6 * k, 1e-3, 100.0)),
        t.FORCE_REQUEST: raw(lambda s, k: wire.encode_wrench_force_z(s, 200.0)),
        t.CURRENT_COMMAND: raw(lambda s, k: wire.encode_vector3_stamped(s, 0.5, 200.0, 0.0)),
        t.BODY_ACCELERATION: raw(lambda s, k: wire.encode_accel_linear_z(s, 0.1)),
        t.WHEEL_LOAD: raw(lambda s, k: wire.encode_wrench_force_z(s, 50.0)),
    }


def _recorder_command(record: Path, topics: list[str]) -> list[str]:
    from mr_suspension_control.graph.separate import node_command, RECORDER_NICE
    cmd = node_command('recorder_node', {
        'output': str(record), 'topics': topics, 'stop_on_complete': True,
        'wait_for_publishers': topics, 'complete_timeout_s': 10.0})
    return ['nice', '-n', str(RECORDER_NICE), *cmd] if os.geteuid() == 0 else cmd


def run_case(rate_hz: float, duration_s: float, busy: int, work: Path) -> dict:
    """Publish at ``rate_hz`` samples/s to a recorder process; return what it kept."""
    import rclpy
    from diagnostic_msgs.msg import DiagnosticArray
    from mr_common import diagnostics as diag, topics as t
    from mr_suspension_control.recording.reader import read_summary
    from mr_suspension_control.recording.writer import RECORDER_METADATA

    names = _source_topics()
    work = Path(tempfile.mkdtemp(prefix=f'{int(rate_hz)}_', dir=work))  # one bag a folder
    record = work / 'headroom.mcap'
    log = work / 'recorder.log'
    recorded = [*names, t.DIAGNOSTICS]
    out: dict = {'rate_hz': rate_hz, 'messages_per_s': rate_hz * len(names),
                 'duration_s': duration_s, 'busy_processes': busy}
    rclpy.init()
    node = rclpy.create_node('headroom_source')
    pubs = {n: node.create_publisher(t.TOPIC_BY_NAME[n].msg_type, n, t.publisher_qos())
            for n in names}
    diag_pub = node.create_publisher(DiagnosticArray, t.DIAGNOSTICS, t.publisher_qos())
    encoders = _encoders()
    send = [(pubs[n].handle.publish_raw, encoders[n]) for n in names]
    diag_sent = 0

    def report(complete: bool, k: int) -> None:
        nonlocal diag_sent
        values = {diag.ROLE_KEY: t.ROLE_PLANT, diag.COMPLETE_KEY: complete,
                  **{diag.PUBLISHED_PREFIX + pubs[n].topic_name: k for n in names},
                  diag.PUBLISHED_PREFIX + diag_pub.topic_name: diag_sent + 1}
        status = diag.diagnostic_status(node.get_fully_qualified_name(), 'bench', values)
        diag_pub.publish(diag.diagnostic_array(node.get_clock().now().to_msg(), [status]))
        diag_sent += 1

    try:
        with open(log, 'w') as f, CpuLoad(busy, duration_s + 60.0):
            recorder = subprocess.Popen(_recorder_command(record, recorded), stdout=f,
                                        stderr=subprocess.STDOUT)
            try:
                deadline = time.monotonic() + 30.0
                while (any(p.get_subscription_count() == 0 for p in pubs.values())
                       and time.monotonic() < deadline and recorder.poll() is None):
                    rclpy.spin_once(node, timeout_sec=0.05)
                if any(p.get_subscription_count() == 0 for p in pubs.values()):
                    f.flush()
                    tail = ' | '.join(log.read_text(errors='replace').splitlines()[-3:])
                    raise RuntimeError(f'the recorder never subscribed: {tail}')
                cpu0, k, n_total = _proc_cpu_s(recorder.pid), 0, int(rate_hz * duration_s)
                children0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                children0 = children0.ru_utime + children0.ru_stime
                t0 = time.perf_counter()
                next_diag = t0
                while k < n_total:
                    now = time.perf_counter()
                    due = min(n_total, int((now - t0) * rate_hz) + 1)
                    stamp = time.time_ns()
                    while k < due:
                        for publish, encode in send:
                            publish(encode(stamp, k))
                        k += 1
                    if now >= next_diag:
                        report(False, k)
                        next_diag += DIAGNOSTICS_PERIOD_S
                    pause = t0 + k / rate_hz - time.perf_counter()
                    if pause > 0:
                        time.sleep(pause)
                wall = time.perf_counter() - t0
                report(True, k)
                rclpy.spin_once(node, timeout_sec=0.0)
                status = recorder.wait(timeout=60.0)
                # the whole process's CPU (it has exited: /proc has it no more)
                cpu1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu1 = cpu1.ru_utime + cpu1.ru_stime - children0
            finally:
                if recorder.poll() is None:
                    recorder.kill()
                    recorder.wait()
    finally:
        node.destroy_node()
        rclpy.shutdown()
    out.update({'published_samples': k, 'achieved_rate_hz': k / wall,
                'source_limited': k / wall < (1.0 - SOURCE_SHORTFALL) * rate_hz,
                'recorder_status': status,
                'recorder_cores': (None if cpu0 is None or cpu1 is None
                                   else (cpu1 - cpu0) / wall)})
    received = missing = None
    if record.is_file():
        meta = read_summary(record)['metadata'].get(RECORDER_METADATA, {})
        received, missing = meta.get('received'), meta.get('missing')
    published = k * len(names) + diag_sent
    out.update({'published': published, 'received': received, 'missing': missing})
    out['whole'] = (status == 0 and str(missing) == '0' and received is not None
                    and int(received) >= published)
    if not out['whole']:
        out['recorder_log_tail'] = log.read_text(errors='replace').splitlines()[-4:]
    return out


def headroom(runs: list[dict]) -> float:
    """
    The largest sample rate the recorder took whole, over the loop's rate.

    Rates from the lowest up until one with a run that lost anything; at each, the least
    its runs proved: the rate, or for a run whose source fell short (``source_limited``)
    the rate the source achieved.
    """
    best = 0.0
    for rate in sorted({r['rate_hz'] for r in runs}):
        at = [r for r in runs if r['rate_hz'] == rate]
        if not all(r.get('whole') for r in at):
            break
        best = max(best, min(min(rate, r['achieved_rate_hz']) if r.get('source_limited')
                             else rate for r in at))
    return best / LOOP_RATE_HZ


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog='bench_recorder_headroom',
                                     description=__doc__.split('\n')[3])
    parser.add_argument('--rates', default='1000,2000,3000,4000,6000',
                        help='samples/s, comma-separated (6 messages a sample)')
    parser.add_argument('--duration', type=float, default=4.0, help='s per run')
    parser.add_argument('--busy', type=int, default=1, help='CPU-bound processes')
    parser.add_argument('--repeats', type=int, default=1)
    parser.add_argument('--out', type=Path, default=Path('results/bench/headroom.json'))
    parser.add_argument('--domain-id', type=int, default=None)
    args = parser.parse_args(argv)
    try:
        rates = sorted(float(r) for r in args.rates.split(',') if r.strip())
    except ValueError:
        parser.error(f'--rates: not a list of numbers: {args.rates!r}')
    if not rates or min(rates) <= 0 or args.repeats < 1 or not args.duration > 0 \
            or args.busy < 0:
        parser.error('--rates must be positive, --repeats >= 1, --duration > 0, --busy >= 0')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    if args.domain_id is not None:
        os.environ['ROS_DOMAIN_ID'] = str(args.domain_id)
    runs: list[dict] = []
    with tempfile.TemporaryDirectory(prefix='mrsus_headroom_') as tmp:
        for repeat in range(args.repeats):
            for rate in rates:
                try:
                    run = run_case(rate, args.duration, args.busy, Path(tmp))
                except Exception as exc:  # noqa: BLE001 - kept as a failed run, the bench goes on
                    run = {'rate_hz': rate, 'whole': False, 'failed': f'{type(exc).__name__}: '
                           f'{exc}'}
                run['repeat'] = repeat
                runs.append(run)
                print(json.dumps(run), flush=True)
    result = {'loop_rate_hz': LOOP_RATE_HZ, 'messages_per_sample': len(_source_topics()),
              'busy_processes': args.busy, 'duration_s': args.duration,
              'headroom_x_loop': headroom(runs), 'runs': runs}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + '\n')
    print(f"recorder headroom: {result['headroom_x_loop']:.2f} x the loop's "
          f"{LOOP_RATE_HZ:g} samples/s ({len(_source_topics())} messages a sample, "
          f'{args.busy} core(s) kept busy)')
    return result


if __name__ == '__main__':
    main()
