# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``mrsus_container``: several of the project's nodes in one process, on one executor.

What ``rclcpp_components``' component container is to C++ nodes, for ours: the nodes
spin on one EventsExecutor and talk over the process's intra-process bus
(:mod:`mr_common.intra_process`) while nobody outside listens, so a message between
two of them costs no middleware round trip; the rest of the graph sees ordinary nodes
with their usual names, topics, parameters and diagnostics. ``run_graph --compose
controller_node,inverse_node`` runs the controller and the inverse so.

Usage::

    mrsus_container controller_node inverse_node --ros-args --params-file nodes.yaml

Parameters come from a ROS parameters file keyed by node name (``controller_node:
ros__parameters: {law: fuzzy}``): a ``-p name:=value`` would reach every node of the
process, and each refuses parameters it does not have. The realtime options
(``realtime_priority``, ``lock_memory``, ``cpu_affinity``, ``cpu_dma_latency_us``, ``nice``)
act on the whole process: the strongest any node asks for is applied, before ``rclpy.init``
(a recorder's ``nice`` then applies to the loop's threads too, where they are not SCHED_FIFO).
The process ends when one of its nodes is done (a plant's run) or on SIGINT/SIGTERM; with
the recorder among them, when the recording is complete (after the plant's final report).
"""
from __future__ import annotations

import importlib
import sys
from typing import Any, Callable, Sequence

from mr_common import realtime, runner

from ..nodes.catalogue import CONTAINER_NODES, spec

__all__ = ['NODES', 'build', 'main', 'merged_options']


#: The nodes a container can hold: name -> ``module:Class`` (the catalogue's composable
#: nodes, imported when held). A module with a ``configure_process()`` (the bridge's switch
#: interval) has it called first.
NODES: dict[str, str] = {name: spec(name).target for name in CONTAINER_NODES}


def build(name: str, context: Any) -> Any:
    """Import and build the node ``name`` of :data:`NODES` in ``context``."""
    module_name, _, class_name = NODES[name].partition(':')
    module = importlib.import_module(module_name)
    configure = getattr(module, 'configure_process', None)
    if configure is not None:
        configure()
    return getattr(module, class_name)(context=context)


def _split(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """(node names, the ROS arguments) of a command line."""
    names: list[str] = []
    rest = list(argv[1:])
    while rest and rest[0] not in ('--ros-args', '-h', '--help'):
        names.append(rest.pop(0))
    return names, [argv[0], *rest]


OptionsReader = Callable[[Sequence[str], str], realtime.RealtimeOptions]


def merged_options(names: Sequence[str]) -> OptionsReader:
    """Return an options reader: the strongest realtime options any of ``names`` asks for."""
    def read(argv: Sequence[str], _prog: str) -> realtime.RealtimeOptions:
        each = [realtime.from_ros_args(argv, name) for name in names]
        latencies = [o.cpu_dma_latency_us for o in each if o.cpu_dma_latency_us >= 0]
        options = realtime.RealtimeOptions(
            realtime_priority=max(o.realtime_priority for o in each),
            lock_memory=any(o.lock_memory for o in each),
            cpu_affinity=next((o.cpu_affinity for o in each if o.cpu_affinity), ()),
            cpu_dma_latency_us=min(latencies) if latencies else -1,
            # 0 is 'as it is', no request; the lowest asked for acts on the whole process
            nice=min((o.nice for o in each if o.nice), default=0))
        options.check()
        return options
    return read


def main(args: list[str] | None = None) -> int:
    """Run the named nodes in this process; exit 2 with one line on a bad command line."""
    argv = list(sys.argv if args is None else args)
    names, ros_argv = _split(argv)
    prog = 'mrsus_container'
    usage = (f'usage: {prog} NODE [NODE ...] [--ros-args --params-file FILE]\n'
             f'nodes: {", ".join(NODES)}')
    if any(a in ('-h', '--help') for a in argv[1:2]) or (not names and '-h' in ros_argv):
        print(usage + '\n\n' + __doc__.strip().split('\n\n')[1])
        return 0
    unknown = [n for n in names if n not in NODES]
    if not names or unknown or len(set(names)) != len(names):
        why = (f'unknown node(s) {unknown}' if unknown else 'no node named' if not names
               else f'a node named twice in {names}')
        print(f'{prog}: error: {why}; give one or more of {", ".join(NODES)}',
              file=sys.stderr)
        return 2
    return runner.run_node(prog, lambda context: [build(n, context) for n in names],
                           ros_argv, realtime_options=True,
                           options_reader=merged_options(names), intra_process_bus=True,
                           description=__doc__.strip().splitlines()[0])


if __name__ == '__main__':
    sys.exit(main())
