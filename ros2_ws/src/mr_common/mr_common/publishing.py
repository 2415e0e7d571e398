# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""What a publishing node needs beside its publishers: the start-up wait, its diagnostics."""
from __future__ import annotations

from typing import Any, Iterable, Sequence

from . import topics as t
from .params import NodeParameterError, Param
from .transport import CountingPublisher

__all__ = ['WAIT_FOR_SUBSCRIBERS', 'awaited_publishers',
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
