# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""A publisher that counts what it published (the recorder's 'none lost' check)."""
from __future__ import annotations

from typing import Any, Callable, Iterable, Sequence

from rclpy.qos import QoSProfile

from . import topics as t
from .intra_process import bus_for
from .params import NodeParameterError, Param
from .topics import publisher_qos

__all__ = ['CountingPublisher', 'WAIT_FOR_SUBSCRIBERS', 'awaited_publishers',
           'lacking_subscribers', 'lacking_note', 'diagnostics_publisher']

#: The start-up wait of a node in the plant's role (plant, full vehicle, bridge) for the
#: readers of every topic it publishes that they record. ``min_subscribers`` counts the
#: readers of ``damper/state`` only; a recorder subscribes to its topics one by one, so a
#: short run could start (and end) before its other subscriptions matched, and a lockstep
#: plant's history leaves with it (seen: a 0.5 s run recorded with no body/acceleration,
#: wheel/dynamic_load or /clock message).
WAIT_FOR_SUBSCRIBERS = Param(
    'wait_for_subscribers', [''], 'published topics that must each have a matched subscriber '
    'before sample 0 (a recorder: the topics it records)')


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


def diagnostics_publisher(node: Any) -> CountingPublisher:
    """
    Return a counting publisher of ``/diagnostics``, always through the middleware.

    A node reports from its construction on, before the graph's other processes have
    matched. What the intra-process bus delivers while no subscriber outside the process is
    matched never enters the middleware's transient-local history, so a recorder in another
    process that matched later missed a composed node's first report (seen: a composed
    bridge's recording one diagnostics message short). At one message a second the bus
    saves nothing here.
    """
    # Absolute: an aggregator on /diagnostics hears the corner nodes too (diagnostics.py).
    return CountingPublisher(node, t.TOPIC_BY_NAME[t.DIAGNOSTICS].msg_type, '/' + t.DIAGNOSTICS,
                             intra_process=False)


def awaited_publishers(node: Any, publishers: Iterable[CountingPublisher],
                       names: Sequence[str]) -> list[CountingPublisher]:
    """
    Return the publishers of ``names`` (the ``wait_for_subscribers`` parameter's value).

    Names resolve in the node's namespace; empty names are ignored. Raises
    :class:`~mr_common.params.NodeParameterError` naming any topic the node does not publish.
    """
    by_topic = {pub.topic_name: pub for pub in publishers}
    wanted = [(name, node.resolve_topic_name(name)) for name in names if name]
    unknown = [name for name, resolved in wanted if resolved not in by_topic]
    if unknown:
        raise NodeParameterError(
            f"parameter 'wait_for_subscribers' = {unknown!r} is not allowed: each must be a "
            f"topic this node publishes ({', '.join(sorted(by_topic))})")
    return [by_topic[resolved] for _, resolved in wanted]


def lacking_subscribers(publishers: Iterable[CountingPublisher]) -> list[str]:
    """Topic names of ``publishers`` that have no matched subscriber yet."""
    return [pub.topic_name for pub in publishers
            if pub.publisher.get_subscription_count() < 1]


def lacking_note(publishers: Iterable[CountingPublisher]) -> str:
    """'; no reader yet on a, b' for a start-up timeout message, or '' when none lacks."""
    lacking = lacking_subscribers(publishers)
    return f"; no reader yet on {', '.join(lacking)}" if lacking else ''


def _serialize(msg: Any) -> bytes:
    from rclpy.serialization import serialize_message
    return serialize_message(msg)
