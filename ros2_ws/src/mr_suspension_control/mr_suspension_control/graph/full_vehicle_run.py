# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``run_graph --vehicle full``: each law on the four-corner graph, recorded, compared.

For every law of ``--laws`` (default passive, skyhook, fuzzy and the modal law
``modal_skyhook``) it runs the full-vehicle graph of :mod:`.full_vehicle_graph` on a
two-track road (class C by default; ``pothole`` is the one-sided pothole, ``bump`` the
full-width bump), composed in this process (``--composed``) or one process per node
(``ros2 run`` with ``-r __ns:=/<corner>``, one plant), lockstep or realtime, and records
every full-vehicle topic to ``OUT/<law>/<law>.mcap``. From the recordings it writes
``OUT/summary.json``: per law the RMS heave, pitch and roll acceleration, the seat-point
acceleration (RMS, Wk RMS, VDV), per-corner RMS deflection and dynamic tyre load, the
plant's per-corner stale and fallback figures, the recorder's counts and the reduction
against passive (positive = better), and ``OUT/modal.png`` (the body's modal responses).

Bad input is one line, exit 2, nothing written: a full-vehicle file with missing or
negative values, a foreign damper file at a corner, a corner with no controller
(``--corners`` leaves it out: the plant waits ``--start-timeout`` s, then names it).
"""
from __future__ import annotations

import argparse
import json
import math
import os
from pathlib import Path
import shutil
import sys
import time
from typing import Any

from mr_common.outputs import check_output_dir

__all__ = ['add_arguments', 'run', 'summarise_full', 'DEFAULT_FULL_LAWS', 'REDUCED']

#: ``--laws`` of ``--vehicle full`` when none are given.
DEFAULT_FULL_LAWS = 'passive,skyhook,fuzzy,modal_skyhook'
#: Figures of ``summary.json`` that get a reduction against passive.
REDUCED = ('rms_heave_accel', 'rms_pitch_accel', 'rms_roll_accel', 'rms_seat_accel',
           'seat_wk_rms_accel', 'seat_vdv', 'rms_deflection_max_corner',
           'rms_tire_load_max_corner')


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """``--vehicle`` and the options only ``--vehicle full`` takes (one group)."""
    group = parser.add_argument_group('full vehicle (--vehicle full: four corners, modal law)')
    group.add_argument('--vehicle', choices=('quarter', 'full'), default='quarter',
                       help='quarter: one corner (default); full: the 7-DOF car, a controller '
                       f'(and inverse) per corner or the modal law; --laws default '
                       f'{DEFAULT_FULL_LAWS}')
    group.add_argument('--full-vehicle-yaml', default='', metavar='FILE',
                       help="full-vehicle file ('' = the shipped full_vehicle.yaml)")
    group.add_argument('--corners', default='', metavar='LIST',
                       help='corners given a controller (default all four); a corner left '
                       'out makes the plant wait --start-timeout s, then name it (exit 2)')
    group.add_argument('--start-timeout', type=float, default=30.0, metavar='S',
                       help='how long the plant waits for every corner (s, default 30)')


def _fail(message: str) -> int:
    print(f'run_graph: error: {" ".join(str(message).split())}', file=sys.stderr)
    return 2


def run(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """``run_graph --vehicle full`` (after argument parsing)."""
    from mr_damper_plant.full_vehicle import CORNERS, load_corner_dampers, load_full_vehicle
    from mr_damper_plant.params import ParameterError
    from mr_damper_plant.two_track import TWO_TRACK_ROAD_NAMES

    from .separate import inverse_available
    from ..laws.gains import tuned_defaults
    from ..laws.registry import ALIASES, get_law, NODE_LAWS, VEHICLE_LAWS

    for flag, given in (('--plant bridge', args.plant != 'sim'), ('--live', args.live),
                        ('--installation-ratio (per corner in the full-vehicle file)',
                         args.installation_ratio is not None)):
        if given:
            parser.error(f'{flag} is not for --vehicle full')
    known = tuple(NODE_LAWS) + tuple(VEHICLE_LAWS)
    laws = [ALIASES.get(law.strip(), law.strip())
            for law in (args.laws or DEFAULT_FULL_LAWS).split(',') if law.strip()]
    unknown = [law for law in laws if law not in known]
    if unknown or not laws:
        parser.error(f'unknown law(s) {unknown}; choose from {list(known)}')
    if args.road not in TWO_TRACK_ROAD_NAMES:
        parser.error(f'--road {args.road!r} has no two-track form; choose from '
                     f'{list(TWO_TRACK_ROAD_NAMES)}')
    if not 10.0 <= args.rate <= 5000.0:
        parser.error(f'--rate must lie in [10, 5000] Hz, got {args.rate:g}')
    if not args.duration > 0 or args.timeout <= 0 or args.start_timeout < 0:
        parser.error('--duration and --timeout must be > 0, --start-timeout >= 0')
    corners = tuple(c.strip() for c in args.corners.split(',') if c.strip()) or CORNERS
    if set(corners) - set(CORNERS):
        parser.error(f'--corners {sorted(set(corners) - set(CORNERS))}: not corners of '
                     f'{list(CORNERS)}')
    options = {'realtime_priority': args.realtime_priority, 'lock_memory': args.lock_memory,
               'cpu_affinity': args.cpu_affinity, 'cpu_dma_latency_us': args.cpu_dma_latency_us}
    realtime = {k: v for k, v in options.items() if v not in (0, False, '', -1)}
    try:
        domain = args.domain_id if args.domain_id is not None else int(
            os.environ.get('ROS_DOMAIN_ID', '42'))
    except ValueError:
        parser.error(f"ROS_DOMAIN_ID = {os.environ.get('ROS_DOMAIN_ID')!r} is not an integer")
    if not 0 <= domain <= 232:
        parser.error(f'ROS domain id {domain} is outside 0-232; pick one in that range')
    # Bad files: one line, exit 2, before anything is written.
    try:
        vp = load_full_vehicle(args.full_vehicle_yaml or None)
        load_corner_dampers(vp)
        defaults = tuned_defaults(None, args.gains_profile)
    except (ParameterError, OSError) as exc:
        return _fail(exc)
    if any(get_law(law).force for law in laws):
        ok, why = inverse_available(args.weights)
        if not ok:
            return _fail(f'the force laws need the inverse model: {why}')
    speed = args.speed if args.speed is not None else (defaults.speed_m_per_s or 20.0)
    out: Path = args.out
    try:  # before any node starts: an earlier run's files are never replaced unasked
        check_output_dir(out, args.force, ('summary.json', 'modal.png',
                                           *(f'{law}/{law}.mcap' for law in laws),
                                           *(f'{law}/metadata.yaml' for law in laws)))
    except ValueError as exc:
        return _fail(exc)
    created = [] if out.exists() else [out]
    how = 'composed in one process' if args.composed else 'one process per node'
    print(f'run_graph: full vehicle, mode {args.mode} at {args.rate:g} Hz ({how}), '
          f'{args.duration:g} s of two-track {args.road} at {speed:g} m/s per law, seed '
          f'{args.seed}; laws {", ".join(laws)}; ROS domain {domain}')
    if args.composed:
        os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        os.environ['ROS_DOMAIN_ID'] = str(domain)
    from .full_vehicle import (FullVehicleConfig, FullVehicleGraphError,
                               run_full_vehicle_in_process, run_full_vehicle_separate)
    if not args.composed and not (out / 'logs').exists():
        created.append(out / 'logs')
    records: dict[str, Path] = {}
    t_all = time.monotonic()
    for law in laws:
        path = out / law / f'{law}.mcap'
        if not path.parent.exists():
            created.append(path.parent)
        cfg = FullVehicleConfig(
            law=law, mode=args.mode, duration_s=args.duration, road=args.road, seed=args.seed,
            speed_m_per_s=speed, loop_rate_hz=args.rate,
            full_vehicle_yaml=args.full_vehicle_yaml, corners=corners,
            gains_profile=args.gains_profile, weights=args.weights, record=str(path),
            start_timeout_s=args.start_timeout, realtime=realtime, overwrite=args.force,
            intra_process=args.intra_process,
            run_metadata={'gains': defaults.source, 'road': args.road})
        t0 = time.monotonic()
        try:
            if args.composed:
                run_full_vehicle_in_process(cfg, timeout_s=args.timeout)
            else:
                run_full_vehicle_separate(cfg, domain, out / 'logs', timeout_s=args.timeout)
        except FullVehicleGraphError as exc:
            for folder in reversed(created):  # only what this run made
                shutil.rmtree(folder, ignore_errors=True)
            return _fail(f'{law}: {exc}')
        except (RuntimeError, TimeoutError, FileNotFoundError, ValueError) as exc:
            print(f'run_graph: error: {law}: {exc}', file=sys.stderr)
            return 1
        records[law] = path
        print(f'  {law}: done in {time.monotonic() - t0:.1f} s -> {path}')
    meta = {'vehicle': 'full', 'mode': args.mode, 'loop_rate_hz': args.rate,
            'duration_s': args.duration, 'road': args.road, 'seed': args.seed,
            'speed_m_per_s': speed, 'processes': 'composed' if args.composed else 'separate',
            'intra_process': bool(args.composed and args.intra_process),
            'full_vehicle_yaml': args.full_vehicle_yaml or 'shipped full_vehicle.yaml',
            'corners': list(CORNERS), 'gains': defaults.source, 'ros_domain_id': domain,
            'realtime_options': realtime}
    summary = summarise_full(records, meta)
    (out / 'summary.json').write_text(json.dumps(summary, indent=2, default=float) + '\n')
    _plot_modal(records, out / 'modal.png')
    print()
    print(_table(summary))
    print()
    print(f'run_graph: {len(laws)} full-vehicle runs in {time.monotonic() - t_all:.1f} s; '
          f'wrote {out / "summary.json"}, {out / "modal.png"} and the recordings')
    return 0


def summarise_full(records: dict[str, Path], meta: dict[str, Any]) -> dict[str, Any]:
    """Figures of each full-vehicle recording (from the MCAP files) and the loop statistics."""
    from mr_damper_plant.full_vehicle import CORNERS

    from ..recording.full_vehicle import load_full_vehicle_run
    laws: dict[str, Any] = {}
    for law, path in records.items():
        run = load_full_vehicle_run(path)
        loop = run.loop()
        levels = [v.get('worst_level') for v in run.nodes.values()]
        order = ('OK', 'WARN', 'ERROR')
        known = [order.index(v) for v in levels if v in order]
        laws[law] = {
            **run.metrics(),
            'samples': int(run.stamp_ns.size),
            'loop': {'achieved_rate_hz': loop.get('achieved_rate_hz'),
                     'steps': loop.get('steps'),
                     'stale_fraction_max_corner': loop.get('stale_fraction_max_corner'),
                     'fallback': loop.get('fallback'),
                     'stale_fraction_corner': [loop.get(f'{c}.stale_fraction') for c in CORNERS],
                     'fallback_corner': [loop.get(f'{c}.fallback') for c in CORNERS],
                     'rtt_p99_ms_corner': [loop.get(f'{c}.rtt_p99_ms') for c in CORNERS],
                     'resent_corner': [loop.get(f'{c}.resent') for c in CORNERS],
                     'diagnostics_level': order[max(known)] if known else 'unknown'},
            'recorder': {k: int(run.recorder.get(k, -1))
                         for k in ('received', 'written', 'missing')},
            'recording': str(path),
        }
    passive = laws.get('passive')
    if passive:
        for entry in laws.values():
            entry['reduction_vs_passive_percent'] = {
                k: 100.0 * (1.0 - entry[k] / passive[k]) if passive[k] else math.nan
                for k in REDUCED}
    return {**meta, 'laws': laws}


def _table(summary: dict[str, Any]) -> str:
    laws = summary['laws']
    names = list(laws)
    width = max(13, *(len(n) + 2 for n in names))
    rows = [('RMS heave acceleration (m/s^2)', 'rms_heave_accel', '{:.4f}', 1.0),
            ('RMS pitch acceleration (rad/s^2)', 'rms_pitch_accel', '{:.4f}', 1.0),
            ('RMS roll acceleration (rad/s^2)', 'rms_roll_accel', '{:.4f}', 1.0),
            ('seat RMS acceleration (m/s^2)', 'rms_seat_accel', '{:.4f}', 1.0),
            ('seat Wk RMS acceleration (m/s^2)', 'seat_wk_rms_accel', '{:.4f}', 1.0),
            ('seat VDV (m/s^1.75)', 'seat_vdv', '{:.4f}', 1.0),
            ('RMS deflection, worst corner (mm)', 'rms_deflection_max_corner', '{:.3f}', 1e3),
            ('RMS tyre load, worst corner (N)', 'rms_tire_load_max_corner', '{:.1f}', 1.0)]
    lines = ['quantity'.ljust(36) + ''.join(n.rjust(width) for n in names)]
    for label, key, fmt, scale in rows:
        lines.append(label.ljust(36) + ''.join(fmt.format(laws[n][key] * scale).rjust(width)
                                               for n in names))
        if 'passive' in laws:
            lines.append('  reduction vs passive (%, + better)'.ljust(36) + ''.join(
                f"{laws[n]['reduction_vs_passive_percent'][key]:+.2f}".rjust(width)
                for n in names))
    rate_label = ('loop rate achieved (Hz)' if summary['mode'] == 'realtime'
                  else 'lockstep throughput (steps/s)')
    for label, key, fmt, scale in ((rate_label, 'achieved_rate_hz', '{:.0f}', 1.0),
                                   ('stale, worst corner (%)', 'stale_fraction_max_corner',
                                    '{:.2f}', 100.0),
                                   ('fail-safe fallbacks', 'fallback', '{:.0f}', 1.0)):
        cells = []
        for n in names:
            value = laws[n]['loop'].get(key)
            cells.append(('-' if not isinstance(value, (int, float)) else
                          fmt.format(value * scale)).rjust(width))
        lines.append(label.ljust(36) + ''.join(cells))
    lines.append('worst diagnostics level'.ljust(36) + ''.join(
        str(laws[n]['loop']['diagnostics_level']).rjust(width) for n in names))
    lines.append('recorder received / written'.ljust(36) + ''.join(
        f"{laws[n]['recorder']['received']}/{laws[n]['recorder']['written']}".rjust(width)
        for n in names))
    return '\n'.join(lines)


def _plot_modal(records: dict[str, Path], path: Path) -> None:
    """Plot the body's modal responses (heave, pitch, roll acceleration) and the seat, per law."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from ..recording.full_vehicle import load_full_vehicle_run
    fig, axes = plt.subplots(4, 1, figsize=(10, 9), sharex=True)
    labels = ('heave acceleration (m/s$^2$)', 'pitch acceleration (rad/s$^2$)',
              'roll acceleration (rad/s$^2$)', 'seat acceleration (m/s$^2$)')
    for law, rec in records.items():
        run = load_full_vehicle_run(rec)
        t = (run.stamp_ns - run.stamp_ns[0]) * 1e-9 if run.stamp_ns.size else run.stamp_ns
        for i in range(3):
            axes[i].plot(t, run.modal_acceleration[i], lw=0.7, label=law)
        axes[3].plot(t, run.seat_acceleration, lw=0.7, label=law)
    for ax, label in zip(axes, labels):
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel('time (s)')
    axes[0].legend(loc='upper right', ncol=len(records), fontsize=8)
    axes[0].set_title('mrsus full vehicle, recorded runs (from the MCAP files)')
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
