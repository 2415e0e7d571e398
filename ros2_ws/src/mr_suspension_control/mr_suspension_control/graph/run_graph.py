# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``run_graph`` (``make demo``): each controller in turn on the ROS 2 graph, recorded to MCAP.

For every law (default passive, skyhook, fuzzy) it starts the nodes as
separate processes exactly as ``ros2 run`` would (the console scripts in
``install/<pkg>/lib/<pkg>/`` with ``--ros-args -p ...``), or with
``--composed`` all in this process, runs them on a class C road, records
every contract topic to ``OUT/<law>.mcap``, stops every process with SIGINT
and waits for it. It then prints a side-by-side table computed *from the
recordings* (RMS body acceleration, suspension deflection = recorded stroke /
installation ratio, dynamic tyre load) with the plant's loop statistics and
the recorder's counts, and writes ``OUT/summary.json`` and ``OUT/runs.png``.

Default mode: **lockstep** at 1 kHz, 10 s simulated. Lockstep is
deterministic and gives exactly the offline simulator's figures (a test
holds them equal), whatever the load on the machine; its loop statistics are
throughput (steps/s) and round trip. ``--mode realtime`` runs the plant on a
steady-clock timer instead (1 kHz by default) and reports achieved rate,
round-trip percentiles, stale commands and the worst diagnostics level any
node reported (OK, WARN above 1 % stale in a period, ERROR above 10 % or on a
fail-safe fallback). ``--realtime-priority N`` (with ``--lock-memory``,
``--cpu-affinity``, ``--cpu-dma-latency-us``) starts the plant, controller and
inverse processes with SCHED_FIFO from their first instruction, which is what
holds 1 kHz across processes on a busy machine (docs/architecture.md, section 3);
the recorder stays at normal priority, off the loop's path.

Every process gets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and the domain
id (``--domain-id``, else ``$ROS_DOMAIN_ID``, else 42).
"""
from __future__ import annotations

import argparse
from dataclasses import replace
import json
import os
from pathlib import Path
import signal
import sys
import time
from typing import Any

from mr_common import runner
from mr_common.outputs import check_output_dir, OutputExists
from mr_damper_plant.params import load_damper, ParameterError
from mr_damper_plant.roads import ROAD_NAMES

from . import full_vehicle_run
from .bridge import ECU_LINES
from .in_process import GraphConfig, run_in_process
from .separate import (COMPOSABLE, COMPOSABLE_BRIDGE, inverse_available, RECORDER_NICE,
                       ros_value, run_separate)
from .summary import plot_runs, plot_spectra, summarise, table
from ..laws.gains import DEFAULT_PROFILE, tuned_defaults
from ..laws.registry import ALIASES, get_law, NODE_LAWS

__all__ = ['main', 'Stopped']


class Stopped(BaseException):
    """SIGTERM or SIGHUP reached run_graph: stop every child, finish the recordings."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _on_stop_signal(signum: int, _frame: Any) -> None:
    raise Stopped(signum)


