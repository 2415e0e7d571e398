"""``run_graph`` (``make demo``): each controller in turn on the ROS 2 graph, recorded to MCAP.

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
steady-clock timer instead (default 500 Hz across processes, where this
2-core machine keeps stale commands near 1 %; see docs/architecture.md, section 3) and
reports achieved rate, round-trip percentiles and stale commands.

Every process gets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and the domain
id (``--domain-id``, else ``$ROS_DOMAIN_ID``, else 42).
"""
from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Any

from .gains import tuned_defaults
from .graph import GraphConfig, node_parameters, run_in_process
from .laws import ALIASES, NODE_LAWS, RECOMMENDED, get_law

__all__ = ['main', 'run_separate', 'summarise', 'find_executable', 'NODE_PACKAGES']

#: Node (console script) -> package.
NODE_PACKAGES = {'plant_node': 'mr_damper_plant', 'inverse_node': 'mr_inverse_model',
                 'controller_node': 'mr_suspension_control',
                 'recorder_node': 'mr_suspension_control', 'bridge_node': 'mr_damper_bridge',
                 'virtual_ecu': 'mr_damper_bridge', 'lifecycle_drive': 'mr_damper_bridge'}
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
    """The command line ``ros2 run`` would build, with ``-p name:=value`` per parameter."""
    cmd = [find_executable(node), '--ros-args']
    for name, value in params.items():
        cmd += ['-p', f'{name}:={_ros_value(value)}']
    return cmd


