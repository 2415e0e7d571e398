# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Intra-process delivery between nodes composed in one process (rclcpp's intra-process comms).

rclpy has no intra-process path: between two nodes of one process, each message still
goes through the middleware, about 6.5 us to publish and 14 us to deliver a raw message
on this machine (``docs/architecture.md`` section 5). The composed graph sends 7 (quarter
car) to 27 (full vehicle) of them per sample. rclcpp solves this with
``use_intra_process_comms``; this module does the same for the project's nodes:

* :func:`enable` makes an :class:`IntraProcessBus` for an rclpy context, before the nodes
  are built (the composed runners do it; a node process never does).
* Nodes reach it through one facade, :mod:`mr_common.transport`: its publisher of a loop
  topic joins the bus (:meth:`IntraProcessBus.route`), and its subscription subscribes a
  node both through the middleware (as before: the node stays visible in the ROS graph
  and hears publishers outside the bus) and on the bus (:meth:`IntraProcessBus.subscribe`).
  The routing decision is :meth:`Route.through_middleware`, in one place.
* Per message, a publisher on the bus goes through the middleware only while a
  subscriber outside the bus is matched (another process, ``ros2 topic echo``, a
  ``use_sim_time`` clock subscription, a subscription not made here): then every
  subscriber, those on the bus included, gets it from the middleware, exactly as without
  the bus. Otherwise the bytes go straight to the compatible subscriptions on the bus (QoS
  compatibility as the middleware checks it) and nothing is sent. So no subscriber ever
  gets a message twice, nor misses one it would have had. Until the executor has taken
  the publisher's first ``matched`` event, each publish asks the middleware for the count
  instead (:meth:`Route.unsettled_external`): a subscriber in another process may be
  matched already while that event still waits. A count of zero settles it at once.
* A recorder subscribes as an *observer*: in each drain it is served after the loop's
  subscriptions, so its work (an MCAP write a message) never delays an answer.
* Each subscription on the bus has its own queue of its QoS depth (KEEP_LAST: the oldest
  goes when it is full, counted in :meth:`IntraProcessBus.stats`), as the middleware's
  reader history.
* Delivery is never nested in ``publish``: messages wait in one FIFO order that a
  zero-period timer of the bus drains from the executor, at most :data:`DRAIN_BATCH` a
  time, so timers, services and the middleware's own events keep running between
  batches. A chain of answers (plant -> controller -> inverse -> plant) therefore runs
  in one executor callback instead of one per message.
* A transient-local publisher keeps its last ``depth`` messages, and a transient-local
  subscription that joins the bus later gets them first, as the middleware would give a
  late joiner its history. A subscriber outside the process that matches in the middle of
  a run gets the messages from then on, not the history before it (the bus did not send
  those through the middleware).

