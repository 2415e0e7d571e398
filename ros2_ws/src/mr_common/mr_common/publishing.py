# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""A publisher that counts what it published (the recorder's 'none lost' check)."""
from __future__ import annotations

from typing import Any, Callable

from rclpy.qos import QoSProfile

from .topics import publisher_qos

__all__ = ['CountingPublisher']


class CountingPublisher:
    """A publisher that counts what it published (the recorder's 'none lost' check)."""

    __slots__ = ('publisher', 'count', 'topic_name', '_publish')

    def __init__(self, node: Any, msg_type: type, topic: str, qos: QoSProfile | None = None
                 ) -> None:
        self.publisher = node.create_publisher(msg_type, topic,
                                               publisher_qos() if qos is None else qos)
        self.count = 0
        self.topic_name = self.publisher.topic_name
        self._publish = self.publisher.publish

    def publish(self, msg: Any) -> None:
        self._publish(msg)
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

        def send(data: bytes) -> None:
            raw(data)
            self.count += 1
        return send

    def wait_for_all_acked(self, timeout_s: float) -> bool:
        from rclpy.duration import Duration
        return self.publisher.wait_for_all_acked(Duration(nanoseconds=int(timeout_s * 1e9)))
