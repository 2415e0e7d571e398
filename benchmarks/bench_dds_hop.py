# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Benchmark: the cost of one bare DDS hop between two processes, the floor under lockstep.

``python benchmarks/bench_dds_hop.py [--round-trips 4000] [--repeats 3] [--out FILE]``

Two processes play ping-pong with the loop's message (``geometry_msgs/Vector3Stamped``, the
CDR bytes of ``mr_common.wire``) and the loop's QoS (``mr_common.topics.control_qos``),
each on the ``EventsExecutor`` the node processes spin, through ``publish_raw`` and a raw
subscription: what a loop node does per message, minus every line of its own code. Half
the round trip is one hop. A lockstep step across the three node processes is three such
hops in a row (plant -> controller -> inverse -> plant), so ``1 / (3 x hop)`` is the most
steps a second the three processes could run with no computation at all on this machine
and this middleware. For scale, the same ping-pong over an OS pipe (the wake-up of a
blocked process, no middleware) is reported too.

The same ping-pong is run once more with the realtime options at their best for two
processes on this machine: SCHED_FIFO 50 from each process's start (the DDS threads
inherit it), each process on a core of its own, ``/dev/cpu_dma_latency`` held at 0 (where
the OS refuses, a warning, and the figure is that of the options it allowed). Three node
processes on a two-core machine cannot each have a core, so this is a bound from below.

Prints one line and writes JSON: ``hop_us``, ``rt_hop_us`` and ``pipe_hop_us`` (median,
min, max over the repeats), ``three_hop_steps_per_s`` and ``three_rt_hop_steps_per_s``
(from the median hops).
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
from pathlib import Path
import statistics
import subprocess
import sys
import time

#: Round trips left out at the start of each repeat (discovery, first allocations).
WARMUP = 200


def _realtime(core: int) -> list[str]:
    """SCHED_FIFO 50 on ``core`` with /dev/cpu_dma_latency held at 0, before rclpy starts."""
    from mr_common import realtime
    applied = realtime.apply(realtime.RealtimeOptions(
        realtime_priority=50, cpu_affinity=(core % (os.cpu_count() or 1),),
        cpu_dma_latency_us=0))
    return list(applied.warnings)


@contextlib.contextmanager
def _spinning_node(name: str):
    """A node of its own context on an EventsExecutor, as a node process has; torn down after."""
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.node import Node
    context = Context()
    rclpy.init(context=context)
    node = Node(name, context=context)
    executor = EventsExecutor(context=context)
    executor.add_node(node)
    try:
        yield context, node, executor
    finally:
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)


def _echo(seconds: float, core: int | None) -> int:
    """The far end: publish every ``ping`` back on ``pong`` until ``seconds`` have passed."""
    if core is not None:
        for warning in _realtime(core):
            print(f'bench_dds_hop: warning: {warning}', file=sys.stderr, flush=True)
    from geometry_msgs.msg import Vector3Stamped
    from mr_common.topics import control_qos
    with _spinning_node('hop_echo') as (context, node, executor):
        publisher = node.create_publisher(Vector3Stamped, 'hop/pong', control_qos())
        send = publisher.handle.publish_raw
        node.create_subscription(Vector3Stamped, 'hop/ping', lambda raw: send(raw),
                                 control_qos(), raw=True)  # rclpy inspects the signature
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline and context.ok():
            executor.spin_once(timeout_sec=0.2)
    return 0


def dds_round_trips(n: int, timeout_s: float = 60.0, rt: bool = False) -> float:
    """
    Return the mean round trip (s) of ``n`` ping-pongs with an echo process (after warm-up).

    ``rt``: both processes SCHED_FIFO 50 from their start, each on a core of its own, idle
    cores held awake (``/dev/cpu_dma_latency`` 0): the realtime options at their best.
    Run it in a child process (it changes this process's scheduling for good).
    """
    echo_cmd = [sys.executable, __file__, '--echo', str(timeout_s)]
    if rt:
        echo_cmd += ['--echo-core', '1']
        for warning in _realtime(0):
            print(f'bench_dds_hop: warning: {warning}', file=sys.stderr, flush=True)
    echo = subprocess.Popen(echo_cmd)
    try:
        with _spinning_node('hop_ping') as (_, node, executor):
            return _ping(node, executor, n, timeout_s)
    finally:
        echo.terminate()
        echo.wait(10)


