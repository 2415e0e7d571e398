# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``live_view``: the graph's topics served to Foxglove over its WebSocket protocol, throttled.

``ros2 run mr_suspension_control live_view --ros-args -p port:=8765``
(or ``run_graph --live``), then in Foxglove: *Open connection* → *Foxglove WebSocket* →
``ws://127.0.0.1:8765``, and *Import layout* ``config/foxglove_layout.json``.

The node subscribes to every contract topic (relative names, so it follows a namespace)
**best effort, volatile**: it sends no acknowledgements and asks the publishers to keep
nothing for it, so a slow browser can never hold the loop back. It keeps the newest
message per topic and forwards, at most ``max_rate_hz`` times a second per topic, the raw
CDR bytes with their ros2msg schema (the same schemas the recorder writes), so Foxglove
decodes them as it decodes a recording. The server listens on ``host`` (default
``127.0.0.1``: nothing leaves this machine unless asked) and is the ``foxglove-sdk``
package's (the C++ foxglove_bridge is not installable here).

The forwarding itself is :class:`LiveForwarder` (no ROS in it), which the recorder also
runs (``recorder_node`` ``live_port``, what ``run_graph --live`` uses): there it is fed
from the subscriptions the recorder has anyway, so the loop's publishers gain no reader
and the live view costs the loop nothing on the wire.
"""
from __future__ import annotations

import sys
import time
from typing import Any

from mr_common import diagnostics as diag
from mr_common import params as cp
from mr_common import publishing
from mr_common import runner
from mr_common import topics as t
from mr_common import wire
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.task import Future

from .schema import message_definition

__all__ = ['LiveViewNode', 'LiveForwarder', 'LIVE_VIEW_PARAMS', 'main', 'live_qos']

LIVE_VIEW_PARAMS = (
    cp.Param('host', '127.0.0.1', 'address the WebSocket server listens on (127.0.0.1: this '
             'machine only)'),
    cp.Param('port', 8765, 'WebSocket port (0 = any free port, logged)', range=(0, 65535)),
    cp.Param('max_rate_hz', 100.0, 'most messages forwarded per second and topic (the newest '
             'is kept; 1 kHz is more than a browser plot needs)', range=(0.1, 5000.0)),
    cp.Param('topics', list(t.CONTRACT_TOPIC_NAMES), 'contract topics to serve'),
)


def live_qos() -> QoSProfile:
    """
    Return the live view's QoS: best effort, volatile, depth 1.

    It is compatible with the reliable publishers and costs them nothing (no
    acknowledgements, no history kept for this reader).
    """
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=ReliabilityPolicy.BEST_EFFORT,
                      durability=DurabilityPolicy.VOLATILE)


class LiveForwarder:
    """
    The newest CDR message per topic, sent to a Foxglove WebSocket server when asked.

    Parameters
    ----------
    topics : dict
        Resolved topic name -> ``pkg/msg/Type`` of every topic to serve.
    host, port : str, int
        Where the server listens (port 0: any free port, then :attr:`port`).
    listener : foxglove.websocket.ServerListener, optional
        Answers the parameters capability (:class:`~.foxglove_parameters.ParameterBridge`);
        the server advertises ``parameters`` with it.
    clock_topic : str, optional
        A topic of ``rosgraph_msgs/Clock`` whose value the server broadcasts as its time
        (capability ``time``: a lockstep run scrubs in simulated time).

    Raises
    ------
    ValueError
        The server cannot listen there (one line).

    """

    def __init__(self, topics: dict[str, str], host: str, port: int, listener: Any = None,
                 clock_topic: str | None = None) -> None:
        import foxglove
        from foxglove.websocket import Capability
        capabilities = ([Capability.Parameters] if listener is not None else []) + (
            [Capability.Time] if clock_topic else [])
        self.clock_topic = clock_topic
        try:
            self.server = foxglove.start_server(name='mrsus', host=host, port=port,
                                                capabilities=capabilities,
                                                server_listener=listener)
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types
            raise ValueError(f"cannot serve on {host}:{port} ({' '.join(str(exc).split())}); "
                             'pick a free port') from None
        self.host, self.port = host, self.server.port
        self.channels = {
            topic: foxglove.Channel(topic, schema=foxglove.Schema(
                name=type_name, encoding='ros2msg',
                data=message_definition(type_name).encode()), message_encoding='cdr')
            for topic, type_name in topics.items()}
        #: topic -> (CDR bytes, wall time ns) of the newest message not yet sent; a
        #: subscription callback only stores into it (a dict assignment, nothing more).
        self.latest: dict[str, tuple[bytes, int]] = {}
        self.forwarded = dict.fromkeys(topics, 0)

    def forward(self) -> None:
        """Send the newest message of each topic that has a new one."""
        latest = self.latest  # the callbacks hold this dict: empty it, do not replace it
        for topic, (data, stamp) in list(latest.items()):
            self.channels[topic].log(data, log_time=stamp)
            self.forwarded[topic] += 1
            if topic == self.clock_topic:
                try:
                    self.server.broadcast_time(wire.decode_clock(data))
                except wire.MalformedMessage:
                    pass  # forwarded as it came; only the time is not moved
        latest.clear()

    def stop(self) -> None:
        self.server.stop()


def recorder_forwarder(node: Any, topics: dict[str, str], others: list[str],
                       simulated: bool) -> Any:
    """
    Return the recorder's live view: its topics, controllers' parameters, simulated time.

    The run's controllers' parameters are tuned from Foxglove's Parameters panel; with
    ``simulated`` time the server broadcasts the latest ``/clock``.

    ``node`` is the recorder (its ``live_host``/``live_port`` parameters); ``others`` the
    run's other nodes. With ``live_feed`` (``run_graph --live``) the recorder serves no
    server of its own: a :class:`~.live_hub.LiveFeed` sends the same to the invocation's
    hub, which answers the parameters. Raises ValueError when the server cannot listen or
    no hub answers.
    """
    clock = t.CLOCK if simulated and t.CLOCK in topics else None
    if node.params['live_feed']:
        from .live_hub import LiveFeed
        return LiveFeed(topics, node.params['live_feed'], node.params['live_port'], clock)
    from .foxglove_parameters import ParameterBridge
    controllers = [name for name in others if name.endswith('controller_node')]
    bridge = ParameterBridge(node, controllers) if controllers else None
    return LiveForwarder(topics, node.params['live_host'], node.params['live_port'],
                         listener=bridge, clock_topic=clock)


class LiveViewNode(Node):
    """Contract topics -> Foxglove WebSocket, throttled per topic (see the module)."""

    def __init__(self, node_name: str = 'live_view', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        p = cp.declare_parameters(self, LIVE_VIEW_PARAMS)
        cp.check_unknown_parameters(self)
        self.params = p
        unknown = [name for name in p['topics'] if name not in t.TOPIC_BY_NAME]
        if unknown:
            raise cp.NodeParameterError(
                f"parameter 'topics' = {unknown!r} is not allowed: each one of "
                f"[{', '.join(topic.name for topic in t.TOPICS)}]")
        resolved = {self.resolve_topic_name(diag.DIAGNOSTICS_TOPIC if name == t.DIAGNOSTICS
                                            else name): t.TOPIC_BY_NAME[name]
                    for name in p['topics']}
        try:
            self.live = LiveForwarder({name: topic.type_name for name, topic in resolved.items()},
                                      p['host'], p['port'])
        except ValueError as exc:
            raise cp.NodeParameterError(
                f"parameter 'port' = {p['port']!r} is not allowed: {exc}") from None
        self.port = self.live.port
        self.received = dict.fromkeys(resolved, 0)
        self.forwarded = self.live.forwarded
        self._subs = [self.create_subscription(topic.msg_type, name, self._make_callback(name),
                                               live_qos(), raw=True)
                      for name, topic in resolved.items()]
        self._timer = self.create_timer(1.0 / p['max_rate_hz'], self.live.forward,
                                        clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._pub_diag = publishing.diagnostics_publisher(self)  # its own status, as every node
        self._status_before = (time.monotonic(), 0)
        self._status_timer = self.create_timer(1.0, self._publish_status,
                                               clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.done = Future()  # runs until stopped
        self.get_logger().info(f'serving {len(resolved)} topics to Foxglove on '
                               f"ws://{p['host']}:{self.port} at most {p['max_rate_hz']:g} "
                               'messages/s per topic')

    def _make_callback(self, topic: str):
        latest = self.live.latest
        received = self.received

        def on_message(data: bytes) -> None:
            latest[topic] = (data, time.time_ns())
            received[topic] += 1
        return on_message

    def _publish_status(self) -> None:
        if not self.context.ok():
            return
        now, forwarded = time.monotonic(), sum(self.forwarded.values())
        before_s, before = self._status_before
        self._status_before = (now, forwarded)
        values = {diag.ROLE_KEY: 'live_view', 'url': f"ws://{self.params['host']}:{self.port}",
                  'received': sum(self.received.values()), 'forwarded': forwarded,
                  diag.NODE_KEY: self.get_fully_qualified_name()}
        message = (f'{forwarded - before} messages forwarded in the last {now - before_s:.1f} s '
                   f"on {values['url']}")
        status = diag.diagnostic_status(
            diag.status_name(self.get_fully_qualified_name(), 'live_view'), diag.SIMULATION,
            values, message=message)
        self._pub_diag.publish(diag.diagnostic_array(self.get_clock().now().to_msg(), [status]))

    def finish(self) -> None:
        self._status_timer.cancel()
        self._timer.cancel()
        self.live.stop()
        self.get_logger().info(f'received {sum(self.received.values())}, forwarded '
                               f'{sum(self.forwarded.values())} messages')


def main(args: list[str] | None = None) -> int:
    return runner.run_node('live_view', lambda context: LiveViewNode(context=context), args,
                           help_params=lambda: LIVE_VIEW_PARAMS,
                           description=__doc__.strip().splitlines()[0])


if __name__ == '__main__':
    sys.exit(main())
