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
import math
import os
from pathlib import Path
import shutil
import signal
import sys
import time
from typing import Any, Sequence

from mr_common.outputs import check_output_dir, OutputExists
from mr_damper_plant.params import ParameterError
from mr_damper_plant.roads import ROAD_NAMES

from . import full_vehicle_run
from .in_process import composed_recorder, GraphConfig, node_parameters, run_in_process
from .processes import NodeProcesses
from ..laws.gains import DEFAULT_PROFILE, tuned_defaults
from ..laws.registry import ALIASES, get_law, NODE_LAWS, RECOMMENDED

__all__ = ['main', 'run_separate', 'summarise', 'find_executable', 'NODE_PACKAGES']

#: Node (console script) -> package.
NODE_PACKAGES = {'plant_node': 'mr_damper_plant', 'inverse_node': 'mr_inverse_model',
                 'controller_node': 'mr_suspension_control',
                 'recorder_node': 'mr_suspension_control',
                 'live_view': 'mr_suspension_control', 'bridge_node': 'mr_damper_bridge',
                 'virtual_ecu': 'mr_damper_bridge', 'lifecycle_drive': 'mr_damper_bridge',
                 'full_vehicle_node': 'mr_damper_plant',
                 'modal_controller_node': 'mr_suspension_control',
                 'mrsus_container': 'mr_suspension_control'}
_START_ORDER = ('recorder_node', 'controller_node', 'inverse_node', 'plant_node')


def find_executable(node: str) -> str:
    """Where ``ros2 run PKG NODE`` would find the node: PREFIX/lib/PKG/NODE on the ament path."""
    package = NODE_PACKAGES[node]
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        if prefix:
            candidate = Path(prefix) / 'lib' / package / node
            if candidate.is_file() and os.access(candidate, os.X_OK):
                return str(candidate)
    found = shutil.which(node)
    if found:
        return found
    raise FileNotFoundError(f'{node}: not found under lib/{package} of AMENT_PREFIX_PATH nor on '
                            f'PATH; run `make setup` and `. scripts/env.sh`')