def _ping(node, executor, n: int, timeout_s: float) -> float:
    """Play ``n`` timed round trips from ``node`` (after :data:`WARMUP`); the mean (s)."""
    from geometry_msgs.msg import Vector3Stamped
    from mr_common import wire
    from mr_common.topics import control_qos
    publisher = node.create_publisher(Vector3Stamped, 'hop/ping', control_qos())
    send = publisher.handle.publish_raw
    data = wire.encode_vector3_stamped(0, 0.01, 0.1, 100.0)
    times: dict[str, float] = {}
    count = [0]

    def on_pong(raw: bytes) -> None:
        count[0] += 1
        if count[0] == WARMUP:
            times['t0'] = time.perf_counter()
        if count[0] < WARMUP + n:
            send(raw)
        else:
            times['t1'] = time.perf_counter()

    node.create_subscription(Vector3Stamped, 'hop/pong', on_pong, control_qos(), raw=True)
    deadline = time.monotonic() + timeout_s
    while (publisher.get_subscription_count() < 1 or node.count_publishers('hop/pong') < 1
           or not _matched(node)):
        if time.monotonic() > deadline:
            raise RuntimeError('bench_dds_hop: the echo process never matched')
        executor.spin_once(timeout_sec=0.05)
    send(data)
    while 't1' not in times:
        if time.monotonic() > deadline:
            raise RuntimeError(f'bench_dds_hop: {count[0]} of {WARMUP + n} round trips '
                               f'in {timeout_s:g} s')
        executor.spin_once(timeout_sec=0.5)
    return (times['t1'] - times['t0']) / n


def _rt_round_trip(n: int) -> float:
    """:func:`dds_round_trips` with ``rt`` in a child process (this one stays as it is)."""
    done = subprocess.run([sys.executable, __file__, '--rt-child', '--round-trips', str(n)],
                          capture_output=True, text=True, timeout=120)
    sys.stderr.write(done.stderr)
    if done.returncode != 0:
        raise RuntimeError(f'bench_dds_hop: the realtime ping-pong failed: {done.stderr[-500:]}')
    return float(done.stdout.strip().splitlines()[-1])


def _matched(node) -> bool:
    # the echo's subscription to ping and its publisher of pong both seen by this node
    return any(info.node_name == 'hop_echo'
               for info in node.get_publishers_info_by_topic('/hop/pong'))


def pipe_round_trips(n: int) -> float:
    """Return the mean round trip (s) of ``n`` one-byte ping-pongs with a child over pipes."""
    r1, w1 = os.pipe()
    r2, w2 = os.pipe()
    child = os.fork()
    if child == 0:  # pragma: no cover - the child
        try:
            for _ in range(n + WARMUP):
                os.read(r1, 1)
                os.write(w2, b'x')
        finally:
            os._exit(0)
    try:
        for k in range(n + WARMUP):
            if k == WARMUP:
                t0 = time.perf_counter()
            os.write(w1, b'x')
            os.read(r2, 1)
        return (time.perf_counter() - t0) / n
    finally:
        os.waitpid(child, 0)
        for fd in (r1, w1, r2, w2):
            os.close(fd)


def _stat(values: list[float]) -> dict:
    return {'median': statistics.median(values), 'min': min(values), 'max': max(values),
            'runs': values, 'unit': 'us'}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(prog='bench_dds_hop', description=__doc__.split('\n')[1])
    parser.add_argument('--round-trips', type=int, default=4000)
    parser.add_argument('--repeats', type=int, default=3)
    parser.add_argument('--out', type=Path, default=None)
    parser.add_argument('--echo', type=float, default=None, help=argparse.SUPPRESS)
    parser.add_argument('--echo-core', type=int, default=None, help=argparse.SUPPRESS)
    parser.add_argument('--rt-child', action='store_true', help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.echo is not None:
        raise SystemExit(_echo(args.echo, args.echo_core))
    if args.rt_child:
        print(json.dumps(dds_round_trips(args.round_trips, rt=True)))
        raise SystemExit(0)
    if args.round_trips < 1 or args.repeats < 1:
        parser.error('--round-trips and --repeats must be at least 1')
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    hops = [dds_round_trips(args.round_trips) / 2 * 1e6 for _ in range(args.repeats)]
    rt_hops = [_rt_round_trip(args.round_trips) / 2 * 1e6 for _ in range(args.repeats)]
    pipes = [pipe_round_trips(args.round_trips * 5) / 2 * 1e6 for _ in range(args.repeats)]
    out = {'hop_us': _stat(hops), 'rt_hop_us': _stat(rt_hops), 'pipe_hop_us': _stat(pipes),
           'three_hop_steps_per_s': 1e6 / (3 * statistics.median(hops)),
           'three_rt_hop_steps_per_s': 1e6 / (3 * statistics.median(rt_hops)),
           'message': 'geometry_msgs/Vector3Stamped, control_qos (reliable, volatile)',
           'round_trips': args.round_trips}
    print(f"DDS hop between two processes: {out['hop_us']['median']:.1f} us median "
          f"({min(hops):.1f}-{max(hops):.1f}); with SCHED_FIFO, a core each and "
          f"cpu_dma_latency 0 {out['rt_hop_us']['median']:.1f} us; OS pipe hop "
          f"{out['pipe_hop_us']['median']:.1f} us; three bare hops a step allow "
          f"{out['three_hop_steps_per_s']:.0f} steps/s "
          f"({out['three_rt_hop_steps_per_s']:.0f} with the options)")
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(out, indent=2) + '\n')
    return out


if __name__ == '__main__':
    main()
