# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``run_graph --plant bridge``: the virtual ECU and the bridge in place of the plant node.

Per law it starts recorder, controller and inverse as :func:`.separate.run_separate`
does, then ``virtual_ecu`` (the damper ECU and sensors on an slcan
pseudo-terminal, announced as a link in the log folder), then
``bridge_node`` (a lifecycle node, channel = that link), and drives the
bridge through ``configure`` and ``activate`` with ``lifecycle_drive``
(the lifecycle services). Controller, inverse and recorder are the very same
processes and parameters as with the simulated plant. The ECU writes the
true plant states to ``<law>_truth.npz``; :func:`bridge_entry` adds to the
summary the bridge's bus counters, the true ride figures and, in lockstep,
the estimator's RMS errors against the truth.
"""
from __future__ import annotations

import os
from pathlib import Path
import shutil
import socket
import subprocess
import tempfile
import time
from typing import Any

import numpy as np

from .in_process import GraphConfig, node_parameters

__all__ = ['run_separate_bridge', 'bridge_entry', 'ecu_command', 'bridge_parameters',
           'ECU_LINES', 'BRIDGE_KEYS', 'bridge_table', 'recorded_topics']


def recorded_topics() -> list[str]:
    """List what the recorder of a bridge graph records: the contract's and sensors' topics."""
    from mr_common import topics as t
    return [topic.name for topic in (*t.TOPICS, *t.SENSOR_TOPICS)]


#: The graph's own nodes, in the order they start (before the ECU and the bridge).
_START_ORDER = ('recorder_node', 'controller_node', 'inverse_node')
#: SCHED_FIFO levels the virtual ECU runs above the loop's nodes (with --realtime-priority).
ECU_PRIORITY_ABOVE = 10
#: The bridge counters summary.json carries per law.
BRIDGE_KEYS = ('frames_rx', 'frames_tx', 'crc_errors', 'counter_errors', 'dropped',
               'ecu_faults', 'estimator', 'garbage', 'bus_errors', 'reconnects', 'out_of_range')


#: The serial lines ``virtual_ecu`` can serve slcan on: a pseudo-terminal (what a USB
#: adapter's ``/dev/ttyACM0`` is to the host), a TCP port on the loopback (pyserial URL
#: ``socket://127.0.0.1:PORT``, the bytes never pass through the kernel's tty layer) or a
#: Unix socket of mode 0600 in a private folder (URL ``unix://PATH``).
ECU_LINES = ('pty', 'tcp', 'unix')


def free_tcp_port() -> int:
    """Return a TCP port of the loopback that is free now (the kernel's choice)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as probe:
        probe.bind(('127.0.0.1', 0))
        return int(probe.getsockname()[1])


def ecu_command(cfg: GraphConfig, link: Path, truth: Path, sensor_seed: int,
                tcp_port: int = 0, unix_path: str = '') -> list[str]:
    """
    Build the ``virtual_ecu`` command line for ``cfg`` (what the plant node would run).

    ``tcp_port`` > 0: slcan on that loopback port; ``unix_path``: on a Unix socket there;
    ``link`` then points at the line's URL.
    """
    from .separate import find_executable
    plant = node_parameters(cfg)['plant_node']
    cmd = [find_executable('virtual_ecu'), '--mode', cfg.mode, '--rate', repr(cfg.loop_rate_hz),
           '--duration', repr(cfg.duration_s), '--road', cfg.road, '--seed', str(cfg.seed),
           '--sensor-seed', str(sensor_seed), '--link', str(link), '--truth', str(truth)]
    if tcp_port:
        cmd += ['--tcp', str(int(tcp_port))]
    if unix_path:
        cmd += ['--unix', unix_path]
    if 'speed_m_per_s' in plant:
        cmd += ['--speed', repr(plant['speed_m_per_s'])]
    if 'installation_ratio' in plant:
        cmd += ['--installation-ratio', repr(plant['installation_ratio'])]
    for key, flag in (('damper_yaml', '--damper-yaml'), ('quarter_car_yaml',
                                                         '--quarter-car-yaml')):
        if key in plant:
            cmd += [flag, str(plant[key])]
    rt = cfg.realtime  # the plant's realtime options: the ECU stands in for it
    if rt.get('realtime_priority'):
        # Above the loop's nodes: a real driver's clock runs on its own microcontroller and
        # no load on the host delays it (at equal priority it ran up to 3.6 ms late here).
        cmd += ['--realtime-priority', str(min(int(rt['realtime_priority']) + ECU_PRIORITY_ABOVE,
                                               98))]
    if rt.get('lock_memory'):
        cmd += ['--lock-memory']
    if rt.get('cpu_dma_latency_us', -1) not in (-1, None):
        cmd += ['--cpu-dma-latency-us', str(int(rt['cpu_dma_latency_us']))]
    for option, value in cfg.extra.get('virtual_ecu', {}).items():  # a bench's red-team case
        cmd += [f"--{option.replace('_', '-')}", str(value)]
    return cmd


def bridge_parameters(cfg: GraphConfig, link: Path | str) -> dict[str, Any]:
    """
    Build the bridge node's parameters: the plant node's that apply, plus the bus.

    ``link``: the device path of the ECU's line, or a pyserial URL.
    """
    from mr_common import topics as t
    plant = node_parameters(cfg)['plant_node']
    out: dict[str, Any] = {'interface': 'slcan', 'channel': str(link)}
    from mr_common.realtime import OPTION_NAMES
    for key in ('mode', 'loop_rate_hz', 'duration_s', 'road', 'speed_m_per_s',
                'installation_ratio', 'damper_yaml', 'quarter_car_yaml', 'min_subscribers',
                'settle_s', 'command_timeout_ms', *OPTION_NAMES):
        if key in plant:
            out[key] = plant[key]
    if cfg.record is not None:
        out['wait_for_subscribers'] = t.plant_published(recorded_topics(), t.TOPIC_BY_NAME,
                                                        cfg.mode == 'lockstep')
    out.update(cfg.extra.get('bridge_node', {}))  # a caller's own (a bench's stats_file)
    return out


def run_separate_bridge(cfg: GraphConfig, domain_id: int, log_dir: Path,
                        timeout_s: float = 300.0, sensor_seed: int = 0,
                        ecu_line: str = 'pty') -> dict[str, Any]:
    """
    Run ``cfg`` with the ECU and the bridge as the plant; returns exit codes and paths.

    ``ecu_line``: one of :data:`ECU_LINES`. Raises RuntimeError if a process fails.
    """
    if ecu_line not in ECU_LINES:
        raise ValueError(f'ecu_line must be one of {ECU_LINES}, got {ecu_line!r}')
    link = log_dir / f'{cfg.law}_ecu_slcan'
    truth = log_dir / f'{cfg.law}_truth.npz'
    # unix: a folder of mode 0700 of its own (a socket path has at most 107 bytes)
    private = Path(tempfile.mkdtemp(prefix='mrsus-ecu-')) if ecu_line == 'unix' else None
    try:
        return _run_bridge_graph(cfg, domain_id, log_dir, timeout_s, sensor_seed, ecu_line,
                                 link, truth, str(private / 'ecu.sock') if private else '')
    finally:
        if private is not None:
            shutil.rmtree(private, ignore_errors=True)


def _run_bridge_graph(cfg: GraphConfig, domain_id: int, log_dir: Path, timeout_s: float,
                      sensor_seed: int, ecu_line: str, link: Path, truth: Path,
                      unix_path: str) -> dict[str, Any]:
    from .processes import NodeProcesses
    from .separate import graph_env, node_command, start_nodes, waited_processes
    params = node_parameters(cfg)
    params.pop('plant_node')
    params.pop('virtual_ecu', None)  # the ECU's options (ecu_command), not a node's
    if 'recorder_node' in params:
        params['recorder_node']['topics'] = recorded_topics()
    with NodeProcesses(log_dir, cfg.law, graph_env(domain_id)) as procs:
        for stale in (link, truth):
            if stale.is_symlink() or stale.exists():
                stale.unlink()
        # A container that holds the bridge starts once the ECU's device exists.
        with_bridge = 'bridge_node' in cfg.compose
        container_file = log_dir / f'{cfg.law}_container.yaml'
        early = [n for n in _START_ORDER if not (with_bridge and n in cfg.compose)]
        start_nodes(procs, params, early, () if with_bridge else cfg.compose, container_file)
        tcp_port = free_tcp_port() if ecu_line == 'tcp' else 0
        ecu = procs.start('virtual_ecu', ecu_command(cfg, link, truth, sensor_seed, tcp_port,
                                                     unix_path))
        deadline = time.monotonic() + 30.0
        while not link.is_symlink():
            if ecu.poll() is not None or time.monotonic() > deadline:
                raise RuntimeError('virtual_ecu did not announce its device:\n'
                                   + procs.tail('virtual_ecu'))
            time.sleep(0.05)
        # tcp, unix: the link names the URL the ECU listens on (made once the ECU listens)
        params['bridge_node'] = bridge_parameters(cfg, os.readlink(link) if ecu_line != 'pty'
                                                  else link)
        if with_bridge:
            # the container only (the nodes outside it started above)
            start_nodes(procs, params, [n for n in (*_START_ORDER, 'bridge_node')
                                        if n in cfg.compose], cfg.compose, container_file)
        else:
            procs.start('bridge_node', node_command('bridge_node', params['bridge_node']))
        drive = subprocess.run(node_command('lifecycle_drive', {})[:1]
                               + ['/bridge_node', 'configure', 'activate', '--timeout', '90'],
                               env=procs.env, capture_output=True, text=True, timeout=200)
        if drive.returncode != 0:
            raise RuntimeError(f'lifecycle_drive: {drive.stderr.strip()}\n'
                               + procs.tail('bridge_node'))
        waited = waited_processes('bridge_node', cfg.compose, 'recorder_node' in params)
        procs.wait(waited, timeout_s)
        return {'codes': procs.finish(waited), 'truth': truth, 'logs': procs.logs}


def _rms(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x))) if x.size else float('nan')


