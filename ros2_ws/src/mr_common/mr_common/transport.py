# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
How a node publishes and subscribes: the one seam between the nodes and the middleware.

Every node of mrsus publishes with :class:`CountingPublisher` and subscribes with
:func:`create_subscription`, both from here. In a node's own process they are rclpy's
publisher and raw subscription. In a process whose context has an
:mod:`~mr_common.intra_process` bus (nodes composed with ``mrsus_container`` or the
composed runners), the publisher of a loop topic joins the bus and the subscription
listens on both paths; the bus decides per message, in one place
(:meth:`~mr_common.intra_process.Route.through_middleware`), whether it goes through the
middleware or straight to the subscriptions in the process. A node never sees which.
"""
from __future__ import annotations

from typing import Any, Callable

from rclpy.qos import QoSProfile

from .intra_process import bus_for
from .topics import publisher_qos

__all__ = ['CountingPublisher', 'create_subscription']


class CountingPublisher:
    """
    A publisher that counts what it published (the recorder's 'none lost' check).

    In a context with an :mod:`~mr_common.intra_process` bus (nodes composed in one
    process), it joins the bus unless ``intra_process=False``: while no subscriber outside
    the bus is matched, its messages go straight to the subscriptions on the bus.
    """

    __slots__ = ('publisher', 'count', 'topic_name', '_publish', 'route')

    def __init__(self, node: Any, msg_type: type, topic: str, qos: QoSProfile | None = None,
                 intra_process: bool = True) -> None:
        qos = publisher_qos() if qos is None else qos
        bus = bus_for(node.context) if intra_process else None
        if bus is None:
            self.route = None
            self.publisher = node.create_publisher(msg_type, topic, qos)
        else:
            from rclpy.event_handler import PublisherEventCallbacks
            self.route = bus.route(node, node.resolve_topic_name(topic), qos)
            self.publisher = node.create_publisher(
                msg_type, topic, qos,
                event_callbacks=PublisherEventCallbacks(matched=self.route.on_matched))
            self.route.count_matched = self.publisher.get_subscription_count
        self.count = 0
        self.topic_name = self.publisher.topic_name
        self._publish = self.publisher.publish

    def publish(self, msg: Any) -> None:
        """Publish ``msg`` (a message or its CDR bytes) where :class:`Route` decides."""
        route = self.route
        if route is None or route.through_middleware():
            self._publish(msg)
        else:
            route.deliver(msg if isinstance(msg, bytes) else _serialize(msg))
        self.count += 1

    def raw_sender(self) -> Callable[[bytes], None]:
        """
        Return a function that publishes serialised bytes (and counts them), for a hot loop.

        It calls the publisher's ``publish_raw`` directly, without rclpy's per-call type
        test and handle guard (about half the cost of :meth:`publish`). Only for bytes
        (``wire.encode_*`` with :func:`~mr_common.wire.raw_codec_ok` true), and only while
        the publisher is alive: from the node's callbacks and timers, or from a thread of
        its own that the node joins before ``destroy_node`` (the bridge's bus reader).
        """
        raw = self.publisher.handle.publish_raw
        route = self.route
        if route is None:
            def send(data: bytes) -> None:
                raw(data)
                self.count += 1
            return send

        def send_routed(data: bytes) -> None:
            if route.through_middleware():
                raw(data)
            else:
                route.deliver(data)
            self.count += 1
        return send_routed

    def wait_for_all_acked(self, timeout_s: float) -> bool:
        """Wait up to ``timeout_s`` until every reliable subscriber acknowledged (True)."""
        from rclpy.duration import Duration
        return self.publisher.wait_for_all_acked(Duration(nanoseconds=int(timeout_s * 1e9)))


def create_subscription(node: Any, msg_type: type, topic: str,
                        callback: Callable[[bytes], None], qos: Any,
                        observer: bool = False) -> Any:
    """
    Subscribe ``callback`` to raw messages of ``topic``, through the middleware and the bus.

    Returns the rclpy subscription (the middleware side). The callback gets the CDR bytes
    from either path, never the same message from both. ``observer``: see
    :meth:`IntraProcessBus.subscribe`.
    """
    sub = node.create_subscription(msg_type, topic, callback, qos, raw=True)
    bus = bus_for(node.context)
    if bus is not None:
        bus.subscribe(node, sub.topic_name, callback, qos, observer=observer)
    return sub


def _serialize(msg: Any) -> bytes:
    from rclpy.serialization import serialize_message
    return serialize_message(msg)
