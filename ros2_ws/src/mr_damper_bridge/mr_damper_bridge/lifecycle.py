# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
A lifecycle node's transitions, answered whatever is asked: never a crash.

rclpy 7's ``change_state`` service raises ``Transition is not registered`` out of the
executor for a transition that is not valid in the current state (activate while
unconfigured, configure while active, the shutdown id of another state), which ends the
node. :func:`guard_change_state` puts a service callback in front of rclpy's that refuses
such a request with ``success = false`` and one warning naming the state and the valid
transitions. :func:`transition_id` maps a verb (``configure`` ... ``shutdown``) to the
transition valid in a state (``shutdown`` has one id per state), for ``lifecycle_drive``.
"""
from __future__ import annotations

from typing import Any, Iterable

__all__ = ['guard_change_state', 'transition_id', 'VERBS']

#: The verbs of a managed node's primary transitions.
VERBS = ('configure', 'activate', 'deactivate', 'cleanup', 'shutdown')


def transition_id(verb: str, available: Iterable[tuple[int, str]]) -> int | None:
    """Return the id of the transition labelled ``verb`` among (id, label) pairs, or None."""
    for tid, label in available:
        if label == verb:
            return int(tid)
    return None


def _available(node: Any) -> list[tuple[int, str]]:
    # (id, label, start id, start label, goal id, goal label) per valid transition
    return [(d[0], d[1]) for d in node._state_machine.available_transitions]


def guard_change_state(node: Any) -> None:
    """Answer every ``change_state`` request of ``node`` (a ``LifecycleNode``); see module."""
    service = node._service_change_state
    inner = service.callback

    def change_state(request: Any, response: Any) -> Any:
        state = node._state_machine.current_state[1]
        available = _available(node)
        label = request.transition.label
        tid = (transition_id(label, available) if label
               else int(request.transition.id))
        if tid is None or tid not in {a for a, _ in available}:
            asked = label or f'id {request.transition.id}'
            node.get_logger().warning(
                f"refused transition {asked!r} in state '{state}': valid here "
                f"{sorted({b for _, b in available}) or 'none'}")
            response.success = False
            return response
        request.transition.id = tid
        request.transition.label = ''
        try:
            return inner(request, response)
        except Exception as exc:  # noqa: BLE001 - rclpy's RCLError: answered, never raised
            node.get_logger().error(f'transition {tid} in state {state!r} failed: '
                                    f"{' '.join(str(exc).split())}")
            response.success = False
            return response

    service.callback = change_state
