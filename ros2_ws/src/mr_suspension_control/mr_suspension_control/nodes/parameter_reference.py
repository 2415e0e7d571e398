# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The parameter reference (``docs/parameters.md``), generated from the nodes' declarations.

``python -m mr_suspension_control.nodes.parameter_reference --write docs/parameters.md`` rewrites
it; ``--check docs/parameters.md`` exits 1 when the file is out of date (a test runs the
same comparison). Every row comes from the ``Param`` tuples the nodes declare, so the
reference cannot drift from the code.
"""
from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Callable, Sequence

__all__ = ['NODES', 'render', 'main']


def _plant():
    from mr_damper_plant.nodes.plant_node import PLANT_PARAMS
    return PLANT_PARAMS


def _inverse():
    from mr_inverse_model.inverse_node import INVERSE_PARAMS
    return INVERSE_PARAMS


def _controller():
    from .controller_node import parameters
    return parameters()


def _recorder():
    from .recorder_node import RECORDER_PARAMS
    return RECORDER_PARAMS


def _full_vehicle():
    from mr_damper_plant.nodes.full_vehicle_node import FULL_VEHICLE_PARAMS
    return FULL_VEHICLE_PARAMS


def _modal():
    from .modal_controller_node import MODAL_PARAMS
    return MODAL_PARAMS


def _bridge():
    from mr_damper_bridge.bridge_node import BRIDGE_PARAMS
    return BRIDGE_PARAMS


def _live_view():
    from ..recording.live_view import LIVE_VIEW_PARAMS
    return LIVE_VIEW_PARAMS


#: (package, executable, what it is, its declared parameters).
NODES: tuple[tuple[str, str, str, Callable[[], Sequence]], ...] = (
    ('mr_damper_plant', 'plant_node', 'the quarter car with its MR damper on a road', _plant),
    ('mr_suspension_control', 'controller_node', 'one control law of the registry',
     _controller),
    ('mr_inverse_model', 'inverse_node', 'force request -> coil current', _inverse),
    ('mr_suspension_control', 'recorder_node', 'every contract topic to MCAP', _recorder),
    ('mr_suspension_control', 'live_view', 'the topics to Foxglove over WebSocket',
     _live_view),
    ('mr_damper_plant', 'full_vehicle_node', 'the 7-DOF full vehicle, four namespaced corners',
     _full_vehicle),
    ('mr_suspension_control', 'modal_controller_node', 'the central heave/pitch/roll law',
     _modal),
    ('mr_damper_bridge', 'bridge_node', 'the lifecycle bridge to a damper ECU on CAN',
     _bridge),
)


def _cell(text: object) -> str:
    return str(text).replace('|', '\\|').replace('\n', ' ')


def render() -> str:
    """Return the whole reference as Markdown."""
    out = ['# Node parameters', '',
           "Generated from the nodes' declarations by `python -m "
           'mr_suspension_control.nodes.parameter_reference --write docs/parameters.md`; a test '
           'fails when this file is out of date. Pass them as `--ros-args -p NAME:=VALUE` or '
           'in a `--params-file`; `NODE --help` prints the same list. Read-only parameters '
           'are fixed for the life of the node (they shape its topics, its model or its '
           "process); the controller's gains (`<law>.<gain>`) can be changed while it "
           'runs.', '']
    for package, node, what, params in NODES:
        out += [f'## `{node}` ({package}): {what}', '',
                '| parameter | default | allowed | read-only | description |',
                '|---|---|---|---|---|']
        for p in params():
            out.append(f'| `{p.name}` | `{p.default!r}` | {_cell(p.allowed())} | '
                       f"{'yes' if p.read_only else 'no'} | {_cell(p.description)} |")
        out.append('')
    return '\n'.join(out)


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='parameter_reference',
                                     description='Write or check docs/parameters.md.')
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument('--write', type=Path, metavar='FILE')
    group.add_argument('--check', type=Path, metavar='FILE')
    args = parser.parse_args(argv)
    text = render()
    if args.write is not None:
        args.write.write_text(text)
        print(f'wrote {args.write}')
        return 0
    if not args.check.is_file() or args.check.read_text() != text:
        print(f'{args.check} is out of date; run python -m '
              f'mr_suspension_control.nodes.parameter_reference --write {args.check}',
              file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
