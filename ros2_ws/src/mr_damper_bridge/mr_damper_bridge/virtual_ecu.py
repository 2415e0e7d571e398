# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``virtual_ecu``: the damper ECU and sensors of one corner, on slcan, in its own process.

It creates a pseudo-terminal and speaks slcan on it as a USB CAN adapter with
the driver behind it would (:mod:`.slcan`, :mod:`.ecu`), and announces the
device path on stdout (``virtual_ecu: slcan on /dev/pts/N``) and, with
``--link PATH``, as a symbolic link (as udev names a real adapter under
``/dev/serial/by-id/``), so the bridge opens it exactly as a real adapter:
python-can interface ``slcan``, channel = the path. With ``--tcp PORT`` it
serves slcan on a TCP port instead (pyserial URL ``socket://127.0.0.1:PORT``), with
``--unix PATH`` on a Unix socket (URL ``unix://PATH``, :mod:`.protocol_unix`).

The line as a vehicle would have it (:mod:`.ecu_port`): the pseudo-terminal and the
Unix socket file are their owner's only (mode 0600); the TCP port listens on the
loopback only; a socket line serves one client at a time (a second connection is
refused and closed, the first keeps the line); with ``--secret-file FILE`` a socket
client must first answer an HMAC-SHA256 challenge (:mod:`.line_auth`; the bridge's
``ecu_secret_file``). Neither ``--link`` nor ``--unix`` removes a file it did not create:
an existing path other than a link to a line (a socket no one serves) is refused.

Frames flow once the host opens the channel (``O``).

realtime
    Its own steady clock at ``--rate``: each tick steps the vehicle with the
    held command (no valid command for ``--watchdog-ms``: the fail-safe
    current, ``FaultCmdTimeout`` set and one line on stderr), then sends the
    sensor frame; the status frame every ``--status-every`` samples.
lockstep
    Deterministic: after the host's first valid command it sends sample 0,
    then steps when the next valid command arrives and sends the next
    sample; no command within ``--lockstep-timeout-ms``: fail-safe step.

``--truth FILE.npz`` writes the true plant states of every sample when the
road ends (or at exit). Bad arguments: one line, exit 2.
"""
from __future__ import annotations

import argparse
import atexit
import gc
import os
from pathlib import Path
import select
import signal
import sys
import time

import numpy as np

__all__ = ['main']


#: The id of ``--flood-hz``'s frames: in no DBC of the project (a foreign device's).
FLOOD_ID = 0x7FF


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog='virtual_ecu', description='A damper ECU and the sensors '
                                'of one corner on slcan (a pseudo-terminal, a TCP port or a '
                                'Unix socket).')
    p.add_argument('--mode', choices=('realtime', 'lockstep'), default='realtime')
    p.add_argument('--rate', type=float, default=1000.0, help='sample rate (Hz)')
    p.add_argument('--duration', type=float, default=10.0, help='road length (s)')
    p.add_argument('--road', default='iso8608_C')
    p.add_argument('--speed', type=float, default=20.0, help='vehicle speed (m/s)')
    p.add_argument('--seed', type=int, default=0, help='road seed')
    p.add_argument('--sensor-seed', type=int, default=0, help='seed of sensor noise and bias')
    p.add_argument('--installation-ratio', type=float, default=0.0,
                   help='0: the value of the quarter-car file')
    p.add_argument('--damper-yaml', default='', help='damper file, either family (model: '
                   'bouc_wen or spencer; empty = the shipped one)')
    p.add_argument('--quarter-car-yaml', default='')
    p.add_argument('--watchdog-ms', type=float, default=20.0)
    p.add_argument('--failsafe-current', type=float, default=0.0, help='A')
    p.add_argument('--lockstep-timeout-ms', type=float, default=2000.0)
    p.add_argument('--status-every', type=int, default=10, help='samples per status frame')
    p.add_argument('--link', default='', help='symbolic link to the device to create')
    p.add_argument('--tcp', type=int, default=0, help='serve slcan on this TCP port instead')
    p.add_argument('--unix', default='', metavar='PATH',
                   help='serve slcan on a Unix socket at this path (mode 0600) instead')
    p.add_argument('--secret-file', default='', help='--tcp or --unix: clients must answer a '
                   'challenge with the secret in this file (mode 0600)')
    p.add_argument('--truth', default='', help='write the true states to this .npz')
    p.add_argument('--open-coil-at', type=float, default=-1.0,
                   help='inject an open coil at this time (s; -1 = never)')
    # A red-team case: another device on the bus flooding it with frames of a foreign id.
    p.add_argument('--flood-hz', type=float, default=0.0,
                   help='realtime: foreign-id frames per second from --flood-at (0 = none)')
    p.add_argument('--flood-at', type=float, default=2.0, help='flood start (s of samples)')
    p.add_argument('--flood-for', type=float, default=1.0, help='flood length (s)')
    # A real driver is its own microcontroller, never starved by the host; these let the
    # stand-in hold its clock on a loaded machine (mr_common.realtime; refused -> warning).
    p.add_argument('--realtime-priority', type=int, default=0,
                   help='SCHED_FIFO priority 1-98 (0 = off)')
    p.add_argument('--lock-memory', action='store_true', help='mlockall')
    p.add_argument('--cpu-dma-latency-us', type=int, default=-1,
                   help='hold /dev/cpu_dma_latency at this value (-1 = off)')
    return p


def _fail(text: str) -> int:
    print(f'virtual_ecu: error: {text}', file=sys.stderr, flush=True)
    return 2


#: Longest road the ECU allocates (samples): 5.6 h at 1 kHz, some 2 GB with --truth.
_MAX_SAMPLES = 2e7


def _check_options(args: argparse.Namespace) -> str | None:
    """Return what is wrong with the options (one line), or None."""
    for name, value, low, high, unit in (
            ('--rate', args.rate, 10.0, 5000.0, 'Hz'),
            ('--duration', args.duration, 0.002, 86400.0, 's'),
            ('--speed', args.speed, 0.1, 100.0, 'm/s'),
            ('--watchdog-ms', args.watchdog_ms, 0.1, 60000.0, 'ms'),
            ('--lockstep-timeout-ms', args.lockstep_timeout_ms, 1.0, 600000.0, 'ms'),
            ('--installation-ratio', args.installation_ratio, 0.0, 5.0, '(0 = the file)'),
            ('--status-every', args.status_every, 1, 100000, 'samples'),
            ('--tcp', args.tcp, 0, 65535, '(0 = a pseudo-terminal)'),
            ('--flood-hz', args.flood_hz, 0.0, 200000.0, 'frames/s'),
            ('--flood-at', args.flood_at, 0.0, 86400.0, 's'),
            ('--flood-for', args.flood_for, 0.0, 86400.0, 's'),
            ('--seed', args.seed, 0, 2 ** 31 - 1, ''),
            ('--sensor-seed', args.sensor_seed, 0, 2 ** 31 - 1, '')):
        if not (value == value and low <= value <= high):  # NaN fails both
            return f'{name} {value!r} is not allowed: in [{low:g}, {high:g}] {unit}'.rstrip()
    if args.duration * args.rate > _MAX_SAMPLES:  # refused before allocating the road
        return (f'--duration {args.duration:g} s at {args.rate:g} Hz is '
                f'{args.duration * args.rate:.3g} samples, more than {_MAX_SAMPLES:.0e}: run '
                'shorter or slower')
    if args.tcp and args.tcp < 1024 and os.geteuid() != 0:
        return f'--tcp {args.tcp}: ports below 1024 need root; take one in 1024-65535'
    if args.tcp and args.unix:
        return '--tcp and --unix are two lines: give one'
    if args.unix:
        from .ecu_port import unix_path_problem
        problem = unix_path_problem(args.unix)
        if problem:
            return problem
    if args.secret_file and not (args.tcp or args.unix):
        return '--secret-file applies to --tcp or --unix only (a pseudo-terminal is mode 0600)'
    if args.link:
        link = Path(args.link)
        if link.is_symlink():
            target = os.readlink(link)
            if not target.startswith(('/dev/pts/', 'socket://', 'unix://')):
                return (f'--link {args.link} is a link to {target!r}, not to a line: remove '
                        'it yourself or choose another path')
        elif link.exists():
            return (f'--link {args.link} exists and is not a link: it is never removed; '
                    'choose another path')
    return None


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    problem = _check_options(args)  # before the model loads: a bad option costs no seconds
    if problem:
        return _fail(problem)
    from mr_damper_plant.params import load_damper, load_quarter_car, ParameterError
    from mr_damper_plant.roads import make_road
    from mr_damper_plant.spencer import damper_for

    from .codec import CanCodec, SENSORS, STATUS
    from .ecu_port import EcuPort
    from .offline import make_ecu
    from .slcan import frame_line, SlcanDevice

    secret = None
    if args.secret_file:
        from .line_auth import read_secret
        try:
            secret = read_secret(args.secret_file)
        except ValueError as exc:
            return _fail(str(exc))
    from mr_common import realtime
    options = realtime.RealtimeOptions(realtime_priority=args.realtime_priority,
                                       lock_memory=args.lock_memory,
                                       cpu_dma_latency_us=args.cpu_dma_latency_us)
    try:
        options.check('option')
    except ValueError as exc:
        return _fail(' '.join(str(exc).split()))
    dt_s = 1.0 / args.rate
    try:
        damper = damper_for(load_damper(args.damper_yaml or None))
        overrides = ({'installation_ratio': args.installation_ratio}
                     if args.installation_ratio > 0 else {})
        car = load_quarter_car(args.quarter_car_yaml or None, **overrides)
        road = make_road(args.road, args.speed, args.duration, dt_s, args.seed)
        codec = CanCodec()
    except (ParameterError, ValueError, OSError) as exc:
        return _fail(' '.join(str(exc).split()))
    if not 0.0 <= args.failsafe_current <= damper.current_max_A:
        return _fail(f'--failsafe-current {args.failsafe_current:g} is not allowed: in '
                     f'[0, {damper.current_max_A:g}] A')
    try:
        ecu = make_ecu(car, damper, road, dt_s, args.sensor_seed, codec,
                       watchdog_ns=int(args.watchdog_ms * 1e6),
                       failsafe_current_A=args.failsafe_current,
                       status_every=args.status_every, record=bool(args.truth))
    except ValueError as exc:
        return _fail(' '.join(str(exc).split()))
    ecu.car.step_one(0.0, ecu.road[0], ecu.road[0])  # compile the kernels before the loop
    ecu.car.reset(ecu.road[0])
    applied = realtime.apply(options)  # kept: it holds /dev/cpu_dma_latency open
    # numba and numpy leave some 10^5 objects; a full collection scanning them stalled the
    # clock for 100 ms (measured: a 100.35 ms watchdog gap); frozen, a collection is short.
    gc.collect()
    gc.freeze()
    for warning in applied.warnings:
        print(f'virtual_ecu: warning: {warning}', file=sys.stderr, flush=True)
    try:
        port = EcuPort(args.tcp, secret, args.unix)
    except OSError as exc:
        return _fail(f'cannot open the port: {exc}')
    atexit.register(port.close)  # its socket file goes with it, on any way out
    link = Path(args.link) if args.link else None
    if link is not None:
        try:
            if link.is_symlink():  # a stale link to a line (checked above): replaced
                link.unlink()
            link.symlink_to(port.path)
        except OSError as exc:
            return _fail(f'--link {args.link}: {exc.strerror}')
    device = SlcanDevice()
    ids = codec.ids
    stop = []
    signal.signal(signal.SIGTERM, lambda *_: stop.append(1))
    signal.signal(signal.SIGINT, lambda *_: stop.append(1))
    print(f'virtual_ecu: slcan on {port.path}' + (f' (link {link})' if link else '')
          + f'; {args.mode} at {args.rate:g} Hz, {ecu.n_steps} steps of {args.road} at '
          f'{args.speed:g} m/s, seed {args.seed}, sensor seed {args.sensor_seed}', flush=True)
    truth_written = []

    def write_truth() -> None:
        if args.truth and not truth_written:
            truth_written.append(1)
            np.savez(args.truth, dt_s=dt_s, **ecu.truth_arrays())

    flood_line = frame_line(FLOOD_ID, bytes(8))
    flood_k = (int(round(args.flood_at * args.rate)),
               int(round((args.flood_at + args.flood_for) * args.rate)))
    flood_owed = [0.0]  # foreign frames due, carried from tick to tick
    flood_sent = [0]

    def send_sample() -> None:
        line = frame_line(ids[SENSORS], ecu.sensor_frame())
        if args.flood_hz and flood_k[0] <= ecu.k < flood_k[1]:
            flood_owed[0] += args.flood_hz / args.rate
            n = int(flood_owed[0])
            flood_owed[0] -= n
            flood_sent[0] += n
            line = flood_line * n + line  # the flood ahead of the sample, as on a busy bus
        port.write(line)
        if ecu.status_due():
            port.write(frame_line(ids[STATUS], ecu.status_frame()))

    dt_ns = int(round(1e9 / args.rate))
    lockstep = args.mode == 'lockstep'
    lock_ns = int(args.lockstep_timeout_ms * 1e6)
    open_coil_k = int(round(args.open_coil_at * args.rate)) if args.open_coil_at >= 0 else -1
    armed = False          # lockstep: the host's first command came
    awaiting_since = None  # lockstep: when the last sample went out
    sent_any = False
    next_tick = time.monotonic_ns()
    next_status = next_tick
    was_timed_out = True
    last_valid_ns = None
    while not stop:
        now = time.monotonic_ns()
        if lockstep:
            wait_ns = 10_000_000
            if awaiting_since is not None and now - awaiting_since >= lock_ns:
                if ecu.finished:
                    awaiting_since = None
                    write_truth()
                else:  # no answer: step with the fail-safe current, as the watchdog would
                    ecu.timed_out = True
                    ecu.fallback_steps += 1
                    ecu.step(ecu.failsafe_current)
                    send_sample()
                    awaiting_since = time.monotonic_ns()
            if now >= next_status and device.is_open and (ecu.finished or not armed):
                port.write(frame_line(ids[STATUS], ecu.status_frame()))
                next_status = now + 10_000_000
        else:
            wait_ns = max(0, next_tick - now)
            if now >= next_tick:
                if device.is_open:
                    if sent_any:
                        if ecu.k == open_coil_k:
                            ecu.open_coil = True
                        ecu.step(ecu.current_for_step(now))
                        if ecu.timed_out and not was_timed_out:
                            since = ('never' if last_valid_ns is None else
                                     f'{(now - last_valid_ns) * 1e-6:.2f} ms')
                            print(f'virtual_ecu: watchdog: no valid command for {since} '
                                  f'(limit {args.watchdog_ms:g} ms); fail-safe current '
                                  f'{args.failsafe_current:g} A', file=sys.stderr, flush=True)
                        was_timed_out = ecu.timed_out
                    send_sample()
                    sent_any = True
                    if ecu.finished:
                        write_truth()
                next_tick += dt_ns
                if now - next_tick > 100 * dt_ns:  # far behind (suspended): start afresh
                    next_tick = now + dt_ns
                continue
        port.check_handshake()
        ready, _, _ = select.select(port.fds(), [], [], min(wait_ns * 1e-9, 0.1))
        if not ready:
            continue
        data = port.read(ready)
        if not data:
            continue
        frames, reply = device.feed(data)
        port.write(reply)
        rx_ns = time.monotonic_ns()
        for frame_id, payload in frames:
            if not ecu.receive(frame_id, payload, rx_ns):
                continue
            last_valid_ns = rx_ns
            if not lockstep:
                if was_timed_out and sent_any:
                    print('virtual_ecu: valid commands again', file=sys.stderr, flush=True)
                was_timed_out = False
                continue
            if not armed:
                armed = True
                send_sample()
                awaiting_since = time.monotonic_ns()
            elif awaiting_since is not None:
                if ecu.finished:
                    awaiting_since = None
                    write_truth()
                    continue
                if ecu.k + 1 == open_coil_k:
                    ecu.open_coil = True
                ecu.step(ecu.commanded_current())
                send_sample()
                awaiting_since = time.monotonic_ns()
    write_truth()
    counts = ecu.counts.as_dict()
    print(f'virtual_ecu: {ecu.k} steps; commands rx {counts["frames_rx"]}, accepted '
          f'{counts["accepted"]}, dropped {counts["dropped"]}; slcan garbage {device.garbage}; '
          f'fail-safe steps {ecu.fallback_steps}; tx dropped {port.tx_dropped}', flush=True)
    if link is not None and link.is_symlink() and os.readlink(link) == port.path:
        link.unlink()  # ours: a later ECU may have replaced it
    port.close()
    if flood_sent[0]:
        print(f'virtual_ecu: flood: {flood_sent[0]} foreign-id frames (id 0x{FLOOD_ID:X}) '
              f'from sample {flood_k[0]} to {flood_k[1]}', flush=True)
    if port.refused or port.failed_auth:
        print(f'virtual_ecu: refused {port.refused} second client(s), {port.failed_auth} '
              'failed handshake(s)', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
