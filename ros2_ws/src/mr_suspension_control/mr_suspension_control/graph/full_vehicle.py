# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The full-vehicle graph: plant, four corners or the modal law, recorder; composed or separate.

:class:`FullVehicleConfig` holds one run; :func:`full_vehicle_nodes` turns it into each
node's (name, namespace, ROS parameters), the one parameter set both forms use:

* a per-corner law (``passive``, ``skyhook``, ``fuzzy``, ``band_skyhook``, ...): one
  unchanged controller node per corner under ``/<corner>`` (its installation ratio and
  damper file from the full-vehicle file), and an inverse node per corner for a force law;
* ``modal_skyhook``: the central :class:`ModalControllerNode` and an inverse node per
  corner under ``/<corner>``;
* with ``record``, a recorder of every full-vehicle topic
  (:func:`mr_common.topics.full_vehicle_topics`).

:func:`run_full_vehicle_in_process` runs them in one context and one EventsExecutor (the
composed form), :func:`run_full_vehicle_separate` as one process per node, started as
``ros2 run PKG NODE --ros-args -r __ns:=/<corner> -p ...`` would. A corner left without a
controller (``corners`` a subset) makes the plant wait, then name it: both raise
:class:`FullVehicleGraphError` with the plant's one line, and the recording is removed
(nothing written). ``python -m mr_suspension_control.graph.full_vehicle --law
modal_skyhook --mode lockstep`` runs one composed.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, field
import json
import os
from pathlib import Path
import sys
import time
from typing import Any

__all__ = ['FullVehicleConfig', 'FullVehicleGraphError', 'full_vehicle_nodes',
           'run_full_vehicle_in_process', 'run_full_vehicle_separate', 'main']


#: Separate processes: the plant's settle time once every corner is matched (s).
SEPARATE_SETTLE_S = 1.0


class FullVehicleGraphError(ValueError):
    """The plant refused the run (a corner without controller); the plant's own line."""


@dataclass(frozen=True)
class FullVehicleConfig:
    """One full-vehicle run. ``gains`` None: each node's defaults (the tuned gains file)."""

    law: str = 'passive'
    mode: str = 'lockstep'
    duration_s: float = 1.0
    road: str = 'iso8608_C'
    seed: int = 0
    speed_m_per_s: float = 20.0
    loop_rate_hz: float = 1000.0
    full_vehicle_yaml: str = ''
    corners: tuple[str, ...] | None = None   #: corners given a controller (None: all four)
    gains: dict[str, float] | None = None
    gains_profile: str | None = None
    weights: str | None = None
    record: str | None = None
    overwrite: bool = False              #: the recorder may replace an existing ``record``
    start_timeout_s: float | None = None
    settle_s: float = 0.3
    command_timeout_ms: float | None = None
    realtime: dict[str, Any] = field(default_factory=dict)
    plant_extra: dict[str, Any] = field(default_factory=dict)
    run_metadata: dict[str, Any] = field(default_factory=dict)
    #: composed form: nodes of the process talk over mr_common.intra_process (False: DDS only)
    intra_process: bool = True