With no bus (a node in its own process), the facade's subscription is
``node.create_subscription(..., raw=True)`` and a publisher publishes as before.
"""
from __future__ import annotations

from collections import deque
import threading
from threading import get_ident
from typing import Any, Callable

__all__ = ['IntraProcessBus', 'Route', 'enable', 'bus_for', 'DRAIN_BATCH']

#: Messages delivered per executor callback before the executor runs anything else.
DRAIN_BATCH = 512

_BUSES: dict[int, 'IntraProcessBus'] = {}


class _LocalSubscription:
    """
    A subscription on the bus.

    Its queue keeps the last ``depth`` messages, as the middleware's reader history does
    (KEEP_LAST; KEEP_ALL keeps all).
    """

    __slots__ = ('callback', 'qos', 'queue', 'dropped', 'line')

    def __init__(self, callback: Callable[[bytes], None], qos: Any, line: deque) -> None:
        from rclpy.qos import HistoryPolicy
        self.callback = callback
        self.qos = qos
        self.line = line  #: the bus's order it waits in (the loop's or the observers')
        keep_all = qos.history == HistoryPolicy.KEEP_ALL
        self.queue: deque = deque(maxlen=None if keep_all else max(1, qos.depth))
        self.dropped = 0  #: messages pushed out of a full queue before they were taken


class Route:
    """One publisher on the bus: its compatible local subscriptions and its matched count."""

    __slots__ = ('bus', 'topic', 'qos', 'subscribers', 'matched', 'external', 'history',
                 'sent_local', 'sent_middleware', 'settled', 'count_matched')

    def __init__(self, bus: 'IntraProcessBus', topic: str, qos: Any) -> None:
        from rclpy.qos import DurabilityPolicy
        self.bus = bus
        self.topic = topic
        self.qos = qos
        self.subscribers: list[_LocalSubscription] = []
        self.matched = 0        #: subscriptions the middleware matched to this publisher
        self.external = False   #: True: some of them are not on the bus
        self.history: deque | None = (
            deque(maxlen=max(1, qos.depth))
            if qos.durability == DurabilityPolicy.TRANSIENT_LOCAL else None)
        self.sent_local = 0
        self.sent_middleware = 0
        #: False until the executor has taken the publisher's first ``matched`` event
        self.settled = False
        #: the publisher's ``get_subscription_count`` (set once the publisher exists)
        self.count_matched: Callable[[], int] | None = None

    def through_middleware(self) -> bool:
        """
        Decide where the next message goes: True through the middleware, False on the bus.

        The one routing decision of the bus: through the middleware while a subscriber
        outside the bus is matched (or may be, until the first ``matched`` event is taken),
        on the bus otherwise. Counts what it sends through the middleware.
        """
        if self.external or (not self.settled and self.unsettled_external()):
            self.sent_middleware += 1
            return True
        return False

    def on_matched(self, status: Any) -> None:
        """Take the publisher's ``matched`` event: the count of matched subscriptions."""
        self.settled = True
        self.matched = int(status.current_count)
        self._update()

    def unsettled_external(self) -> bool:
        """
        Before the first ``matched`` event is taken: ask the middleware (about 2 us).

        The middleware matches a subscriber in another process as soon as discovery
        ends, but the event that says so waits for the executor; a message published in
        between would reach that subscriber through the middleware, so it must not stay
        on the bus. Later matches are subscribers joining mid-run (module docstring).

        A count of zero settles the route: no event is on its way then, and a topic nobody
        subscribes to (``body/acceleration`` without a recorder) would otherwise pay the
        query on every message of the run.
        """
        if self.count_matched is not None:
            self.matched = int(self.count_matched())
            if self.matched == 0:
                self.settled = True
            self._update()
        return self.external

    def _update(self) -> None:
        # closed: everything through the middleware (a node's last report after the loop)
        self.external = self.bus.closed or self.matched > len(self.subscribers)

    def deliver(self, data: bytes) -> None:
        """Queue ``data`` for every compatible subscription on the bus (the bus is in use)."""
        if self.history is not None:
            self.history.append(data)
        self.sent_local += 1
        subscribers = self.subscribers
        if subscribers:
            for sub in subscribers:
                sub.queue.append(data)  # full (KEEP_LAST): the oldest goes
                sub.line.append(sub)
            self.bus.wake()


