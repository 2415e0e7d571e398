# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The house rules of the source tree, checked on the code itself (no ROS, no imports run).

* No import cycle between modules, counting the imports inside functions (a cycle hidden
  by a function-level import is still a cycle).
* Every import is declared: another package of ours or a third-party module imported by a
  package's code is an ``exec_depend`` of its ``package.xml``.
* Packages and rooms only import downwards: ``mr_common`` imports none of ours, the
  inverse package never the control package, and inside ``mr_suspension_control`` the
  rooms follow :data:`ROOM_ARROWS`.
* No production module is longer than :data:`MAX_MODULE_LINES` lines.
"""
from __future__ import annotations

import ast
from collections import defaultdict
from pathlib import Path
import sys
import xml.etree.ElementTree as ElementTree

import pytest

SRC = Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src'
PACKAGES = ('mr_common', 'mr_damper_plant', 'mr_inverse_model', 'mr_damper_bridge',
            'mr_suspension_control')
#: The packages each package may import (package.xml must say so as well).
PACKAGE_ARROWS = {
    'mr_common': set(),
    'mr_damper_plant': {'mr_common'},
    'mr_inverse_model': {'mr_common', 'mr_damper_plant'},
    'mr_damper_bridge': {'mr_common', 'mr_damper_plant'},
    'mr_suspension_control': {'mr_common', 'mr_damper_plant', 'mr_inverse_model',
                              'mr_damper_bridge'},
}
#: Rooms of mr_suspension_control and the rooms each may import (the package root, None,
#: holds only ``__init__``).
ROOM_ARROWS = {
    'laws': set(),
    'sim': {'laws'},
    'tuning': {'laws', 'sim'},
    'study': {'laws', 'sim', 'tuning'},
    'recording': set(),
    'nodes': {'laws', 'recording'},
    'graph': {'laws', 'nodes', 'recording'},
}
#: Rooms of mr_damper_plant: the models at the root, identification and nodes above them.
PLANT_ROOMS = {None: set(), 'identification': {None}, 'nodes': {None}}
#: Third-party modules -> the package.xml key that declares them.
THIRD_PARTY = {
    'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'scipy': 'python3-scipy',
    'matplotlib': 'python3-matplotlib', 'numba': 'python3-numba', 'torch': 'python3-torch',
    'tqdm': 'python3-tqdm', 'can': 'python3-can', 'cantools': 'python3-cantools',
    'serial': 'python3-serial', 'skfuzzy': 'python3-scikit-fuzzy-pip',
    'networkx': 'python3-networkx', 'mcap': 'python3-mcap-pip',
    'mcap_ros2': 'python3-mcap-ros2-support-pip', 'foxglove': 'python3-foxglove-sdk-pip',
    'casadi': 'python3-casadi', 'dask': 'python3-dask', 'distributed': 'python3-distributed',
    'rclpy': 'rclpy', 'launch': 'launch', 'launch_ros': 'launch_ros',
    'ament_index_python': 'ament_index_python', 'rosidl_runtime_py': 'rclpy',
}
#: ROS message and interface packages: declared under their own name.
ROS_INTERFACES = ('_msgs', '_interfaces')
MAX_MODULE_LINES = 600


def _modules() -> dict[str, tuple[Path, bool]]:
    out = {}
    for package in PACKAGES:
        for path in sorted((SRC / package / package).rglob('*.py')):
            parts = list(path.relative_to(SRC / package).with_suffix('').parts)
            is_package = parts[-1] == '__init__'
            out['.'.join(parts[:-1] if is_package else parts)] = (path, is_package)
    return out


def _imports(module: str, path: Path, is_package: bool) -> list[tuple[str, int]]:
    """Return (absolute module name, line) of every import in the file, at any depth."""
    out = []
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(node, ast.Import):
            out += [(alias.name, node.lineno) for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ''
            if node.level:
                parts = module.split('.') if is_package else module.split('.')[:-1]
                parts = parts[:len(parts) - (node.level - 1)]
                base = '.'.join(parts + ([base] if base else []))
            out.append((base, node.lineno))
            out += [(f'{base}.{alias.name}', node.lineno) for alias in node.names]
    return out


MODULES = _modules()


def _edges() -> dict[str, dict[str, int]]:
    """Return module -> {imported project module: line}."""
    edges: dict[str, dict[str, int]] = defaultdict(dict)
    for module, (path, is_package) in MODULES.items():
        for name, line in _imports(module, path, is_package):
            target = name
            while target and target not in MODULES:
                target = target.rpartition('.')[0]
            if target and target != module and not module.startswith(target + '.'):
                edges[module].setdefault(target, line)
    return edges


EDGES = _edges()


def _cycles(edges: dict[str, dict[str, int]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    cycles = []
    sys.setrecursionlimit(max(sys.getrecursionlimit(), 10 * len(edges) + 1000))

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in edges.get(v, {}):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                cycles.append(sorted(component))

    for module in list(edges):
        if module not in index:
            visit(module)
    return cycles


def test_no_import_cycle():
    cycles = _cycles(EDGES)
    described = ['; '.join(f'{a} -> {b} (line {EDGES[a][b]})' for a in c for b in EDGES[a]
                           if b in c) for c in cycles]
    assert not cycles, 'import cycles: ' + ' | '.join(described)


def _declared(package: str) -> set[str]:
    root = ElementTree.parse(SRC / package / 'package.xml').getroot()
    return {e.text.strip() for e in root
            if e.tag in ('exec_depend', 'depend', 'build_export_depend') and e.text}


@pytest.mark.parametrize('package', PACKAGES)
def test_every_import_is_declared_in_package_xml(package):
    declared = _declared(package)
    stdlib = set(sys.stdlib_module_names) | {'__future__'}
    missing, unknown, upward = set(), set(), set()
    for module, (path, is_package) in MODULES.items():
        if module.partition('.')[0] != package:
            continue
        for name, line in _imports(module, path, is_package):
            top = name.partition('.')[0]
            if not top or top in stdlib or top == package:
                continue
            where = f'{path.relative_to(SRC)}:{line}'
            if top in PACKAGES:
                if top not in PACKAGE_ARROWS[package]:
                    upward.add(f'{where} imports {top}')
                elif top not in declared:
                    missing.add(f'{top} ({where})')
            elif top.endswith(ROS_INTERFACES):
                if top not in declared:
                    missing.add(f'{top} ({where})')
            elif top in THIRD_PARTY:
                if THIRD_PARTY[top] not in declared:
                    missing.add(f'{THIRD_PARTY[top]} for {top} ({where})')
            else:
                unknown.add(f'{top} ({where})')
    assert not upward, f'{package} imports a package above it: {sorted(upward)}'
    assert not unknown, f'third-party modules with no package.xml key in THIRD_PARTY: ' \
                        f'{sorted(unknown)}'
    assert not missing, f'{package}/package.xml lacks exec_depend: {sorted(missing)}'


def _room(module: str) -> str | None:
    parts = module.split('.')
    if len(parts) < 2:
        return None
    return parts[1] if (len(parts) > 2 or MODULES[module][1]) else None


@pytest.mark.parametrize('package,arrows', [('mr_suspension_control', ROOM_ARROWS),
                                            ('mr_damper_plant', PLANT_ROOMS)])
def test_rooms_import_only_downwards(package, arrows):
    wrong = []
    for module, targets in EDGES.items():
        if not module.startswith(package + '.'):
            continue
        room = _room(module)
        for target, line in targets.items():
            if not target.startswith(package + '.') or target == package:
                continue
            other = _room(target)
            if other != room and other not in arrows.get(room, set()):
                wrong.append(f'{module} -> {target} (line {line}): {room} may not import {other}')
    assert not wrong, '\n'.join(wrong)


def test_every_room_is_known():
    rooms = {_room(m) for m in MODULES if m.startswith('mr_suspension_control.')} - {None}
    assert rooms <= set(ROOM_ARROWS), f'rooms without arrows in ROOM_ARROWS: ' \
                                      f'{sorted(rooms - set(ROOM_ARROWS))}'
    plant = {_room(m) for m in MODULES if m.startswith('mr_damper_plant.')}
    assert plant <= set(PLANT_ROOMS), sorted(plant - set(PLANT_ROOMS), key=str)


def test_no_module_is_longer_than_the_limit():
    long = {str(path.relative_to(SRC)): n for path, _ in MODULES.values()
            if (n := len(path.read_text(encoding='utf-8').splitlines())) > MAX_MODULE_LINES}
    assert not long, f'modules over {MAX_MODULE_LINES} lines (split them by job): {long}'


def test_the_checks_see_a_hidden_cycle(tmp_path):
    """A cycle closed by a function-level relative import is found."""
    a, b = tmp_path / 'a.py', tmp_path / 'b.py'
    a.write_text('from .b import g\n')
    b.write_text('def g():\n    from . import a\n')
    edges = {'p.a': {}, 'p.b': {}}
    for module, path in (('p.a', a), ('p.b', b)):
        for name, line in _imports(module, path, False):
            for target in ('p.a', 'p.b'):
                if name in (target, target + '.g') and target != module:
                    edges[module][target] = line
    assert edges == {'p.a': {'p.b': 1}, 'p.b': {'p.a': 2}}
    assert _cycles(edges) == [['p.a', 'p.b']]
    assert _cycles({'p.a': {'p.b': 1}, 'p.b': {}}) == []
