# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""A publisher that counts what it published (the recorder's 'none lost' check)."""
from __future__ import annotations

from typing import Any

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

    def wait_for_all_acked(self, timeout_s: float) -> bool:
        from rclpy.duration import Duration
        return self.publisher.wait_for_all_acked(Duration(nanoseconds=int(timeout_s * 1e9)))
