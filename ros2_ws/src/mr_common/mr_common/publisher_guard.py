# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Who may talk to a node: more publishers on an input than the contract has is a hijack.

rclpy 7.1.6 gives no publisher identity per message (no GID in the message info, and a
message-info callback under ``EventsExecutor`` raises ``SystemError``), so a message cannot
be attributed. What can be seen is the graph: :class:`PublisherGuard` asks it (the graph
API, ``get_publishers_info_by_topic``) for the publishers of each input topic, and while any
topic has more than its expected number, the node treats the topic as hijacked: it refuses
its messages and reports ERROR naming the publishing nodes. This is **detection, not
authentication**: a hijacker that replaces the legitimate publisher, or a second node that
publishes nothing, look alike to it. Beyond one host, SROS2 with
``ROS_SECURITY_STRATEGY=Enforce`` is the protection.
"""
from __future__ import annotations

from typing import Any, Mapping

__all__ = ['PublisherGuard']


class PublisherGuard:
    """
    Watch the publishers of a node's input topics.

    Parameters
    ----------
    node : rclpy.node.Node
    expected : mapping
        Resolved topic name -> largest number of publishers the contract allows there
        (0 or less: not watched).

    """

    def __init__(self, node: Any, expected: Mapping[str, int]) -> None:
        self.node = node
        self.expected = {topic: int(n) for topic, n in expected.items() if int(n) > 0}
        self.extra: dict[str, list[str]] = {}   #: hijacked topic -> its publishers' nodes
        self.detections = 0                      #: times a hijack began
        self.refused = 0                         #: messages refused while hijacked

    @property
    def hijacked(self) -> bool:
        return bool(self.extra)

    def check(self) -> bool:
        """Ask the graph now; returns whether any watched topic is hijacked."""
        extra: dict[str, list[str]] = {}
        for topic, allowed in self.expected.items():
            try:
                # The count first: a plant checks every supervisor period (20 ms), and the
                # endpoint infos (a Python object per publisher and its QoS) cost several
                # times more; they are asked for only to name a hijack's publishers.
                if self.node.count_publishers(topic) <= allowed:
                    continue
                infos = self.node.get_publishers_info_by_topic(topic)
            except Exception:  # noqa: BLE001 - a shutting-down context: keep the last view
                return self.hijacked
            if len(infos) > allowed:
                extra[topic] = sorted(
                    f"{i.node_namespace.rstrip('/')}/{i.node_name}" for i in infos)
        if extra and not self.extra:
            self.detections += 1
            self.node.get_logger().error(
                'more publishers than the contract allows on ' + '; '.join(
                    f'{topic}: {nodes}' for topic, nodes in extra.items())
                + ': refusing those topics until only the expected publisher is left')
        elif self.extra and not extra:
            self.node.get_logger().warning('extra publishers gone: accepting inputs again')
        self.extra = extra
        return self.hijacked

    def refuses(self, topic: str) -> bool:
        """Return True (and count it) if messages on ``topic`` are to be refused now."""
        if topic in self.extra:
            self.refused += 1
            return True
        return False

    def report(self) -> dict[str, Any]:
        """Diagnostics values: the publishers of a hijacked topic, detections, refusals."""
        return {'hijack_detections': self.detections, 'hijack_refused': self.refused,
                'extra_publishers': '; '.join(f'{t}: {",".join(n)}'
                                              for t, n in self.extra.items()) or 'none'}