class IntraProcessBus:
    """The intra-process routes of one rclpy context (see the module docstring)."""

    def __init__(self, context: Any) -> None:
        self.context = context
        self.pending: deque = deque()     #: the loop's subscriptions waiting, in order
        self.background: deque = deque()  #: the observers' (a recorder), served after
        self.scheduled = False
        self._wake_lock = threading.Lock()
        self._draining: int | None = None  #: the thread running :meth:`_drain`, if one is
        self.delivered = 0
        self._timer: Any = None
        self._subs: dict[str, list[_LocalSubscription]] = {}
        self._routes: dict[str, list[Route]] = {}
        self.closed = False

    # -- registration ----------------------------------------------------------------------
    def route(self, node: Any, topic: str, qos: Any) -> Route:
        """Register a publisher of ``node`` on resolved ``topic`` with ``qos``."""
        self._attach(node)
        route = Route(self, topic, qos)
        for sub in self._subs.get(topic, ()):
            if _compatible(qos, sub.qos):
                route.subscribers.append(sub)
        route._update()
        self._routes.setdefault(topic, []).append(route)
        return route

    def subscribe(self, node: Any, topic: str, callback: Callable[[bytes], None],
                  qos: Any, observer: bool = False) -> None:
        """
        Register ``callback`` (raw bytes) of ``node`` on resolved ``topic``.

        An ``observer`` (a recorder: off the loop's path) is served after the loop's
        subscriptions in each drain, so its work never delays an answer the loop waits for.
        """
        from rclpy.qos import DurabilityPolicy
        self._attach(node)
        sub = _LocalSubscription(callback, qos, self.background if observer else self.pending)
        self._subs.setdefault(topic, []).append(sub)
        late = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
        for route in self._routes.get(topic, ()):
            if not _compatible(route.qos, qos):
                continue
            route.subscribers.append(sub)
            route._update()
            if late and route.history:
                for data in route.history:
                    sub.queue.append(data)
                    sub.line.append(sub)
        if self.pending or self.background:
            self.wake()

    def _attach(self, node: Any) -> None:
        if self.closed:
            raise RuntimeError('the intra-process bus of this context is closed')
        if self._timer is None:
            from rclpy.clock import Clock, ClockType
            self._timer = node.create_timer(0.0, self._drain,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
            self._timer.cancel()

    # -- delivery --------------------------------------------------------------------------
    def wake(self) -> None:
        """
        Have the executor drain the queue (the next time it runs a callback).

        Thread-safe: a node may publish from a thread of its own (the bridge's bus reader).
        The flag is read and written under the lock, after the message is queued, so a
        drain that found the queue empty and a publisher that queued just then never both
        leave the message waiting.
        """
        if self._draining == get_ident():
            return  # a publish inside the drain, on its thread: the drain's end sees it
        with self._wake_lock:
            if not self.scheduled:
                self.scheduled = True
                self._timer.reset()

    def _drain(self) -> None:
        self._timer.cancel()
        self._draining = get_ident()
        n = 0
        try:
            n = _serve(self.pending, DRAIN_BATCH)
            # The observers: what waited when the loop's turn ended (bounded, so a lockstep
            # chain that never lets the loop's line empty still leaves them their share).
            n += _serve(self.background, len(self.background))
        finally:
            self._draining = None
            self.delivered += n
            with self._wake_lock:
                if (self.pending or self.background) and not self.closed:
                    self._timer.reset()  # the rest after what else is ready
                else:
                    self.scheduled = False

    def stats(self) -> dict[str, Any]:
        """Messages delivered on the bus and sent through the middleware, per topic."""
        out: dict[str, Any] = {'delivered': self.delivered, 'topics': {}}
        for topic, routes in self._routes.items():
            out['topics'][topic] = {'local': sum(r.sent_local for r in routes),
                                    'middleware': sum(r.sent_middleware for r in routes)}
        dropped = {topic: sum(sub.dropped for sub in subs)
                   for topic, subs in self._subs.items()}
        out['dropped'] = {topic: n for topic, n in dropped.items() if n}
        return out

    def close(self) -> None:
        """Stop delivering (before the nodes are destroyed); what is queued is dropped."""
        self.closed = True
        self.pending.clear()
        self.background.clear()
        for subs in self._subs.values():
            for sub in subs:
                sub.queue.clear()
        for routes in self._routes.values():
            for route in routes:
                route.subscribers = []
                route._update()  # closed: a late publish goes through the middleware
        self._subs.clear()
        if self._timer is not None:
            self._timer.cancel()
        _BUSES.pop(id(self.context), None)


def _serve(line: deque, limit: int) -> int:
    """Deliver up to ``limit`` messages of ``line``; return how many were delivered."""
    take = line.popleft
    n = 0
    while line and n < limit:
        sub = take()
        queue = sub.queue
        if queue:
            n += 1
            sub.callback(queue.popleft())
        else:  # one entry too many: a message pushed out of the full queue
            sub.dropped += 1
    return n


def _compatible(pub_qos: Any, sub_qos: Any) -> bool:
    from rclpy.qos import QoSCompatibility, qos_check_compatible
    return qos_check_compatible(pub_qos, sub_qos)[0] != QoSCompatibility.ERROR


def enable(context: Any) -> IntraProcessBus:
    """Make (or return) the bus of ``context``; call before the nodes are built."""
    bus = _BUSES.get(id(context))
    if bus is None:
        bus = _BUSES[id(context)] = IntraProcessBus(context)
    return bus


def bus_for(context: Any) -> IntraProcessBus | None:
    """Return the bus of ``context``, or None (no intra-process delivery there)."""
    return _BUSES.get(id(context)) if _BUSES else None
