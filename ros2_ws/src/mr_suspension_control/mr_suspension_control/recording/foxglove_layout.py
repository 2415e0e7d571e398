# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The shipped Foxglove layouts, generated from the topic contract.

``python -m mr_suspension_control.recording.foxglove_layout --write CONFIG_DIR`` (or ``--check``)
writes ``foxglove_layout.json`` (the quarter car: one plot per quantity) and
``foxglove_layout_full_vehicle.json`` (the full vehicle: the body's heave, pitch and roll,
then one column of plots per corner: that corner's body acceleration, stroke, tyre load,
coil current, and force request against damper force, in the corner order of the
full-vehicle model). The
topic names and fields come from :mod:`mr_common.topics`, so a renamed topic cannot leave
a layout plotting nothing; a test fails when the shipped files differ from what this
writes.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
from typing import Any, Sequence

from mr_common import topics as t

__all__ = ['quarter_car_layout', 'full_vehicle_layout', 'LAYOUT_FILES', 'main',
           'FOXGLOVE_PANEL_TYPES']

#: Panel types Foxglove registers that these layouts may use (its built-in panel list:
#: ``type`` of each entry; a panel id is ``<type>!<suffix>``). An id of another type
#: opens as "unknown panel".
FOXGLOVE_PANEL_TYPES = frozenset(('Plot', 'DiagnosticSummary', 'DiagnosticStatusPanel',
                                  'RawMessages', 'Parameters', 'StateTransitions', 'Table'))
_DIAGNOSTICS_PANEL = 'DiagnosticSummary!summary'  # was 'Diagnostic!summary': no such panel

#: (title, [(relative topic, field path, label), ...]) of each quantity plotted per corner.
QUANTITIES = (
    ('Body acceleration (m/s²)', [(t.BODY_ACCELERATION, 'accel.linear.z',
                                   'sprung-mass acceleration')]),
    ('Damper stroke (m)', [(t.DAMPER_STATE, 'vector.x', 'stroke x_b - x_w')]),
    ('Dynamic tyre load (N)', [(t.WHEEL_LOAD, 'wrench.force.z', 'k_t (x_w - x_r)')]),
    ('Coil current (A)', [(t.CURRENT_COMMAND, 'vector.x', 'current command')]),
    ('Damper force (N)', [(t.FORCE_REQUEST, 'wrench.force.z', 'force request'),
                          (t.DAMPER_STATE, 'vector.z', 'damper force')]),
    ('Velocities (m/s)', [(t.BODY_VELOCITY, 'twist.linear.z', 'sprung-mass velocity'),
                          (t.DAMPER_STATE, 'vector.y', 'stroke rate')]),
)
#: Quantities plotted for each corner of the full vehicle (all but the velocities).
CORNER_QUANTITIES = QUANTITIES[:5]
MODAL = ('Body heave (m/s²), pitch and roll (rad/s²)', [
    (t.MODAL_ACCELERATION, 'accel.linear.z', 'heave'),
    (t.MODAL_ACCELERATION, 'accel.angular.y', 'pitch'),
    (t.MODAL_ACCELERATION, 'accel.angular.x', 'roll')])


def _plot(title: str, series: Sequence[tuple[str, str, str]], prefix: str = '') -> dict:
    return {'title': title,
            'paths': [{'value': f'/{prefix}{topic}.{field}', 'enabled': True, 'label': label,
                       'timestampMethod': 'receiveTime'} for topic, field, label in series],
            'showXAxisLabels': True, 'showYAxisLabels': True, 'showLegend': True,
            'legendDisplay': 'floating', 'isSynced': True, 'xAxisVal': 'timestamp',
            'followingViewWidth': 10}


def _split(ids: Sequence[Any], direction: str) -> Any:
    """Return a balanced tree of equal splits over ``ids`` (panel ids or subtrees)."""
    if len(ids) == 1:
        return ids[0]
    half = len(ids) // 2
    return {'first': _split(ids[:half], direction), 'second': _split(ids[half:], direction),
            'direction': direction, 'splitPercentage': 100.0 * half / len(ids)}


def _layout(config: dict, tree: Any) -> dict:
    config[_DIAGNOSTICS_PANEL] = {'minLevel': 0, 'pinnedIds': [], 'hardwareIdFilter': '',
                                  'topicToRender': f'/{t.DIAGNOSTICS}', 'sortByLevel': True}
    return {'configById': config, 'globalVariables': {}, 'userNodes': {},
            'playbackConfig': {'speed': 1},
            'layout': {'first': tree, 'second': _DIAGNOSTICS_PANEL, 'direction': 'column',
                       'splitPercentage': 82}}


def quarter_car_layout() -> dict:
    """Lay out one plot per quantity of :data:`QUANTITIES`, two columns, and diagnostics."""
    config = {f'Plot!q{i}': _plot(title, series) for i, (title, series) in enumerate(QUANTITIES)}
    ids = list(config)
    half = len(ids) // 2
    return _layout(config, _split([_split(ids[:half], 'column'), _split(ids[half:], 'column')],
                                  'row'))


def full_vehicle_layout(corners: Sequence[str]) -> dict:
    """Lay out the body's modal accelerations on top, then one column of plots per corner."""
    config = {'Plot!modal': _plot(*MODAL)}
    columns = []
    for corner in corners:
        ids = []
        for i, (title, series) in enumerate(CORNER_QUANTITIES):
            panel = f'Plot!{corner}_{i}'
            config[panel] = _plot(f'{corner}: {title}', series, prefix=f'{corner}/')
            ids.append(panel)
        columns.append(_split(ids, 'column'))
    tree = {'first': 'Plot!modal', 'second': _split(columns, 'row'), 'direction': 'column',
            'splitPercentage': 20}
    return _layout(config, tree)


def _corners() -> tuple[str, ...]:
    from mr_damper_plant.full_vehicle import CORNERS
    return tuple(CORNERS)


#: File name -> function building its layout.
LAYOUT_FILES = {'foxglove_layout.json': quarter_car_layout,
                'foxglove_layout_full_vehicle.json': lambda: full_vehicle_layout(_corners())}


def render(name: str) -> str:
    return json.dumps(LAYOUT_FILES[name](), indent=2, ensure_ascii=False) + '\n'


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='foxglove_layout',
                                     description='Write or check the shipped Foxglove layouts.')
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument('--write', type=Path, metavar='CONFIG_DIR')
    group.add_argument('--check', type=Path, metavar='CONFIG_DIR')
    args = parser.parse_args(argv)
    folder = args.write or args.check
    stale = []
    for name in LAYOUT_FILES:
        path = folder / name
        text = render(name)
        if args.write:
            path.write_text(text, encoding='utf-8')
            print(f'wrote {path}')
        elif not path.is_file() or path.read_text(encoding='utf-8') != text:
            stale.append(str(path))
    if stale:
        print(f'foxglove_layout: out of date: {", ".join(stale)}; run with --write',
              file=sys.stderr)
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