def full_vehicle_nodes(cfg: FullVehicleConfig) -> list[tuple[str, str, dict[str, Any]]]:
    """(node, namespace ('' = root), ROS parameters) of each node of ``cfg``, start order."""
    from mr_common import topics as t
    from mr_damper_plant.full_vehicle import CORNERS, load_full_vehicle

    from ..laws.registry import get_law
    entry = get_law(cfg.law)
    vp = load_full_vehicle(cfg.full_vehicle_yaml or None)
    corners = CORNERS if cfg.corners is None else tuple(cfg.corners)
    gains = {entry.parameter_name(g): float(v) for g, v in (cfg.gains or {}).items()}
    nodes: list[tuple[str, str, dict[str, Any]]] = []
    if entry.scope == 'vehicle':
        modal = {**gains, **cfg.realtime}
        if cfg.full_vehicle_yaml:
            modal['full_vehicle_yaml'] = cfg.full_vehicle_yaml
        nodes.append(('modal_controller_node', '', modal))
    else:
        for i, corner in enumerate(CORNERS):
            if corner not in corners:
                continue
            params: dict[str, Any] = {'law': entry.name,
                                      'installation_ratio': float(vp.installation_ratio[i]),
                                      **gains, **cfg.realtime}
            if vp.damper_yaml[i]:
                params['damper_yaml'] = vp.damper_yaml[i]
            if cfg.gains_profile:
                params['gains_profile'] = cfg.gains_profile
            nodes.append(('controller_node', corner, params))
    if entry.force:
        for corner in CORNERS:
            if corner in corners:
                inverse = dict(cfg.realtime)
                if cfg.weights:
                    inverse['weights'] = cfg.weights
                nodes.append(('inverse_node', corner, inverse))
    plant: dict[str, Any] = {
        'mode': cfg.mode, 'duration_s': float(cfg.duration_s), 'road': cfg.road,
        'seed': int(cfg.seed), 'speed_m_per_s': float(cfg.speed_m_per_s),
        'loop_rate_hz': float(cfg.loop_rate_hz), 'settle_s': float(cfg.settle_s),
        'min_subscribers': 1 + int(entry.force) + int(cfg.record is not None),
        **cfg.realtime, **cfg.plant_extra}
    if cfg.mode == 'realtime':  # start with the loop closed, as the quarter car's graph
        from .in_process import FIRST_ANSWER_TIMEOUT_S
        plant.setdefault('first_answer_timeout_s', FIRST_ANSWER_TIMEOUT_S)
    for key in ('full_vehicle_yaml', 'start_timeout_s', 'command_timeout_ms'):
        value = getattr(cfg, key)
        if value not in (None, ''):
            plant[key] = value if isinstance(value, str) else float(value)
    nodes.append(('full_vehicle_node', '', plant))
    if cfg.record is not None:
        meta = {'law': entry.name, 'mode': cfg.mode, 'vehicle': 'full',
                'parameters': {f'{ns}/{name}' if ns else name: p for name, ns, p in nodes},
                **cfg.run_metadata}
        recorder = {'output': str(cfg.record), 'stop_on_complete': True,
                    'overwrite': bool(cfg.overwrite),
                    'topics': list(t.full_vehicle_topics(CORNERS)),
                    # every corner's command publisher known before the plant may start
                    # (it waits for the recorder on <corner>/damper/state), so no corner's
                    # commands are missed while discovery between processes catches up
                    'wait_for_publishers': [f'{c}/{t.CURRENT_COMMAND}' for c in corners],
                    'time_source': 'clock' if cfg.mode == 'lockstep' else 'wall',
                    'run_metadata': json.dumps(meta, sort_keys=True, default=str)}
        nodes.insert(0, ('recorder_node', '', recorder))
        plant.setdefault('wait_for_subscribers', t.plant_published(
            recorder['topics'], t.full_vehicle_topics(CORNERS), cfg.mode == 'lockstep'))
    return nodes


def _params(values: dict[str, Any]) -> list[Any]:
    from rclpy.parameter import Parameter
    return [Parameter(k, value=v) for k, v in values.items()]


def _discard(record: str | None) -> None:
    """Remove a refused run's recording (and its metadata.yaml): nothing written."""
    if record is None:
        return
    path = Path(record)
    for stale in (path, path.parent / 'metadata.yaml'):
        try:
            stale.unlink()
        except OSError:
            pass
    try:
        path.parent.rmdir()  # only if this run made it and nothing else is there
    except OSError:
        pass