def main(argv: list[str] | None = None) -> int:
    runner.interrupt_on_sigint()
    parser = argparse.ArgumentParser(
        prog='run_graph', description='Run the mrsus ROS 2 graph for each law on a class C road, '
        'record every topic to MCAP and compare the laws from the recordings.')
    parser.add_argument('--out', type=Path, default=Path('results/demo'),
                        help='output directory (default: results/demo)')
    parser.add_argument('--force', action='store_true',
                        help='overwrite the files of an earlier run in --out')
    parser.add_argument('--laws', default=None,  # passive,skyhook,fuzzy (full: + modal)
                        help=f'comma-separated laws, of {",".join(NODE_LAWS)} '
                        f'({", ".join(f"{a} = {n}" for a, n in ALIASES.items())})')
    parser.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep')
    parser.add_argument('--rate', type=float, default=1000.0, help='loop rate (Hz), default 1000')
    parser.add_argument('--duration', type=float, default=10.0, help='simulated seconds per law')
    parser.add_argument('--road', default='iso8608_C', choices=ROAD_NAMES)  # before any node
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--speed', type=float, default=None,
                        help="m/s (default: the tuned gains profile's speed)")
    parser.add_argument('--installation-ratio', type=float, default=None,
                        help="default: the tuned gains profile's ratio")
    parser.add_argument('--gains-profile', default=None,
                        help=f'default: {DEFAULT_PROFILE} (the quarter car; the full vehicle: the '
                        "gains file's default_profile)")
    parser.add_argument('--weights', default=None, help='inverse-model weights (default shipped)')
    parser.add_argument('--damper', default=None, metavar='FILE',
                        help='damper file of plant (with --plant bridge: virtual ECU and '
                        "estimator) and controller, either family (default: the paper's); give "
                        'the inverse trained on it with --weights')
    parser.add_argument('--gains', default=None, metavar='FILE',
                        help='gains file of the controller (default: the shipped tuned_gains)')
    parser.add_argument('--profile', default=None, metavar='DIR',
                        help='a damper profile folder (calibrate_damper --out DIR, or the '
                        'shipped one): its damper, inverse and gains, verified by SHA-256; '
                        'not with --damper, --weights or --gains')
    parser.add_argument('--composed', action='store_true',
                        help='run all nodes in this process instead of one process each')
    parser.add_argument('--compose', default='', metavar='NODES',
                        help='one process per node, but these (comma-separated, of '
                        f'{",".join(COMPOSABLE)}) together in one mrsus_container process, '
                        'talking over its intra-process bus (e.g. controller_node,inverse_node; '
                        'with --plant bridge bridge_node in place of plant_node)')
    parser.add_argument('--no-intra-process', dest='intra_process', action='store_false',
                        help='with --composed: send every message through DDS instead of '
                        "the process's intra-process bus (for comparison)")
    parser.add_argument('--domain-id', type=int, default=None)
    parser.add_argument('--live', type=int, nargs='?', const=8765, default=None, metavar='PORT',
                        help='also serve the topics to Foxglove on ws://127.0.0.1:PORT '
                        '(default 8765) while the runs go: one server for every law, '
                        "fed by each law's recorder (throttled); a client stays connected "
                        'and subscribed across the laws')
    rt = parser.add_argument_group(
        'realtime options of the plant, controller and inverse processes (not the recorder); '
        'applied at process start, each falls back with a warning where the OS refuses')
    rt.add_argument('--realtime-priority', type=int, default=0, metavar='N',
                    help='SCHED_FIFO priority 1-98 (0 = off, the default)')
    rt.add_argument('--lock-memory', action='store_true', help='mlockall in each loop process')
    rt.add_argument('--cpu-affinity', default='', metavar='CORES',
                    help='cores of the loop processes, comma-separated (default: any)')
    rt.add_argument('--cpu-dma-latency-us', type=int, default=-1, metavar='US',
                    help='hold /dev/cpu_dma_latency at this value while running (-1 = off)')
    rt.add_argument('--recorder-nice', type=int, default=None, metavar='N',
                    help='niceness of the recorder process, -20-19 (default: -10 with '
                    '--realtime-priority, so a background job does not starve it; else as it '
                    'is)')
    parser.add_argument('--timeout', type=float, default=300.0, help='per law, seconds')
    parser.add_argument('--plant', choices=('sim', 'bridge'), default='sim',
                        help='sim: plant_node; bridge: virtual_ecu + bridge_node (lifecycle) '
                        'on slcan, states estimated from the virtual sensors')
    parser.add_argument('--sensor-seed', type=int, default=0,
                        help='--plant bridge: seed of the sensor noise and bias')
    parser.add_argument('--ecu-line', choices=ECU_LINES, default='pty',
                        help='--plant bridge: the serial line the virtual ECU serves slcan on: '
                        'a pseudo-terminal (as a USB adapter), a loopback TCP port (pyserial '
                        'URL socket://127.0.0.1:PORT) or a Unix socket of mode 0600 (URL '
                        'unix://PATH)')
    full_vehicle_run.add_arguments(parser)
    args = parser.parse_args(argv)
    if args.recorder_nice is not None and (args.vehicle == 'full' or args.composed):
        parser.error('--recorder-nice sets the niceness of the recorder in its own process: '
                     'drop it with --vehicle full or --composed (the recorder shares a process)')
    if args.vehicle == 'full':
        return _stoppable(lambda: full_vehicle_run.run(args, parser), args.out)
    if args.profile is not None:
        _apply_profile(args, parser)
    # One default with make demo and the README: the calibrated vehicle (its speed and
    # ratio go to every node below, so plant and controller agree).
    args.gains_profile = args.gains_profile or DEFAULT_PROFILE
    if args.damper is not None:  # either family, on the simulated plant or the bridge
        try:
            load_damper(args.damper)
        except ParameterError as exc:
            parser.error(f'--damper: {" ".join(str(exc).split())}')
    if args.plant == 'bridge' and args.composed:
        parser.error('--plant bridge runs one process per node; drop --composed')
    if args.ecu_line != 'pty' and args.plant != 'bridge':
        parser.error("--ecu-line is the virtual ECU's line: it needs --plant bridge")
    compose = tuple(n.strip() for n in args.compose.split(',') if n.strip())
    allowed = COMPOSABLE_BRIDGE if args.plant == 'bridge' else COMPOSABLE
    if compose and (args.composed or set(compose) - set(allowed) or len(compose) < 2):
        parser.error(f'--compose takes two or more of {",".join(allowed)}, without '
                     f'--composed; got {args.compose!r}')

    laws = [ALIASES.get(law.strip(), law.strip())
            for law in (args.laws or 'passive,skyhook,fuzzy').split(',') if law.strip()]
    unknown = [law for law in laws if law not in NODE_LAWS]
    if unknown or not laws:
        parser.error(f'unknown law(s) {unknown}; choose from {list(NODE_LAWS)}')
    rate = args.rate
    options = {'realtime_priority': args.realtime_priority, 'lock_memory': args.lock_memory,
               'cpu_affinity': args.cpu_affinity, 'cpu_dma_latency_us': args.cpu_dma_latency_us}
    try:
        from mr_common.realtime import from_ros_args
        from_ros_args(['--ros-args'] + [a for k, v in options.items()
                                        for a in ('-p', f'{k}:={ros_value(v)}')], 'run_graph')
    except ValueError as exc:
        parser.error(' '.join(str(exc).split()))
    recorder_nice = (args.recorder_nice if args.recorder_nice is not None
                     else RECORDER_NICE if args.realtime_priority > 0 else 0)
    try:
        from mr_common.realtime import RealtimeOptions
        RealtimeOptions(nice=recorder_nice).check('option')
    except ValueError as exc:
        parser.error(' '.join(str(exc).split()).replace("'nice'", '--recorder-nice'))
    if not (10.0 <= rate <= 5000.0):
        parser.error(f'--rate must lie in [10, 5000] Hz, got {rate:g}')
    try:
        domain = args.domain_id if args.domain_id is not None else int(
            os.environ.get('ROS_DOMAIN_ID', '42'))
    except ValueError:
        parser.error(f"ROS_DOMAIN_ID = {os.environ.get('ROS_DOMAIN_ID')!r} is not an integer")
    if not 0 <= domain <= 232:  # Fast DDS cannot form its ports above 232
        parser.error(f'ROS domain id {domain} is outside 0-232; pick one in that range')
    if not args.duration > 0 or args.timeout <= 0:
        parser.error(f'--duration and --timeout must be > 0, got {args.duration:g} and '
                     f'{args.timeout:g}')
    try:
        defaults = tuned_defaults(args.gains, args.gains_profile)
    except ParameterError as exc:
        parser.error(' '.join(str(exc).split()))
    speed = args.speed if args.speed is not None else defaults.speed_m_per_s
    ratio = (args.installation_ratio if args.installation_ratio is not None
             else defaults.installation_ratio)
    # The nodes' own ranges, checked before any node starts (plant_node and controller_node)
    if speed is not None and not 0.1 <= speed <= 100.0:
        parser.error(f'--speed must lie in [0.1, 100] m/s, got {speed:g}')
    if ratio is not None and not 1e-3 <= ratio <= 5.0:
        parser.error(f'--installation-ratio must lie in [0.001, 5], got {ratio:g}')
    have_inverse, why = inverse_available(args.weights)
    if not have_inverse and any(get_law(law).force for law in laws):
        print(f'run_graph: error: the force laws need the inverse model: {why}', file=sys.stderr)
        return 2
    out: Path = args.out
    try:  # before any node starts: an earlier run's files are never replaced unasked
        check_output_dir(out, args.force, ('summary.json', 'runs.png', 'spectra.png',
                                           *(f'{law}/{law}.mcap' for law in laws),
                                           *(f'{law}/metadata.yaml' for law in laws)))
        out.mkdir(parents=True, exist_ok=True)
    except (OutputExists, OSError, ValueError) as exc:
        parser.error(' '.join(str(exc).split()))
    how = ('composed in one process' if args.composed else
           f'one process per node, {"+".join(compose)} in one' if compose
           else 'one process per node')
    print(f'run_graph: mode {args.mode} at {rate:g} Hz ({how}), {args.duration:g} s of '
          f'{args.road} per law, seed {args.seed}; laws {", ".join(laws)}; ROS domain {domain}')
    speed_text = f'{speed:g} m/s' if speed is not None else "the plant's default speed"
    ratio_text = f'{ratio:g}' if ratio is not None else "quarter_car.yaml's"
    print(f'  vehicle: {speed_text}, installation ratio {ratio_text}; gains from '
          f'{defaults.source}')
    if args.mode == 'lockstep':
        print('  lockstep: deterministic, figures equal the offline simulator; loop figures '
              'are throughput and round trip')
    else:
        print('  realtime: steady-clock plant timer; loop figures are achieved rate, round '
              'trip and stale commands')
    base = GraphConfig(mode=args.mode, duration_s=args.duration, loop_rate_hz=rate,
                       overwrite=args.force, road=args.road, seed=args.seed, speed_m_per_s=speed,
                       installation_ratio=ratio, weights=args.weights,
                       gains_yaml=args.gains, damper_yaml=args.damper,
                       gains_profile=args.gains_profile, with_inverse=False,
                       realtime={k: v for k, v in options.items()
                                 if v not in (0, False, '', -1)},
                       intra_process=args.intra_process, compose=compose,
                       recorder_realtime=({'nice': recorder_nice}
                                          if recorder_nice and not args.composed else {}))
    records: dict[str, Path] = {}
    t_all = time.monotonic()
    hub = None
    if args.live is not None:
        if not 0 < args.live < 65536:
            parser.error(f'--live port must lie in 1-65535, got {args.live}')
        # One server for every law (recording.live_hub), fed by each law's recorder from the
        # messages it receives anyway: no extra reader on the loop's topics.
        from ..recording.live_hub import contract_channels, LiveHub
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'  # its node, as graph_env's
        try:
            hub = LiveHub('127.0.0.1', args.live, domain, ['controller_node'],
                          'bridge_node' if args.plant == 'bridge' else None,
                          simulated_time=args.mode == 'lockstep',
                          topics=contract_channels(args.plant == 'bridge'))
        except ValueError as exc:
            parser.error(f'--live: {exc}')
        base = replace(base, extra={'recorder_node': {'live_port': hub.port,
                                                      'live_feed': hub.feed_address}})
        print(f'  live view: Foxglove -> open connection -> ws://127.0.0.1:{hub.port}, one '
              f'server for every law (layout: config/foxglove_layout.json)')
    try:
        return _stoppable(lambda: _run_laws(args, laws, base, domain, out, records, t_all,
                                            rate, speed, ratio, defaults, options), out)
    finally:
        if hub is not None:
            hub.stop()


