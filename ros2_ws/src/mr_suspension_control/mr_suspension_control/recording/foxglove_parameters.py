# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Foxglove's parameters capability over the ROS parameter services of the graph's nodes.

The live view's server (:class:`~.live_view.LiveForwarder`) advertises ``parameters``
with a :class:`ParameterBridge` as its listener: Foxglove's Parameters panel lists each
named node's parameters as ``<node>:<parameter>`` (``controller_node:fuzzy.k_u``) and a
value set there goes to the node's ``set_parameters`` service, so it is validated as with
``ros2 param set`` (range, read-only, the controller's own checks) and applied as the
node applies it (the controller: at most once per diagnostics period). The answer is the
node's value after the call: a refused set shows the value kept.

The SDK calls the listener on its own thread; each call waits (at most ``timeout_s``) for
the node's answer, which the recorder's executor delivers.
"""
from __future__ import annotations

import threading
from typing import Any, Sequence

from foxglove.websocket import Parameter as FoxParameter
from foxglove.websocket import ServerListener
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters
from rclpy.parameter import Parameter, parameter_value_to_python

__all__ = ['ParameterBridge', 'SEPARATOR']

#: Between the node's name and the parameter's in the names Foxglove shows.
SEPARATOR = ':'


class ParameterBridge(ServerListener):
    """
    Get and set the parameters of ``nodes`` (names relative to ``node``'s namespace).

    Create it before the executor spins (its service clients are made here).
    """

    def __init__(self, node: Any, nodes: Sequence[str], timeout_s: float = 2.0) -> None:
        super().__init__()
        self.timeout_s = float(timeout_s)
        self.sets = 0      #: parameters a client set (accepted or not)
        self.refused = 0   #: of those, refused by the node
        self._clients = {}
        for name in nodes:
            full = node.resolve_service_name(name)
            self._clients[name.strip('/')] = tuple(
                node.create_client(kind, f'{full}/{suffix}') for kind, suffix in (
                    (ListParameters, 'list_parameters'), (GetParameters, 'get_parameters'),
                    (SetParameters, 'set_parameters')))

    def _call(self, client: Any, request: Any) -> Any:
        """Return the response, or None when the node does not answer in time."""
        if not client.service_is_ready():
            return None
        answered = threading.Event()
        future = client.call_async(request)
        future.add_done_callback(lambda _f: answered.set())
        if not answered.wait(self.timeout_s):
            future.cancel()
            return None
        return future.result()

    def _values(self, node: str, names: Sequence[str] | None = None) -> list[FoxParameter]:
        lister, getter, _ = self._clients[node]
        if names is None:
            listed = self._call(lister, ListParameters.Request())
            names = [] if listed is None else sorted(listed.result.names)
        got = self._call(getter, GetParameters.Request(names=list(names))) if names else None
        if got is None:
            return []
        out = []
        for name, value in zip(names, got.values):
            python = parameter_value_to_python(value)
            if isinstance(python, (bool, int, float, str)):  # arrays: not worth a panel row
                out.append(FoxParameter(f'{node}{SEPARATOR}{name}', value=python))
        return out

    # -- the SDK's callbacks ---------------------------------------------------------------
    def on_get_parameters(self, client: Any, param_names: list[str], request_id: Any = None
                          ) -> list[FoxParameter]:
        """Return the named parameters (all of every node when none is named)."""
        if not param_names:
            return [p for node in self._clients for p in self._values(node)]
        wanted: dict[str, list[str]] = {}
        for full in param_names:
            node, _, name = full.partition(SEPARATOR)
            if node in self._clients and name:
                wanted.setdefault(node, []).append(name)
        return [p for node, names in wanted.items() for p in self._values(node, names)]

    def on_set_parameters(self, client: Any, parameters: list[FoxParameter],
                          request_id: Any = None) -> list[FoxParameter]:
        """Set each parameter through its node's service; return the values it holds now."""
        by_node: dict[str, list[Parameter]] = {}
        for fox in parameters:
            node, _, name = fox.name.partition(SEPARATOR)
            if node not in self._clients or not name:
                continue
            by_node.setdefault(node, []).append(Parameter(name, value=fox.get_value()))
        out = []
        for node, params in by_node.items():
            setter = self._clients[node][2]
            answer = self._call(setter, SetParameters.Request(
                parameters=[p.to_parameter_msg() for p in params]))
            self.sets += len(params)
            results = [] if answer is None else answer.results
            self.refused += len(params) - sum(1 for r in results if r.successful)
            out += self._values(node, [p.name for p in params])
        return out

    def destroy(self, node: Any) -> None:
        """Drop the service clients."""
        for clients in self._clients.values():
            for client in clients:
                node.destroy_client(client)
        self._clients = {}