def run_full_vehicle_in_process(law: str | FullVehicleConfig = 'passive',
                                mode: str = 'lockstep', duration_s: float = 1.0,
                                road: str = 'iso8608_C', seed: int = 0,
                                speed_m_per_s: float = 20.0, rate_hz: float = 1000.0,
                                gains: dict[str, float] | None = None,
                                inverse_factory: Any = None, timeout_s: float = 120.0,
                                plant_extra: dict[str, Any] | None = None,
                                nodes_out: list | None = None) -> dict[str, Any]:
    """
    Run the composed full-vehicle graph once; the plant's final report (a dict).

    ``law`` is a law name (with the keyword arguments) or a whole
    :class:`FullVehicleConfig`. ``inverse_factory()`` makes one inverse model per corner
    (default: the inverse node loads its weights). With a recorder the report has
    ``recorder`` (its counts). ``nodes_out`` receives the node objects.
    """
    from mr_common import intra_process, runner
    import rclpy

    from .in_process import composed_recorder
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor

    from ..nodes.catalogue import node_class

    cfg = law if isinstance(law, FullVehicleConfig) else FullVehicleConfig(
        law=law, mode=mode, duration_s=duration_s, road=road, seed=seed,
        speed_m_per_s=speed_m_per_s, loop_rate_hz=rate_hz, gains=gains,
        plant_extra=dict(plant_extra or {}))
    specs = full_vehicle_nodes(cfg)
    if cfg.realtime:
        _apply_realtime(cfg.realtime)
    context = Context()
    kwargs = {}
    if os.environ.get('ROS_DOMAIN_ID'):
        kwargs['domain_id'] = int(os.environ['ROS_DOMAIN_ID'])
    rclpy.init(context=context, **kwargs)
    nodes: list[Any] = []
    executor = None
    recorder = plant = None
    bus = intra_process.enable(context) if cfg.intra_process else None
    t0 = time.monotonic()
    try:
        for name, namespace, params in specs:
            extra: dict[str, Any] = {}
            if name == 'inverse_node' and inverse_factory is not None:
                extra['inverse'] = inverse_factory()
            if namespace:
                extra['namespace'] = namespace
            if name == 'recorder_node':
                params = composed_recorder(params)
            node = node_class(name)(context=context, parameter_overrides=_params(params),
                                    **extra)
            nodes.append(node)
            if name == 'recorder_node':
                recorder = node
            elif name == 'full_vehicle_node':
                plant = node
        if nodes_out is not None:
            nodes_out.extend(nodes)
        executor = EventsExecutor(context=context)
        for node in nodes:
            executor.add_node(node)
        runner.freeze_heap()  # no full collection of a heap of imports in the loop
        _spin(executor, plant.done, t0 + timeout_s, 'the full-vehicle plant to finish')
        if plant.exit_code:  # its one line is ours to print
            raise FullVehicleGraphError(plant.error)
        for node in nodes:
            if node is not plant and node is not recorder:
                node.stop_reporting()
                node.publish_diagnostics()
        if recorder is not None:
            _spin(executor, recorder.done, time.monotonic() + 30.0,
                  'the recorder to receive every message')
        plant.finish()
        report = plant.report()
        report['wall_s'] = time.monotonic() - t0
        report['intra_process'] = None if bus is None else bus.stats()
        report['state'] = plant.car.state[:, 0].tolist()
        if recorder is not None:
            recorder.finish()
            report['recorder'] = {**recorder.counts(),
                                  'missing': recorder.missing_count()}
        return report
    except BaseException:
        if recorder is not None:
            recorder.finish()  # close the file even when the run failed
            if plant is not None and plant.exit_code:
                _discard(cfg.record)
        raise
    finally:
        if bus is not None:
            bus.close()
        for node in nodes:
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown(context=context)
        runner.unfreeze_heap()


def _apply_realtime(options: dict[str, Any]) -> None:
    """
    Apply the realtime options to this process before rclpy.init (the composed form).

    As ``run_node`` does for a node process, so the loop and the DDS threads made after it
    run with them; each refusal is one warning on stderr and the run goes on without it.
    """
    from mr_common import realtime, runner

    from .separate import ros_value
    args = ['--ros-args'] + [a for k, v in options.items()
                             for a in ('-p', f'{k}:={ros_value(v)}')]
    applied = runner._APPLIED[0] = realtime.apply(
        realtime.from_ros_args(args, 'full_vehicle_graph'))
    for warning in applied.warnings:
        print(f'full_vehicle_graph: warning: {warning}', file=sys.stderr)