def graph_env(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    env['ROS_DOMAIN_ID'] = str(domain_id)
    env.setdefault('PYTHONUNBUFFERED', '1')
    return env


def _stop(proc: subprocess.Popen, timeout_s: float) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.terminate()
            try:
                proc.wait(5.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    return proc.returncode


def _tail(path: Path, lines: int = 15) -> str:
    try:
        return '\n'.join(path.read_text(errors='replace').splitlines()[-lines:])
    except OSError:
        return ''


def run_separate(cfg: GraphConfig, domain_id: int, log_dir: Path, timeout_s: float = 300.0,
                 log: Any = print) -> dict[str, int]:
    """Run ``cfg`` with one process per node; returns every process's exit status.

    Waits for the plant to finish and the recorder to end by itself (it has
    every message), then stops the controller and inverse with SIGINT.
    Raises RuntimeError if a process fails.
    """
    params = node_parameters(cfg)
    env = graph_env(domain_id)
    log_dir.mkdir(parents=True, exist_ok=True)
    procs: dict[str, subprocess.Popen] = {}
    logs: dict[str, Path] = {}
    try:
        for node in _START_ORDER:
            if node not in params:
                continue
            logs[node] = log_dir / f'{cfg.law}_{node}.log'
            with open(logs[node], 'w') as out:
                procs[node] = subprocess.Popen(node_command(node, params[node]), env=env,
                                               stdout=out, stderr=subprocess.STDOUT)
        deadline = time.monotonic() + timeout_s
        waited = ['plant_node'] + (['recorder_node'] if 'recorder_node' in procs else [])
        while any(procs[n].poll() is None for n in waited):
            for node, proc in procs.items():
                code = proc.poll()
                if code is not None and (code != 0 or node not in waited):
                    raise RuntimeError(f'{node} exited with status {code}:\n{_tail(logs[node])}')
            if time.monotonic() > deadline:
                raise RuntimeError(f'timed out after {timeout_s:g} s; plant log:\n'
                                   f'{_tail(logs["plant_node"])}')
            time.sleep(0.05)
        codes = {}
        for node in ('controller_node', 'inverse_node'):
            if node in procs:
                codes[node] = _stop(procs[node], 10.0)
        for node in waited:
            codes[node] = procs[node].returncode
        bad = {n: code for n, code in codes.items() if code != 0}
        if bad:
            raise RuntimeError('processes failed: ' + ', '.join(
                f'{n} (status {code}):\n{_tail(logs[n])}' for n, code in bad.items()))
        return codes
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                _stop(proc, 5.0)


def summarise(records: dict[str, Path], meta: dict[str, Any]) -> dict[str, Any]:
    """Figures of each recording (computed from the MCAP files) and the loop statistics."""
    from .recording import load_run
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
                     'dropped': loop.get('dropped'), 'resent': loop.get('resent')},
            'recorder': {'received': int(rec.get('received', -1)),
                         'written': int(rec.get('written', -1)),
                         'missing': int(rec.get('missing', -1))},
            'recording': str(path),
        }
    passive = laws.get('passive')
    if passive:
        for law, entry in laws.items():
            entry['change_vs_passive_percent'] = {
                k: 100.0 * (entry[k] / passive[k] - 1.0)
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
            lines.append('  vs passive (%)'.ljust(34) + ''.join(
                f"{laws[n]['change_vs_passive_percent'][key]:+.2f}".rjust(width) for n in names))
    loop_rows = [('loop rate achieved (Hz)' if summary['mode'] == 'realtime'
                  else 'lockstep throughput (steps/s)', 'achieved_rate_hz', '{:.0f}'),
                 ('round trip p50 (ms)', 'rtt_p50_ms', '{:.3f}'),
                 ('round trip p99 (ms)', 'rtt_p99_ms', '{:.3f}'),
                 ('stale commands (%)', 'stale_fraction', '{:.2f}'),
                 ('fail-safe fallbacks', 'fallback', '{:d}')]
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

    from .recording import load_run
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
    parser.add_argument('--laws', default='passive,skyhook,fuzzy',
                        help=f'comma-separated laws, of {",".join(NODE_LAWS)} '
                        f'({", ".join(f"{a} = {n}" for a, n in ALIASES.items())})')
    parser.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep')
    parser.add_argument('--rate', type=float, default=None,
                        help='loop rate (Hz); default 1000 in lockstep, 500 in realtime')
    parser.add_argument('--duration', type=float, default=10.0, help='simulated seconds per law')
    parser.add_argument('--road', default='iso8608_C')
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--speed', type=float, default=None,
                        help='m/s (default: the tuned gains profile\'s speed)')
    parser.add_argument('--installation-ratio', type=float, default=None,
                        help='default: the tuned gains profile\'s ratio')
    parser.add_argument('--gains-profile', default=None)
    parser.add_argument('--weights', default=None, help='inverse-model weights (default shipped)')
    parser.add_argument('--composed', action='store_true',
                        help='run all nodes in this process instead of one process each')
    parser.add_argument('--domain-id', type=int, default=None)
    parser.add_argument('--timeout', type=float, default=300.0, help='per law, seconds')
    parser.add_argument('--plant', choices=('sim', 'bridge'), default='sim',
                        help='sim: plant_node; bridge: virtual_ecu + bridge_node (lifecycle) '
                        'on slcan, states estimated from the virtual sensors')
    parser.add_argument('--sensor-seed', type=int, default=0,
                        help='--plant bridge: seed of the sensor noise and bias')
    args = parser.parse_args(argv)
    if args.plant == 'bridge' and args.composed:
        parser.error('--plant bridge runs one process per node; drop --composed')

    laws = [ALIASES.get(law.strip(), law.strip()) for law in args.laws.split(',')
            if law.strip()]
    unknown = [law for law in laws if law not in NODE_LAWS]
    if unknown or not laws:
        parser.error(f'unknown law(s) {unknown}; choose from {list(NODE_LAWS)}')
    rate = args.rate or (1000.0 if args.mode == 'lockstep' else 500.0)
    domain = args.domain_id if args.domain_id is not None else int(
        os.environ.get('ROS_DOMAIN_ID', '42'))
    defaults = tuned_defaults(None, args.gains_profile)
    speed = args.speed if args.speed is not None else defaults.speed_m_per_s
    ratio = (args.installation_ratio if args.installation_ratio is not None
             else defaults.installation_ratio)
    have_inverse, why = _inverse_available(args.weights)
    if not have_inverse and any(get_law(law).force for law in laws):
        print(f'run_graph: error: the force laws need the inverse model: {why}', file=sys.stderr)
        return 2
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)
    how = 'composed in one process' if args.composed else 'one process per node'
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
                       road=args.road, seed=args.seed, speed_m_per_s=speed,
                       installation_ratio=ratio, weights=args.weights,
                       gains_profile=args.gains_profile, with_inverse=have_inverse)
    records: dict[str, Path] = {}
    truths: dict[str, Path] = {}
    t_all = time.monotonic()
    for law in laws:
        path = out / f'{law}.mcap'
        cfg = replace(base, law=law, record=str(path))
        t0 = time.monotonic()
        try:
            if args.plant == 'bridge':
                from .bridge_graph import run_separate_bridge
                truths[law] = run_separate_bridge(cfg, domain, out / 'logs', args.timeout,
                                                  args.sensor_seed)['truth']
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
            'gains': defaults.source, 'ros_domain_id': domain, 'plant': args.plant}
    if args.plant == 'bridge':
        meta['sensor_seed'] = args.sensor_seed
    summary = summarise(records, meta)
    if args.plant == 'bridge':
        from .bridge_graph import bridge_entry
        for law, path in records.items():
            summary['laws'][law].update(bridge_entry(path, truths[law], args.mode))
    (out / 'summary.json').write_text(json.dumps(summary, indent=2, default=float) + '\n')
    _plot(records, out / 'runs.png')
    print()
    print(_table(summary))
    if args.plant == 'bridge':
        from .bridge_graph import bridge_table
        print()
        print(bridge_table(summary))
    print()
    print(f'run_graph: {len(laws)} runs in {time.monotonic() - t_all:.1f} s; wrote '
          f'{out / "summary.json"}, {out / "runs.png"} and the recordings')
    return 0


if __name__ == '__main__':
    sys.exit(main())