def _apply_profile(args: argparse.Namespace, parser: argparse.ArgumentParser) -> None:
    """Take damper, weights, gains and gains profile from a verified profile folder."""
    from mr_common.damper_profile import profile_into_args
    if args.damper or args.weights or args.gains:
        parser.error('--profile gives the damper, the weights and the gains: drop --damper, '
                     '--weights and --gains (or --profile)')
    profile = profile_into_args(args, parser, '--profile')
    args.gains_profile = args.gains_profile or profile.gains_profile


def _stoppable(run, out: Path) -> int:
    """
    Return ``run()``, with SIGTERM and SIGHUP handled like SIGINT (exit 128 + signal).

    By the time a stop lands here the graph's clean-up has stopped every child with SIGINT
    (the recorders finished their files).
    """
    previous = {sig: signal.signal(sig, _on_stop_signal)
                for sig in (signal.SIGTERM, signal.SIGHUP)}
    try:
        return run()
    except (Stopped, KeyboardInterrupt) as exc:
        signum = exc.signum if isinstance(exc, Stopped) else signal.SIGINT
        print(f'run_graph: stopped by {signal.Signals(signum).name}; every node stopped, the '
              f'recordings so far are in {out}', file=sys.stderr)
        return 128 + int(signum)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _run_laws(args, laws, base, domain, out, records, t_all, rate, speed, ratio, defaults,
              options) -> int:
    """Run each law in turn, then summarise (the body of :func:`main`)."""
    truths: dict[str, Path] = {}  # --plant bridge: the ECU's record of the true plant
    for law in laws:
        path = out / law / f'{law}.mcap'  # one folder per run: a rosbag2 bag
        cfg = replace(base, law=law, record=str(path))
        t0 = time.monotonic()
        try:
            if args.plant == 'bridge':
                from .bridge import run_separate_bridge
                truths[law] = run_separate_bridge(cfg, domain, out / 'logs', args.timeout,
                                                  args.sensor_seed, args.ecu_line)['truth']
            elif args.composed:
                os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
                run_in_process(cfg, domain_id=domain, timeout_s=args.timeout)
            else:
                run_separate(cfg, domain, out / 'logs', timeout_s=args.timeout)
        except (RuntimeError, TimeoutError, FileNotFoundError) as exc:
            print(f'run_graph: error: {law}: {exc}', file=sys.stderr)
            return 1
        records[law] = path
        print(f'  {law}: done in {time.monotonic() - t0:.1f} s -> {path}')
    meta = {'mode': args.mode, 'loop_rate_hz': rate, 'duration_s': args.duration,
            'road': args.road, 'seed': args.seed, 'speed_m_per_s': speed,
            'installation_ratio': ratio, 'processes': 'composed' if args.composed else 'separate',
            'intra_process': bool(args.composed and args.intra_process),
            'compose': list(base.compose),
            'gains': defaults.source, 'ros_domain_id': domain, 'plant': args.plant,
            'damper': args.damper, 'weights': args.weights, 'profile': args.profile,
            'realtime_options': {k: v for k, v in options.items() if v not in (0, False, '', -1)}}
    if args.plant == 'bridge':
        meta['sensor_seed'] = args.sensor_seed
        meta['ecu_line'] = args.ecu_line
    summary = summarise(records, meta)
    if args.plant == 'bridge':
        from .bridge import bridge_entry
        for law, path in records.items():
            summary['laws'][law].update(bridge_entry(path, truths[law], args.mode))
    (out / 'summary.json').write_text(json.dumps(summary, indent=2, default=float) + '\n')
    plot_runs(records, out / 'runs.png')
    plot_spectra(records, out / 'spectra.png')
    print()
    print(table(summary))
    if args.plant == 'bridge':
        from .bridge import bridge_table
        print()
        print(bridge_table(summary))
    print()
    print(f'run_graph: {len(laws)} runs in {time.monotonic() - t_all:.1f} s; wrote '
          f'{out / "summary.json"}, {out / "runs.png"}, {out / "spectra.png"} and the '
          'recordings (one rosbag2 folder per law)')
    return _degraded_exit(summary)


def _degraded_exit(summary: dict[str, Any]) -> int:
    """Return 3 (and say why) when a run's worst diagnostics level was ERROR, else 0."""
    degraded = {law: entry['loop'] for law, entry in summary['laws'].items()
                if entry['loop'].get('diagnostics_level') == 'ERROR'}
    for law, loop in degraded.items():
        causes = '; '.join(f'{name}: {message}'
                           for name, message in loop.get('diagnostics_errors', {}).items())
        print(f'run_graph: error: {law}: worst diagnostics level ERROR '
              f'({causes or "see /diagnostics in the recording"}); the results are written, '
              'but this run was degraded', file=sys.stderr)
    return 3 if degraded else 0


if __name__ == '__main__':
    sys.exit(main())