def _spin(executor: Any, future: Any, deadline: float, what: str) -> None:
    while not future.done():
        if time.monotonic() > deadline:
            raise TimeoutError(f'timed out waiting for {what}')
        executor.spin_until_future_complete(future, timeout_sec=0.2)


def run_full_vehicle_separate(cfg: FullVehicleConfig, domain_id: int, log_dir: Path,
                              timeout_s: float = 300.0) -> dict[str, Any]:
    """
    Run ``cfg`` with one process per node; returns the plant's report (its stats file).

    Corner nodes get ``-r __ns:=/<corner>``. Waits for the plant and the recorder to end,
    then stops the others with SIGINT. A plant that exits 2 raises
    :class:`FullVehicleGraphError` with its last line (the recording removed); any other
    failure raises RuntimeError with the log's tail.
    """
    from .processes import NodeProcesses
    from .separate import graph_env, node_command
    stats = log_dir / f'{cfg.law}_plant_stats.json'
    from dataclasses import replace
    # The recorder starts after the corner nodes, just before the plant, and the plant
    # settles SEPARATE_SETTLE_S once it sees every corner: a recorder started first was
    # seen to miss a corner's publishers for over a second (discovery between processes
    # under load), so that corner's commands were not recorded.
    specs = full_vehicle_nodes(replace(cfg, settle_s=max(cfg.settle_s, SEPARATE_SETTLE_S)))
    specs.sort(key=lambda spec: {'recorder_node': 1, 'full_vehicle_node': 2}.get(spec[0], 0))
    with NodeProcesses(log_dir, cfg.law, graph_env(domain_id)) as procs:
        for name, namespace, params in specs:
            if name == 'full_vehicle_node':
                # the graph's own log folder (run_graph checked --out): a rerun replaces it
                params = {**params, 'stats_file': str(stats), 'overwrite': True}
            cmd = node_command(name, params)
            if namespace:
                cmd[2:2] = ['-r', f'__ns:=/{namespace}']
            procs.start(f'{namespace}/{name}' if namespace else name, cmd)
        plant = procs.procs['full_vehicle_node']
        waited = ['full_vehicle_node', 'recorder_node']
        procs.wait(waited, timeout_s, until=lambda: plant.poll() == 2)
        if plant.returncode == 2:
            lines = [line for line in procs.tail('full_vehicle_node', 5).splitlines()
                     if 'error:' in line]
            procs.stop()
            _discard(cfg.record)
            message = lines[-1].split('error:', 1)[1].strip() if lines else 'exit status 2'
            raise FullVehicleGraphError(message)
        # The corner nodes' own statuses on being stopped are not the run's outcome.
        procs.finish(waited, tolerate=[key for key in procs.procs if key not in waited])
        return json.loads(stats.read_text())


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='full_vehicle_graph', description=__doc__)
    parser.add_argument('--law', default='passive')
    parser.add_argument('--mode', choices=('lockstep', 'realtime'), default='lockstep')
    parser.add_argument('--duration', type=float, default=2.0)
    parser.add_argument('--road', default='iso8608_C')
    parser.add_argument('--seed', type=int, default=0)
    args = parser.parse_args(argv)
    try:
        report = run_full_vehicle_in_process(args.law, args.mode, args.duration, args.road,
                                             args.seed)
    except (ValueError, TimeoutError) as exc:
        print(f'full_vehicle_graph: error: {exc}', file=sys.stderr)
        return 2
    report.pop('state')
    print(json.dumps({k: v for k, v in report.items() if '.' not in k and ':' not in k},
                     indent=1))
    return 0


if __name__ == '__main__':
    sys.exit(main())
