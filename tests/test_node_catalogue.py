# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The node catalogue (mr_suspension_control.nodes.catalogue) against what the packages install."""
from __future__ import annotations

from pathlib import Path
import re

from mr_common.params import Param
from mr_suspension_control.nodes import catalogue
import pytest

SRC = Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src'


def _console_scripts() -> dict[str, tuple[str, str]]:
    """Return every console script of the workspace: name -> (package, 'module:function')."""
    out = {}
    for setup in sorted(SRC.glob('*/setup.py')):
        for name, target in re.findall(r"'(\w+) = ([\w.]+:\w+)'", setup.read_text()):
            assert name not in out, f'{name} is installed twice'
            out[name] = (setup.parent.name, target)
    return out


SCRIPTS = _console_scripts()


def test_every_node_is_a_console_script_of_its_package():
    for node in catalogue.NODES:
        assert node.name in SCRIPTS, f'{node.name} is in the catalogue but no setup.py has it'
        package, target = SCRIPTS[node.name]
        assert package == node.package, (node.name, package)
        assert target == f'{node.module}:main', (node.name, target)
    for tool, package in catalogue.TOOLS.items():
        assert SCRIPTS[tool][0] == package, tool


def test_every_node_class_in_the_packages_is_catalogued():
    """A console script whose module defines a ROS node class is in the catalogue."""
    listed = {n.name for n in catalogue.NODES} | set(catalogue.TOOLS)
    for name, (package, target) in SCRIPTS.items():
        path = SRC / package / Path(*target.partition(':')[0].split('.')).with_suffix('.py')
        defines_node = re.search(r'^class \w+\((Node|LifecycleNode|AnsweringNode)\)',
                                 path.read_text(), re.M)
        assert not defines_node or name in listed, f'{name} ({path}) is a node, not catalogued'


@pytest.mark.parametrize('name', [n.name for n in catalogue.NODES])
def test_each_spec_resolves_to_its_class_and_parameters(name):
    spec = catalogue.spec(name)
    cls = catalogue.node_class(name)
    assert cls.__name__ == spec.target.partition(':')[2]
    table = catalogue.parameter_table(name)
    assert table and all(isinstance(p, Param) for p in table)
    assert catalogue.package_of(name) == spec.package
    assert spec.role in ('plant', 'controller', 'inverse', 'recorder', 'viewer')


def test_unknown_names_are_refused_with_the_list():
    with pytest.raises(KeyError, match='plant_node'):
        catalogue.spec('warp_drive')
    assert catalogue.package_of('virtual_ecu') == 'mr_damper_bridge'
    assert set(catalogue.CONTAINER_NODES) == {n.name for n in catalogue.NODES
                                              if n.composable}