def _ros_value(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(_ros_value(v) for v in value) + ']'
    if isinstance(value, str):
        return json.dumps(value) if value == '' or any(ch in value for ch in ' :[],#') \
            else value
    return str(value)


def node_command(node: str, params: dict[str, Any]) -> list[str]:
    """Return the command line ``ros2 run`` would build, with ``-p name:=value`` per parameter."""
    cmd = [find_executable(node), '--ros-args']
    for name, value in params.items():
        cmd += ['-p', f'{name}:={_ros_value(value)}']
    return cmd


#: Niceness of the recorder beside a realtime loop (``--recorder-nice``'s default with
#: ``--realtime-priority``). With two CPU burners running, a nice-0 recorder of the bridge's
#: 1 kHz loop fell behind and lost messages (and its reliable writers resent them, making
#: the loop late): 1 of 3 recordings complete, 8 of 9 at -10
#: (benchmarks/bench_bridge_loaded.py, results/bridge/loaded.json).
RECORDER_NICE = -10
#: The process key of the mrsus_container of a run (``GraphConfig.compose``).
CONTAINER = 'container'
#: The nodes ``run_graph --compose`` may put in one process (a container with the recorder
#: ends when the recording is complete, after the plant's final report).
COMPOSABLE = ('plant_node', 'controller_node', 'inverse_node', 'recorder_node')
#: The same with ``--plant bridge`` (the bridge in place of the plant).
COMPOSABLE_BRIDGE = ('bridge_node', 'controller_node', 'inverse_node', 'recorder_node')


def container_command(nodes: Sequence[str], params: dict[str, dict[str, Any]],
                      params_file: Path) -> list[str]:
    """
    Return the ``mrsus_container`` command for ``nodes``, their parameters in ``params_file``.

    A ``-p`` would reach every node of the process; the file is keyed by node name.
    """
    import yaml
    params_file.parent.mkdir(parents=True, exist_ok=True)
    params_file.write_text(yaml.safe_dump(
        {node: {'ros__parameters': dict(params[node])} for node in nodes}, sort_keys=False))
    return [find_executable('mrsus_container'), *nodes, '--ros-args', '--params-file',
            str(params_file)]


def waited_processes(plant: str, compose: Sequence[str], recorded: bool) -> list[str]:
    """Return the processes a run waits for: the plant's (or its container), the recorder's."""
    out = [CONTAINER if plant in compose else plant]
    if recorded:
        out.append(CONTAINER if 'recorder_node' in compose else 'recorder_node')
    return list(dict.fromkeys(out))


def start_nodes(procs: Any, params: dict[str, dict[str, Any]], order: Sequence[str],
                compose: Sequence[str], params_file: Path) -> None:
    """
    Start each node of ``order`` that ``params`` has, in its own process, but ``compose``.

    The nodes named in ``compose`` run together in one ``mrsus_container`` process (key
    :data:`CONTAINER`), started where the first of them would have been.
    """
    composed = [node for node in order if node in params and node in compose]
    if 'recorder_node' in composed:  # beside the loop: its smaller chunks (graph.py)
        params['recorder_node'] = composed_recorder(params['recorder_node'])
    for node in order:
        if node not in params:
            continue
        if node in composed:
            if node == composed[0]:
                procs.start(CONTAINER, container_command(composed, params, params_file))
            continue
        procs.start(node, node_command(node, params[node]))


class Stopped(BaseException):
    """SIGTERM or SIGHUP reached run_graph: stop every child, finish the recordings."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _on_stop_signal(signum: int, _frame: Any) -> None:
    raise Stopped(signum)


def graph_env(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('PYTHONUNBUFFERED', '1')
    return env


def run_separate(cfg: GraphConfig, domain_id: int, log_dir: Path, timeout_s: float = 300.0,
                 log: Any = print, tolerate: tuple[str, ...] = ()) -> dict[str, int]:
    """
    Run ``cfg`` with one process per node; returns every process's exit status.

    Waits for the plant to finish and the recorder to end by itself (it has
    every message), then stops the controller and inverse with SIGINT.
    Raises RuntimeError if a process fails, but for the nodes named in
    ``tolerate`` once they have ended (a benchmark records a recorder that lost
    messages under a CPU load instead of aborting).
    """
    params = node_parameters(cfg)
    with NodeProcesses(log_dir, cfg.law, graph_env(domain_id)) as procs:
        start_nodes(procs, params, _START_ORDER, cfg.compose,
                    log_dir / f'{cfg.law}_container.yaml')
        waited = waited_processes('plant_node', cfg.compose, 'recorder_node' in params)
        if 'recorder_node' in cfg.compose:  # a tolerated recorder is in the container
            tolerate = tuple(CONTAINER if n == 'recorder_node' else n for n in tolerate)
        procs.wait(waited, timeout_s, tolerate)
        return procs.finish(waited, tolerate)


def summarise(records: dict[str, Path], meta: dict[str, Any]) -> dict[str, Any]:
    """Figures of each recording (computed from the MCAP files) and the loop statistics."""
    from ..recording.mcap_run import load_run
    laws: dict[str, Any] = {}
    for law, path in records.items():
        run = load_run(path)
        loop = run.loop()
        rec = run.recorder
        laws[law] = {
            **run.metrics(),
            'samples': int(run.stamp_ns.size),
            'loop': {'achieved_rate_hz': loop.get('achieved_rate_hz'),
                     'stale_fraction': loop.get('stale_fraction'),
                     'rtt_p50_ms': loop.get('rtt_p50_ms'), 'rtt_p99_ms': loop.get('rtt_p99_ms'),
                     'rtt_max_ms': loop.get('rtt_max_ms'), 'steps': loop.get('steps'),
                     'stale': loop.get('stale'), 'fallback': loop.get('fallback'),
                     'dropped': loop.get('dropped'), 'resent': loop.get('resent'),
                     'diagnostics_level': run.diagnostics_level(),
                     'diagnostics_errors': run.errors,  # status -> its last ERROR message
                     'realtime': {k[3:]: v for k, v in loop.items() if k.startswith('rt_')}},
            'recorder': {'received': int(rec.get('received', -1)),
                         'written': int(rec.get('written', -1)),
                         # 'unknown' when the plant's final report never came
                         'missing': (int(rec['missing']) if str(rec.get('missing', '')).isdigit()
                                     else rec.get('missing', 'unknown'))},
            'recording': str(path),
        }
    passive = laws.get('passive')
    if passive:
        for law, entry in laws.items():
            # One sign convention everywhere (README, report, this table): a reduction
            # against passive, positive = better than passive.
            entry['reduction_vs_passive_percent'] = {
                k: 100.0 * (1.0 - entry[k] / passive[k])
                for k in ('rms_body_accel', 'rms_deflection', 'rms_tire_load')}
    out = {**meta, 'recommended_law': RECOMMENDED, 'laws': laws}
    aliases = {alias: name for alias, name in ALIASES.items() if name in laws}
    if aliases:  # existing consumers read the recommended law under its old key
        out['law_aliases'] = aliases
        out['laws_by_alias'] = {alias: laws[name] for alias, name in aliases.items()}
    return out


def _table(summary: dict[str, Any]) -> str:
    laws = summary['laws']
    names = list(laws)
    rows = [('RMS body acceleration (m/s^2)', 'rms_body_accel', '{:.4f}'),
            ('RMS suspension deflection (mm)', 'rms_deflection', '{:.3f}'),
            ('RMS dynamic tyre load (N)', 'rms_tire_load', '{:.1f}')]
    width = max(12, *(len(n) + 2 for n in names))
    lines = ['quantity'.ljust(34) + ''.join(n.rjust(width) for n in names)]
    for label, key, fmt in rows:
        scale = 1e3 if key == 'rms_deflection' else 1.0
        lines.append(label.ljust(34) + ''.join(fmt.format(laws[n][key] * scale).rjust(width)
                                               for n in names))
        if 'passive' in laws:
            lines.append('  reduction vs passive (%, + better)'.ljust(34) + ''.join(
                f"{laws[n]['reduction_vs_passive_percent'][key]:+.2f}".rjust(width)
                for n in names))
    loop_rows = [('loop rate achieved (Hz)' if summary['mode'] == 'realtime'
                  else 'lockstep throughput (steps/s)', 'achieved_rate_hz', '{:.0f}'),
                 ('round trip p50 (ms)', 'rtt_p50_ms', '{:.3f}'),
                 ('round trip p99 (ms)', 'rtt_p99_ms', '{:.3f}'),
                 ('stale commands (%)', 'stale_fraction', '{:.2f}'),
                 ('fail-safe fallbacks', 'fallback', '{:d}'),
                 ('worst diagnostics level', 'diagnostics_level', '{}')]
    for label, key, fmt in loop_rows:
        cells = []
        for n in names:
            value = laws[n]['loop'].get(key)
            if value is None or (isinstance(value, float) and math.isnan(value)):
                cells.append('-'.rjust(width))
                continue
            value = 100.0 * value if key == 'stale_fraction' else value
            cells.append(fmt.format(value).rjust(width))
        lines.append(label.ljust(34) + ''.join(cells))
    lines.append('recorder received / written'.ljust(34) + ''.join(
        f"{laws[n]['recorder']['received']}/{laws[n]['recorder']['written']}".rjust(width)
        for n in names))
    return '\n'.join(lines)


def _plot(records: dict[str, Path], path: Path) -> None:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    from ..recording.mcap_run import load_run
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for law, rec in records.items():
        run = load_run(rec)
        t = run.time_s
        axes[0].plot(t, run.body_acceleration, lw=0.7, label=law)
        axes[1].plot(t, run.deflection * 1e3, lw=0.7, label=law)
        axes[2].plot(t, run.tire_load, lw=0.7, label=law)
    axes[0].set_ylabel('body acceleration (m/s$^2$)')
    axes[1].set_ylabel('suspension deflection (mm)')
    axes[2].set_ylabel('dynamic tyre load (N)')
    axes[2].set_xlabel('time (s)')
    axes[0].legend(loc='upper right', ncol=len(records))
    axes[0].set_title('mrsus graph, recorded runs (from the MCAP files)')
    for ax in axes:
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _plot_spectra(records: dict[str, Path], path: Path) -> None:
    """
    PSD of body acceleration per law with the ISO 2631-1 Wk band, and transmissibility.

    The PSD is Welch's (4 s Hann segments); the Wk weighting is drawn on a second axis and
    the band where it is within 3 dB of its peak is shaded (the band the human body is most
    sensitive to). The transmissibility is |H1| = |P_road,acc| / P_road,road from the road
    each run was driven on (regenerated from the plant's reported road, speed and seed).
    """
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    import numpy as np
    from scipy import signal

    from mr_damper_plant.metrics import wk_weighting_magnitude
    from mr_damper_plant.roads import make_road

    from ..recording.mcap_run import load_run
    fig, (ax_psd, ax_tr) = plt.subplots(1, 2, figsize=(12, 4.5))
    freq_wk = np.logspace(-1, 2, 400)
    wk = wk_weighting_magnitude(freq_wk)
    band = freq_wk[wk >= wk.max() / np.sqrt(2.0)]
    for ax in (ax_psd, ax_tr):
        ax.axvspan(band.min(), band.max(), color='0.85', zorder=0,
                   label=f'Wk within 3 dB of its peak ({band.min():.1f}-{band.max():.1f} Hz)')
    for law, rec in records.items():
        run = load_run(rec)
        dt = float(run.plant.get('dt_s', 1e-3))
        fs = 1.0 / dt
        acc = np.nan_to_num(run.body_acceleration)
        nper = min(acc.size, int(4 * fs))
        f, p_acc = signal.welch(acc, fs=fs, nperseg=nper)
        ax_psd.loglog(f[1:], p_acc[1:], lw=0.9, label=law)
        try:
            road = make_road(run.plant['road'], float(run.plant['speed_m_per_s']),
                             (acc.size - 1) * dt, dt, int(run.plant['seed']))
        except (KeyError, ValueError):
            continue
        n = min(road.size, acc.size)
        f, p_rr = signal.welch(road[:n], fs=fs, nperseg=nper)
        _, p_ra = signal.csd(road[:n], acc[:n], fs=fs, nperseg=nper)
        keep = (f > 0.3) & (f < 30.0) & (p_rr > 0)
        ax_tr.loglog(f[keep], np.abs(p_ra[keep]) / p_rr[keep], lw=0.9, label=law)
    ax_w = ax_psd.twinx()
    ax_w.semilogx(freq_wk, wk, 'k--', lw=0.8)
    ax_w.set_ylabel('ISO 2631-1 Wk weighting (dashed)')
    ax_psd.set_xlim(0.3, 50)
    ax_psd.set_xlabel('frequency (Hz)')
    ax_psd.set_ylabel('PSD of body acceleration ((m/s$^2$)$^2$/Hz)')
    ax_psd.legend(loc='lower left', fontsize=8)
    ax_tr.set_xlim(0.3, 30)
    ax_tr.set_xlabel('frequency (Hz)')
    ax_tr.set_ylabel('|body acceleration / road height| ((m/s$^2$)/m)')
    ax_tr.set_title('transmissibility (H1 estimate)')
    ax_tr.legend(loc='lower left', fontsize=8)
    for ax in (ax_psd, ax_tr):
        ax.grid(alpha=0.3, which='both')
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def _inverse_available(weights: str | None) -> tuple[bool, str]:
    try:
        from mr_inverse_model.runtime import load_inverse
        load_inverse(weights or None)
        return True, ''
    except Exception as exc:  # noqa: BLE001 - reported to the user
        return False, ' '.join(str(exc).split())


def main(argv: list[str] | None = None) -> int:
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
                        "(default 8765) while the runs go (the recorder's live view, "
                        'throttled; it reconnects between laws)')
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
    parser.add_argument('--ecu-line', choices=('pty', 'tcp'), default='pty',
                        help='--plant bridge: the serial line the virtual ECU serves slcan on: '
                        'a pseudo-terminal (as a USB adapter) or a loopback TCP port (pyserial '
                        'URL socket://127.0.0.1:PORT)')
    full_vehicle_run.add_arguments(parser)
    args = parser.parse_args(argv)
    if args.recorder_nice is not None and (args.vehicle == 'full' or args.composed):
        parser.error('--recorder-nice sets the niceness of the recorder in its own process: '
                     'drop it with --vehicle full or --composed (the recorder shares a process)')
    if args.vehicle == 'full':
        return _stoppable(lambda: full_vehicle_run.run(args, parser), args.out)
    # One default with make demo and the README: the calibrated vehicle (its speed and
    # ratio go to every node below, so plant and controller agree).
    args.gains_profile = args.gains_profile or DEFAULT_PROFILE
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
                                        for a in ('-p', f'{k}:={_ros_value(v)}')], 'run_graph')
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
        defaults = tuned_defaults(None, args.gains_profile)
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
    have_inverse, why = _inverse_available(args.weights)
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
                       gains_profile=args.gains_profile, with_inverse=False,
                       realtime={k: v for k, v in options.items()
                                 if v not in (0, False, '', -1)},
                       intra_process=args.intra_process, compose=compose,
                       recorder_realtime=({'nice': recorder_nice}
                                          if recorder_nice and not args.composed else {}))
    records: dict[str, Path] = {}
    t_all = time.monotonic()
    if args.live is not None:
        if not 0 < args.live < 65536:
            parser.error(f'--live port must lie in 1-65535, got {args.live}')
        # Served by the recorder from the messages it receives anyway: no extra reader on
        # the loop's topics (a live_view node would add one to every publisher).
        base = replace(base, extra={'recorder_node': {'live_port': int(args.live)}})
        print(f'  live view: Foxglove -> open connection -> ws://127.0.0.1:{args.live} '
              f'(layout: config/foxglove_layout.json)')
    return _stoppable(lambda: _run_laws(args, laws, base, domain, out, records, t_all, rate,
                                        speed, ratio, defaults, options), out)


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
    _plot(records, out / 'runs.png')
    _plot_spectra(records, out / 'spectra.png')
    print()
    print(_table(summary))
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
