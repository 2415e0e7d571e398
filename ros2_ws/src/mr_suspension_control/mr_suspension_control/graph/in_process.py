# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The mrsus graph: node parameter sets, and all nodes composed in one process.

The graph is four nodes talking the topic contract of
:mod:`mr_common.topics`: plant, controller, inverse (idle for current
laws) and recorder. :class:`GraphConfig` holds what a run needs;
:func:`node_parameters` turns it into each node's ROS parameters (the same
ones ``run_graph`` passes to separate processes with ``-p``, and the shipped
``config/*.yaml`` files hold); :func:`run_in_process` builds the nodes in one
rclpy context, spins them on one ``EventsExecutor`` until the plant is done
and the recorder has every message, and returns the loop statistics and
counters.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import json
import os
import time
from typing import Any

from mr_common.provenance import file_sha256, source_revision

from ..laws.registry import get_law
from ..nodes.catalogue import node_class

#: Realtime runs republish sample 0 until the loop first answers, at most this long (s).
FIRST_ANSWER_TIMEOUT_S = 2.0
#: Chunk size (KiB) of a recorder composed with the loop. It finishes each chunk (message
#: indexes in Python, compression) in the loop's thread: a 768 KiB chunk of the full
#: vehicle's 26 topics stalled it 9-15 ms, twice a second (962-974 Hz achieved); 64 KiB
#: chunks stall it 1-2 ms. A recorder in its own process keeps its 768 KiB default (fewer
#: chunk-index entries held in memory over a long run).
COMPOSED_RECORDER_CHUNK_KIB = 64


def composed_recorder(params: dict[str, Any]) -> dict[str, Any]:
    """Return a recorder's parameters for a run composed with the loop (its chunk size)."""
    return {'chunk_size_kib': COMPOSED_RECORDER_CHUNK_KIB, **params}


__all__ = ['GraphConfig', 'GraphResult', 'node_parameters', 'run_in_process']


@dataclass(frozen=True)
class GraphConfig:
    """One run of the graph. Fields left None take the nodes' own defaults."""

    law: str = 'fuzzy'
    mode: str = 'lockstep'
    duration_s: float = 10.0
    loop_rate_hz: float = 1000.0
    road: str = 'iso8608_C'
    speed_m_per_s: float | None = None
    seed: int = 0
    installation_ratio: float | None = None
    record: str | None = None            #: MCAP path; None: no recorder
    command_timeout_ms: float | None = None
    weights: str | None = None
    gains_yaml: str | None = None
    gains_profile: str | None = None
    damper_yaml: str | None = None
    quarter_car_yaml: str | None = None
    with_inverse: bool = False           #: start the inverse node for a current law too
    settle_s: float | None = None
    overwrite: bool = False              #: the recorder may replace an existing ``record``
    #: realtime options (mr_common.runner.REALTIME_PARAMS) of the loop nodes, not the recorder
    realtime: dict[str, Any] = field(default_factory=dict)
    #: realtime options of the recorder's process (``nice``; see mr_common.realtime)
    recorder_realtime: dict[str, Any] = field(default_factory=dict)
    extra: dict[str, dict[str, Any]] = field(default_factory=dict)  #: node -> params
    #: composed form: nodes of the process talk over mr_common.intra_process (False: DDS only)
    intra_process: bool = True
    #: one process per node, but these together in one mrsus_container process
    compose: tuple[str, ...] = ()

    @property
    def force_law(self) -> bool:
        return get_law(self.law).force

    def min_subscribers(self) -> int:
        """
        Count the subscribers of damper/state the plant waits for.

        Controller, inverse, recorder.
        """
        return 1 + int(self.with_inverse or self.force_law) + int(self.record is not None)


def run_metadata(cfg: GraphConfig, params: dict[str, dict[str, Any]]) -> dict[str, Any]:
    """
    Return what a recording of ``cfg`` says about itself.

    That is every node's parameters, the gains file, the damper file and the weights with
    their SHA-256, and the source revision.
    """
    from mr_damper_plant.params import default_damper_path
    from mr_inverse_model.weight_files import default_weights_path, weight_paths

    from ..laws.gains import default_gains_path, tuned_defaults
    damper = cfg.damper_yaml or str(default_damper_path())
    gains = cfg.gains_yaml or str(default_gains_path())
    npz, _ = weight_paths(cfg.weights or default_weights_path('elman'))
    try:
        law_gains = tuned_defaults(cfg.gains_yaml, cfg.gains_profile).laws.get(
            get_law(cfg.law).name, {})
    except ValueError:
        law_gains = {}
    return {'law': get_law(cfg.law).name, 'mode': cfg.mode,
            'parameters': {node: dict(p) for node, p in params.items()},
            'gains': law_gains, 'gains_file': gains, 'gains_file_sha256': file_sha256(gains),
            'damper_file': damper, 'damper_file_sha256': file_sha256(damper),
            'weights_file': str(npz), 'weights_sha256': file_sha256(str(npz)),
            'source_revision': source_revision()}


def node_parameters(cfg: GraphConfig) -> dict[str, dict[str, Any]]:
    """ROS parameters of each node of ``cfg`` (names as the nodes declare them)."""
    from mr_common import topics as t
    plant: dict[str, Any] = {'mode': cfg.mode, 'loop_rate_hz': float(cfg.loop_rate_hz),
                             'duration_s': float(cfg.duration_s), 'road': cfg.road,
                             'seed': int(cfg.seed), 'min_subscribers': cfg.min_subscribers()}
    controller: dict[str, Any] = {'law': cfg.law}
    inverse: dict[str, Any] = {}
    recorder: dict[str, Any] = {}
    if cfg.speed_m_per_s is not None:
        plant['speed_m_per_s'] = float(cfg.speed_m_per_s)
    if cfg.installation_ratio is not None:
        plant['installation_ratio'] = float(cfg.installation_ratio)
        controller['installation_ratio'] = float(cfg.installation_ratio)
    if cfg.command_timeout_ms is not None:
        plant['command_timeout_ms'] = float(cfg.command_timeout_ms)
    if cfg.settle_s is not None:
        plant['settle_s'] = float(cfg.settle_s)
    if cfg.mode == 'realtime':  # start with the loop closed (see plant_node)
        plant['first_answer_timeout_s'] = FIRST_ANSWER_TIMEOUT_S
    for key, target in (('damper_yaml', (plant, controller)),
                        ('quarter_car_yaml', (plant,)), ('gains_yaml', (controller,)),
                        ('gains_profile', (controller,)), ('weights', (inverse,))):
        value = getattr(cfg, key)
        if value:
            for params in target:
                params[key] = str(value)
    for params in (plant, controller, inverse):
        params.update(cfg.realtime)
    out = {'plant_node': plant, 'controller_node': controller}
    if cfg.with_inverse or cfg.force_law:
        out['inverse_node'] = inverse
    if cfg.record is not None:
        recorder.update({'output': str(cfg.record), 'stop_on_complete': True,
                         'overwrite': bool(cfg.overwrite),
                         # lockstep: log time = simulated time, as rosbag2 with sim time
                         'time_source': 'clock' if cfg.mode == 'lockstep' else 'wall',
                         'run_metadata': json.dumps(run_metadata(cfg, out), sort_keys=True),
                         # The recorder ends once it has every plant message; without this
                         # it could end before it matched the command's publisher (seen
                         # once in CI: a lockstep recording with no command in it).
                         'wait_for_publishers': [t.CURRENT_COMMAND]})
        recorder.update(cfg.recorder_realtime)
        out['recorder_node'] = recorder
    for node, params in cfg.extra.items():
        out.setdefault(node, {}).update(params)
    if cfg.record is not None:  # after extra: what the recorder is finally told to record
        plant.setdefault('wait_for_subscribers', t.plant_published(
            out['recorder_node'].get('topics', t.CONTRACT_TOPIC_NAMES), t.TOPIC_BY_NAME,
            cfg.mode == 'lockstep'))
    return out


@dataclass
class GraphResult:
    """What one run reports: the plant's loop statistics and every node's counters."""

    config: GraphConfig
    plant: dict[str, Any]
    controller: dict[str, Any]
    inverse: dict[str, Any] | None
    recorder: dict[str, Any] | None
    published: dict[str, int]       #: messages published per resolved topic, all nodes
    wall_s: float
    record: str | None = None
    #: messages delivered on the intra-process bus / sent through DDS per topic (None: off)
    intra_process: dict[str, Any] | None = None


def _overrides(params: dict[str, Any]) -> list[Any]:
    from rclpy.parameter import Parameter
    return [Parameter(name, value=value) for name, value in params.items()]


def run_in_process(cfg: GraphConfig, inverse: Any = None, domain_id: int | None = None,
                   timeout_s: float = 120.0, nodes_out: list | None = None) -> GraphResult:
    """
    Run ``cfg`` with every node in this process, one context, one EventsExecutor.

    ``inverse`` injects a model object into the inverse node instead of the
    shipped weights. ``nodes_out``, if given, receives the node objects
    (destroyed on return; their counters stay readable).
    """
    from mr_common import intra_process, runner
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor

    params = node_parameters(cfg)
    context = Context()
    kwargs: dict[str, Any] = {}
    if domain_id is None and os.environ.get('ROS_DOMAIN_ID'):
        domain_id = int(os.environ['ROS_DOMAIN_ID'])
    if domain_id is not None:
        kwargs['domain_id'] = domain_id
    rclpy.init(context=context, **kwargs)
    nodes: dict[str, Any] = {}
    executor = None
    bus = intra_process.enable(context) if cfg.intra_process else None
    t0 = time.monotonic()
    try:
        if 'recorder_node' in params:
            params['recorder_node'] = composed_recorder(params['recorder_node'])

        def make(name: str, **extra: Any) -> Any:
            node = node_class(name)(context=context,
                                    parameter_overrides=_overrides(params[name]), **extra)
            nodes[name] = node
            return node

        recorder = make('recorder_node') if 'recorder_node' in params else None
        controller = make('controller_node')
        inv = make('inverse_node', inverse=inverse) if 'inverse_node' in params else None
        plant = make('plant_node')
        if nodes_out is not None:
            nodes_out.extend(nodes.values())
        executor = EventsExecutor(context=context)
        for node in nodes.values():
            executor.add_node(node)
        runner.freeze_heap()  # no full collection of a heap of imports in the loop
        _spin(executor, plant.done, context, t0 + timeout_s, 'the plant to finish')
        for node in (controller, inv):
            if node is not None:
                node.stop_reporting()
                node.publish_diagnostics()
        if recorder is not None:
            _spin(executor, recorder.done, context, time.monotonic() + 30.0,
                  'the recorder to receive every message')
        plant.finish()
        published: dict[str, int] = {}
        for node in nodes.values():
            for topic, count in getattr(node, 'published', dict)().items():
                published[topic] = published.get(topic, 0) + count
        rec_counts = None
        if recorder is not None:
            recorder.finish()
            rec_counts = recorder.counts()
            rec_counts['missing'] = recorder.missing_count()  # or 'unknown'
        return GraphResult(config=cfg, plant=plant.report(), controller=controller.report(),
                           inverse=None if inv is None else inv.report(), recorder=rec_counts,
                           published=published, wall_s=time.monotonic() - t0,
                           record=cfg.record,
                           intra_process=None if bus is None else bus.stats())
    finally:
        if bus is not None:
            bus.close()
        recorder_node = nodes.get('recorder_node')
        if recorder_node is not None:
            recorder_node.finish()  # close the file even when the run failed
        for node in nodes.values():
            node.destroy_node()
        if executor is not None:
            executor.shutdown()
        rclpy.try_shutdown(context=context)
        runner.unfreeze_heap()


def _spin(executor: Any, future: Any, context: Any, deadline: float, what: str) -> None:
    while not future.done():
        if not context.ok():
            raise RuntimeError(f'context shut down while waiting for {what}')
        if time.monotonic() > deadline:
            raise TimeoutError(f'timed out waiting for {what}')
        executor.spin_until_future_complete(future, timeout_sec=0.2)
