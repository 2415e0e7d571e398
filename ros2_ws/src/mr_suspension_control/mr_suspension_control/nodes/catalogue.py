# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The node catalogue: every node of the workspace, declared once.

One :class:`NodeSpec` a node: its name (the console script and the default node name),
its package, the class and module that hold it, its role in the graph, one line of what it
is, and where its parameter table is. The graph runners (the executable to start), the
container (the class to build), the parameter reference (``docs/parameters.md``) and the
full-vehicle graph take them from here; a test holds the catalogue equal to the packages'
``setup.py`` entry points.

Node modules are imported by name when a spec's class or parameters are asked for, never
when this module is: a runner that starts processes need not load torch, numba or a
node's model, and the catalogue lists nodes of packages below this one.
"""
from __future__ import annotations

from dataclasses import dataclass
import importlib
from typing import Any, Sequence

__all__ = ['NodeSpec', 'NODES', 'TOOLS', 'spec', 'package_of', 'node_class',
           'parameter_table', 'CONTAINER_NODES']


@dataclass(frozen=True)
class NodeSpec:
    """
    One node of the workspace.

    Attributes
    ----------
    name : str
        Console script and default node name (``ros2 run PACKAGE NAME``).
    package : str
        The ROS package that installs it.
    target : str
        ``module:Class`` of the rclpy node; the module's ``main`` is the console script.
    role : str
        Its place in the graph: ``plant`` (publishes the plant's side of the topic
        contract: plant_node, full_vehicle_node, bridge_node), ``controller``, ``inverse``,
        ``recorder`` or ``viewer``.
    summary : str
        What it is, in one line (the parameter reference's heading).
    parameters : str
        Attribute of the module holding its parameter table (a sequence of
        :class:`mr_common.params.Param`), or a function of no arguments returning it.
    composable : bool
        Whether ``mrsus_container`` can hold it.

    """

    name: str
    package: str
    target: str
    role: str
    summary: str
    parameters: str
    composable: bool = True

    @property
    def module(self) -> str:
        """Return the module of the node class and of its ``main``."""
        return self.target.partition(':')[0]


#: Every node, in the order of the parameter reference.
NODES: tuple[NodeSpec, ...] = (
    NodeSpec('plant_node', 'mr_damper_plant', 'mr_damper_plant.nodes.plant_node:PlantNode',
             'plant', 'the quarter car with its MR damper on a road', 'PLANT_PARAMS'),
    NodeSpec('controller_node', 'mr_suspension_control',
             'mr_suspension_control.nodes.controller_node:ControllerNode',
             'controller', 'one control law of the registry', 'parameters'),
    NodeSpec('inverse_node', 'mr_inverse_model', 'mr_inverse_model.inverse_node:InverseNode',
             'inverse', 'force request -> coil current', 'INVERSE_PARAMS'),
    NodeSpec('recorder_node', 'mr_suspension_control',
             'mr_suspension_control.nodes.recorder_node:RecorderNode',
             'recorder', 'every contract topic to MCAP', 'RECORDER_PARAMS'),
    NodeSpec('live_view', 'mr_suspension_control',
             'mr_suspension_control.recording.live_view:LiveViewNode',
             'viewer', 'the topics to Foxglove over WebSocket', 'LIVE_VIEW_PARAMS',
             composable=False),
    NodeSpec('full_vehicle_node', 'mr_damper_plant',
             'mr_damper_plant.nodes.full_vehicle_node:FullVehicleNode',
             'plant', 'the 7-DOF full vehicle, four namespaced corners', 'FULL_VEHICLE_PARAMS'),
    NodeSpec('modal_controller_node', 'mr_suspension_control',
             'mr_suspension_control.nodes.modal_controller_node:ModalControllerNode',
             'controller', 'the central heave/pitch/roll law', 'MODAL_PARAMS'),
    NodeSpec('bridge_node', 'mr_damper_bridge', 'mr_damper_bridge.bridge_node:BridgeNode',
             'plant', 'the lifecycle bridge to a damper ECU on CAN', 'BRIDGE_PARAMS'),
)

#: Console scripts the runners start that are not nodes of the graph: name -> package.
TOOLS: dict[str, str] = {
    'virtual_ecu': 'mr_damper_bridge',
    'lifecycle_drive': 'mr_damper_bridge',
    'mrsus_container': 'mr_suspension_control',
}

_BY_NAME = {s.name: s for s in NODES}

#: Nodes ``mrsus_container`` can hold.
CONTAINER_NODES: tuple[str, ...] = tuple(s.name for s in NODES if s.composable)


def spec(name: str) -> NodeSpec:
    """Return the spec of node ``name``; KeyError naming the known nodes otherwise."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise KeyError(f'no node {name!r}; the nodes are {", ".join(_BY_NAME)}') from None


def package_of(executable: str) -> str:
    """Return the package that installs ``executable`` (a node or one of :data:`TOOLS`)."""
    if executable in TOOLS:
        return TOOLS[executable]
    return spec(executable).package


def _module(node: NodeSpec) -> Any:
    return importlib.import_module(node.module)


def node_class(name: str) -> type:
    """Import and return the rclpy node class of ``name``."""
    node = spec(name)
    return getattr(_module(node), node.target.partition(':')[2])


def parameter_table(name: str) -> Sequence[Any]:
    """Import and return the declared parameters (``Param`` objects) of node ``name``."""
    node = spec(name)
    table = getattr(_module(node), node.parameters)
    return tuple(table() if callable(table) else table)
