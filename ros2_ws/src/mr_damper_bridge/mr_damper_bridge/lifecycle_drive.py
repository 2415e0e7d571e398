# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``lifecycle_drive NODE TRANSITION...``: drive a managed node through its lifecycle services.

``lifecycle_drive /bridge_node configure activate`` calls
``/bridge_node/change_state`` once per transition (``configure``,
``activate``, ``deactivate``, ``cleanup``, ``shutdown``) and prints the state
reached; what ``ros2 lifecycle set`` does on a full ROS install (the ros2 CLI
is not on PyPI). Each verb is sent as the transition valid in the node's current
state (``get_available_transitions``): ``shutdown`` has one id per state. A verb not
valid there is refused here, naming the valid ones, without asking the node. Exit 0
when every transition succeeded, 1 when one was refused (the node stays where it was),
2 on bad arguments or no such node.
"""
from __future__ import annotations

import argparse
import sys
import time

from .lifecycle import transition_id, VERBS

__all__ = ['main', 'TRANSITIONS', 'change_state']

#: The verbs this drives (``shutdown`` maps to the id of the current state's).
TRANSITIONS = VERBS


def change_state(node: object, target: str, transitions: list[str], timeout_s: float = 10.0,
                 executor: object = None) -> tuple[bool, str]:
    """
    Ask ``target`` (a node name) for each transition from ``node``; (ok, last state).

    ``executor`` spins ``node`` (it must have been added to it).
    """
    from lifecycle_msgs.msg import Transition
    from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
    name = target if target.startswith('/') else '/' + target
    change = node.create_client(ChangeState, f'{name}/change_state')
    get = node.create_client(GetState, f'{name}/get_state')
    options = node.create_client(GetAvailableTransitions,
                                 f'{name}/get_available_transitions')

    def call(client, request, again_s=None):
        """Return the answer or None; a query (``again_s``) is asked again that often."""
        deadline = time.monotonic() + timeout_s
        while True:
            future = client.call_async(request)
            until = min(deadline, time.monotonic() + (again_s or timeout_s))
            while not future.done() and time.monotonic() < until:
                executor.spin_until_future_complete(future, timeout_sec=0.1)
            if future.done():
                return future.result()
            # A service just discovered may not yet have matched our reply reader.
            client.remove_pending_request(future)
            if time.monotonic() >= deadline:
                return None

    deadline = time.monotonic() + timeout_s
    # Every client matched first: a request sent before its service is discovered is lost.
    for client, service in ((change, 'change_state'), (get, 'get_state'),
                            (options, 'get_available_transitions')):
        while not client.wait_for_service(timeout_sec=0.1):
            if time.monotonic() > deadline:
                return False, f'no lifecycle service {name}/{service}'
    state = '?'
    try:
        for tr in transitions:
            listed = call(options, GetAvailableTransitions.Request(), again_s=2.0)
            if listed is None:
                return False, f'{tr}: no answer from {name}/get_available_transitions'
            available = [(d.transition.id, d.transition.label)
                         for d in listed.available_transitions]
            tid = transition_id(tr, available)
            if tid is None:
                got = call(get, GetState.Request(), again_s=2.0)
                state = got.current_state.label if got is not None else '?'
                return False, (f'{tr} is not a transition of state {state} (valid there: '
                               f"{', '.join(sorted({b for _, b in available})) or 'none'})")
            request = ChangeState.Request()
            request.transition = Transition(id=tid)
            answer = call(change, request)
            got = call(get, GetState.Request(), again_s=2.0)
            state = got.current_state.label if got is not None else '?'
            if answer is None or not answer.success:
                return False, f'{tr} refused; state {state}'
        return True, state
    finally:
        for client in (change, get, options):
            node.destroy_client(client)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='lifecycle_drive', description='Drive a lifecycle '
                                     "node's transitions through its services.")
    parser.add_argument('node', help='node name, e.g. /bridge_node')
    parser.add_argument('transitions', nargs='+', choices=TRANSITIONS)
    parser.add_argument('--timeout', type=float, default=10.0, help='per call (s)')
    args = parser.parse_args(argv)
    import rclpy
    from rclpy.context import Context
    context = Context()
    rclpy.init(context=context)
    from rclpy.executors import SingleThreadedExecutor
    node = rclpy.create_node('lifecycle_drive', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        ok, state = change_state(node, args.node, args.transitions, args.timeout, executor)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown(context=context)
    if not ok:
        print(f'lifecycle_drive: error: {args.node}: {state}', file=sys.stderr, flush=True)
        return 2 if state.startswith('no lifecycle') else 1
    print(f'lifecycle_drive: {args.node}: {state}', flush=True)
    return 0


if __name__ == '__main__':
    sys.exit(main())