def bridge_entry(record: Path, truth: Path, mode: str) -> dict[str, Any]:
    """Collect the bridge's counters, the true figures and (lockstep) the estimator errors."""
    from ..recording.mcap_run import load_run
    run = load_run(record)
    loop = run.loop()
    out: dict[str, Any] = {'bridge': {key: loop.get(f'bridge.{key}') for key in BRIDGE_KEYS}}
    if not truth.is_file():
        return out
    with np.load(truth) as data:
        tr = {k: data[k] for k in data.files}
    ratio = run.installation_ratio
    true = {'rms_body_accel': _rms(tr['body_acceleration']),
            'rms_deflection': _rms(tr['deflection']),
            'rms_tire_load': _rms(tr['tire_load']), 'samples': int(tr['tire_load'].size)}
    if mode != 'lockstep':
        # Realtime: the ECU's road starts when the bus opens (configure), before the loop
        # runs, so these samples are not the bridge's: kept apart, never compared.
        out['true_whole_ecu_run'] = true
        return out
    out['true'] = true
    if mode == 'lockstep':
        n = min(tr['body_velocity'].size, run.body_velocity.size)
        out['estimator_rms_error'] = {
            'body_velocity_m_per_s': _rms(run.body_velocity[:n] - tr['body_velocity'][:n]),
            'stroke_rate_m_per_s': _rms(run.stroke_rate[:n] - tr['stroke_rate'][:n]),
            'stroke_m': _rms(run.stroke[:n] - tr['stroke'][:n]),
            'damper_force_N': _rms(run.damper_force[:n] - tr['damper_force'][:n]),
            'tire_load_N': _rms(run.tire_load[:n] - tr['tire_load'][:n]),
            'deflection_m': _rms(run.stroke[:n] / ratio - tr['deflection'][:n])}
    return out


