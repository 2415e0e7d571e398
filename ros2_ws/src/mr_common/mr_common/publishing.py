# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""A publisher that counts what it published (the recorder's 'none lost' check)."""
from __future__ import annotations

from typing import Any, Callable

from rclpy.qos import QoSProfile

from .intra_process import bus_for
from .topics import publisher_qos

__all__ = ['CountingPublisher']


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
        route = self.route
        if route is None:
            self._publish(msg)
        elif route.external or (not route.settled and route.unsettled_external()):
            route.sent_middleware += 1
            self._publish(msg)
        else:
            route.deliver(msg if isinstance(msg, bytes) else _serialize(msg))
        self.count += 1

    def raw_sender(self) -> Callable[[bytes], None]:
        """
        Return a function that publishes serialised bytes (and counts them), for a hot loop.

        It calls the publisher's ``publish_raw`` directly, without rclpy's per-call type
        test and handle guard (about half the cost of :meth:`publish`). Only for bytes
        (``wire.encode_*`` with :func:`~mr_common.wire.raw_codec_ok` true), and only from the
        callbacks and timers of a node whose publisher is alive (not after
        ``destroy_node``).
        """
        raw = self.publisher.handle.publish_raw
        route = self.route
        if route is None:
            def send(data: bytes) -> None:
                raw(data)
                self.count += 1
            return send

        def send_routed(data: bytes) -> None:
            if route.external or (not route.settled and route.unsettled_external()):
                route.sent_middleware += 1
                raw(data)
            else:
                route.deliver(data)
            self.count += 1
        return send_routed

    def wait_for_all_acked(self, timeout_s: float) -> bool:
        from rclpy.duration import Duration
        return self.publisher.wait_for_all_acked(Duration(nanoseconds=int(timeout_s * 1e9)))


def _serialize(msg: Any) -> bytes:
    from rclpy.serialization import serialize_message
    return serialize_message(msg)
