# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The graph as separate processes: each node started as ``ros2 run`` would, or composed.

:func:`node_command` is the command line ``ros2 run PKG NODE --ros-args -p ...`` runs
(the console script under ``lib/PKG`` of the ament prefix, found through the node
catalogue); :func:`container_command` puts several nodes in one ``mrsus_container``;
:func:`start_nodes` starts a run's nodes in order; :func:`run_separate` runs one
:class:`~.in_process.GraphConfig` so and returns every process's exit status.
"""
from __future__ import annotations

import json
import os
from pathlib import Path
import shutil
from typing import Any, Sequence

from .in_process import composed_recorder, GraphConfig, node_parameters
from .processes import NodeProcesses
from ..nodes.catalogue import package_of

__all__ = ['find_executable', 'node_command', 'container_command', 'waited_processes',
           'start_nodes', 'graph_env', 'run_separate', 'inverse_available', 'RECORDER_NICE',
           'CONTAINER', 'COMPOSABLE', 'COMPOSABLE_BRIDGE', 'ros_value']

_START_ORDER = ('recorder_node', 'controller_node', 'inverse_node', 'plant_node')


def find_executable(node: str) -> str:
    """Where ``ros2 run PKG NODE`` would find the node: PREFIX/lib/PKG/NODE on the ament path."""
    package = package_of(node)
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


def ros_value(value: Any) -> str:
    """Return ``value`` as a ``-p name:=value`` argument spells it."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return '[' + ', '.join(ros_value(v) for v in value) + ']'
    if isinstance(value, str):
        return json.dumps(value) if value == '' or any(ch in value for ch in ' :[],#') \
            else value
    return str(value)


def node_command(node: str, params: dict[str, Any]) -> list[str]:
    """Return the command line ``ros2 run`` would build, with ``-p name:=value`` per parameter."""
    cmd = [find_executable(node), '--ros-args']
    for name, value in params.items():
        cmd += ['-p', f'{name}:={ros_value(value)}']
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


def graph_env(domain_id: int) -> dict[str, str]:
    """Return the environment of a run's processes: localhost-only DDS on ``domain_id``."""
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


def inverse_available(weights: str | None) -> tuple[bool, str]:
    """Whether the inverse model (``weights``, default the shipped) loads, and why not."""
    try:
        from mr_inverse_model.runtime import load_inverse
        load_inverse(weights or None)
        return True, ''
    except Exception as exc:  # noqa: BLE001 - reported to the user
        return False, ' '.join(str(exc).split())