def bridge_table(summary: dict[str, Any]) -> str:
    """Format the true ride figures and the bridge counters, one column per law."""
    laws = summary['laws']
    names = list(laws)
    width = max(12, *(len(n) + 2 for n in names))
    lines = ['true plant (virtual ECU)'.ljust(34) + ''.join(n.rjust(width) for n in names)]
    rows = [('RMS body acceleration (m/s^2)', 'rms_body_accel', 1.0, '{:.4f}'),
            ('RMS suspension deflection (mm)', 'rms_deflection', 1e3, '{:.3f}'),
            ('RMS dynamic tyre load (N)', 'rms_tire_load', 1.0, '{:.1f}')]
    for label, key, scale, fmt in rows:
        lines.append(label.ljust(34) + ''.join(
            (fmt.format(laws[n]['true'][key] * scale) if 'true' in laws[n] else '-').rjust(width)
            for n in names))
    for label, key in (('estimator error v_b (m/s)', 'body_velocity_m_per_s'),
                       ('estimator error stroke rate (m/s)', 'stroke_rate_m_per_s')):
        lines.append(label.ljust(34) + ''.join(
            (f"{laws[n]['estimator_rms_error'][key]:.4f}" if 'estimator_rms_error' in laws[n]
             else '-').rjust(width) for n in names))
    for key in ('frames_rx', 'frames_tx', 'crc_errors', 'counter_errors', 'dropped',
                'ecu_faults'):
        lines.append(f'bridge {key}'.ljust(34) + ''.join(
            str(laws[n]['bridge'].get(key)).rjust(width) for n in names))
    return '\n'.join(lines)
