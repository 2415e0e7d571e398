# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Every parameter the other nodes of a run hold, asked over their parameter services.

What a launcher passes is only what it overrides; a recording that says how it was made
needs each node's whole set (defaults included). :class:`ParameterSnapshot` asks each
named node once, as soon as its ``list_parameters`` and ``get_parameters`` services are
there (``ros2 param dump`` asks the same two), without blocking the recorder: the calls
are asynchronous, and a node that never answers is reported as such, not waited for.
"""
from __future__ import annotations

import functools
from typing import Any

from rcl_interfaces.srv import GetParameters, ListParameters
from rclpy.parameter import parameter_value_to_python

__all__ = ['ParameterSnapshot', 'own_parameters']


def _plain(value: Any) -> Any:
    """Return a parameter value as JSON takes it (arrays come as array.array or tuples)."""
    if isinstance(value, (list, tuple)) or type(value).__name__ == 'array':
        return [_plain(v) for v in value]
    if isinstance(value, bytes):
        return list(value)
    return value


def own_parameters(node: Any) -> dict[str, Any]:
    """Return every parameter of ``node`` (this process's node) by name."""
    return {name: _plain(param.value) for name, param in sorted(node._parameters.items())}


class ParameterSnapshot:
    """
    Ask the nodes named ``names`` (relative to ``node``'s namespace) for all their parameters.

    Call :meth:`poll` from a timer; :meth:`result` gives ``{name: {parameter: value}}``, a
    node not (yet) answered as ``{'unavailable': why}``.
    """

    def __init__(self, node: Any, names: list[str]) -> None:
        self._node = node
        self._clients: dict[str, tuple[Any, Any]] = {}
        self._state: dict[str, str] = {}
        self.values: dict[str, dict[str, Any]] = {}
        for name in names:
            full = node.resolve_service_name(name)  # namespaced as the recorder's topics
            self._clients[name] = (node.create_client(ListParameters, f'{full}/list_parameters'),
                                   node.create_client(GetParameters, f'{full}/get_parameters'))
            self._state[name] = 'never on the graph'

    @property
    def done(self) -> bool:
        return len(self.values) == len(self._clients)

    def poll(self) -> None:
        """Ask every node whose services have appeared and that was not asked yet."""
        for name, (lister, getter) in self._clients.items():
            if self._state[name] != 'never on the graph' or name in self.values:
                continue
            if lister.service_is_ready() and getter.service_is_ready():
                self._state[name] = 'asked, no answer'
                future = lister.call_async(ListParameters.Request())
                future.add_done_callback(functools.partial(self._listed, name))

    def _listed(self, name: str, future: Any) -> None:
        try:
            names = list(future.result().result.names)
        except Exception as exc:  # noqa: BLE001 - a node that went away mid-call
            self._state[name] = f'list_parameters failed: {exc}'
            return
        request = GetParameters.Request(names=names)
        self._clients[name][1].call_async(request).add_done_callback(
            functools.partial(self._got, name, names))

    def _got(self, name: str, names: list[str], future: Any) -> None:
        try:
            values = [_plain(parameter_value_to_python(v)) for v in future.result().values]
        except Exception as exc:  # noqa: BLE001 - a node that went away mid-call
            self._state[name] = f'get_parameters failed: {exc}'
            return
        self.values[name] = dict(sorted(zip(names, values)))
        self._state[name] = 'answered'

    def result(self) -> dict[str, dict[str, Any]]:
        """Each node's parameters, or ``{'unavailable': why}``."""
        return {name: self.values.get(name, {'unavailable': self._state[name]})
                for name in self._clients}

    def destroy(self) -> None:
        """Drop the service clients (the answers so far are kept)."""
        for name, (lister, getter) in self._clients.items():
            for client in (lister, getter):
                try:
                    self._node.destroy_client(client)
                except Exception as exc:  # noqa: BLE001 - a context shutting down on a signal
                    self._node.get_logger().warning(f'parameter client not destroyed: {exc}')
            if self._state[name] == 'never on the graph':
                self._state[name] = 'its parameter services never appeared'
