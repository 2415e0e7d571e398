# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The intra-process bus: same deliveries as the middleware, never twice, never nested."""
import contextlib
import os
import time

from mr_common import intra_process, transport, wire
from mr_common.topics import control_qos, publisher_qos
from mr_common.transport import CountingPublisher
import pytest

rclpy = pytest.importorskip('rclpy')


@contextlib.contextmanager
def _context(bus: bool = True):
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    the_bus = intra_process.enable(ctx) if bus else None
    executor = EventsExecutor(context=ctx)
    nodes = []

    def node(name):
        from rclpy.node import Node
        made = Node(name, context=ctx)
        nodes.append(made)
        executor.add_node(made)
        return made
    try:
        yield the_bus, executor, node
    finally:
        if the_bus is not None:
            the_bus.close()
        for made in nodes:
            made.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=ctx)


def _spin(executors, until, timeout_s=5.0):
    deadline = time.monotonic() + timeout_s
    while not until() and time.monotonic() < deadline:
        for executor in executors:
            executor.spin_once(timeout_sec=0.01)
    return until()


def _msg(k):
    return wire.encode_vector3_stamped(k * 1000, float(k), 0.0, 0.0)


def _stamps(got):
    return [wire.decode_vector3_stamped(data)[0] // 1000 for data in got]


def _vector3():
    from geometry_msgs.msg import Vector3Stamped
    return Vector3Stamped


def test_without_outside_listeners_messages_go_on_the_bus_in_order():
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    deep = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    with _context() as (bus, executor, node):
        pub = CountingPublisher(node('a'), _vector3(), 'x')
        got = []
        transport.create_subscription(node('b'), _vector3(), 'x', got.append, deep)
        assert pub.route is not None
        _spin([executor], lambda: pub.route.matched >= 1)  # the middleware matched b
        send = pub.raw_sender()
        for k in range(50):
            send(_msg(k))
        pub.publish(_msg(50))
        assert got == []  # never delivered inside publish
        assert _spin([executor], lambda: len(got) >= 51)
        assert _stamps(got) == list(range(51))
        assert pub.count == 51
        stats = bus.stats()['topics']['/x']
        assert stats == {'local': 51, 'middleware': 0}


def test_an_outside_subscriber_gets_everything_and_nobody_gets_a_message_twice():
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    with _context() as (bus, executor, node), _context(bus=False) as (_, outside_exec, onode):
        pub = CountingPublisher(node('a'), _vector3(), 'x')
        inside, outside = [], []
        deep = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        transport.create_subscription(node('b'), _vector3(), 'x', inside.append, deep)
        onode('outside').create_subscription(_vector3(), 'x', outside.append, deep, raw=True)
        assert _spin([executor, outside_exec], lambda: pub.route.matched >= 2)
        assert pub.route.external
        send = pub.raw_sender()
        for k in range(20):
            send(_msg(k))
        ok = _spin([executor, outside_exec], lambda: len(inside) >= 20 and len(outside) >= 20)
        assert ok, (len(inside), len(outside), pub.route.matched)
        _spin([executor, outside_exec], lambda: False, timeout_s=0.2)  # any duplicate lands
        assert _stamps(inside) == list(range(20))
        assert _stamps(outside) == list(range(20))
        assert bus.stats()['topics']['/x'] == {'local': 0, 'middleware': 20}


def test_an_outside_subscriber_matched_before_the_event_is_taken_misses_nothing():
    # A container's first report goes out before its executor has taken the publisher's
    # matched event: the middleware already matched the recorder in another process.
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    deep = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
    with _context() as (bus, executor, node), _context(bus=False) as (_, outside_exec, onode):
        pub = CountingPublisher(node('a'), _vector3(), 'x')
        inside, outside = [], []
        transport.create_subscription(node('b'), _vector3(), 'x', inside.append, deep)
        onode('outside').create_subscription(_vector3(), 'x', outside.append, deep, raw=True)
        # only the outside executor spins: the inside one has taken no event yet
        assert _spin([outside_exec], lambda: pub.publisher.get_subscription_count() >= 2)
        assert not pub.route.settled
        send = pub.raw_sender()
        for k in range(5):
            send(_msg(k))
        pub.publish(_msg(5))
        assert _spin([executor, outside_exec], lambda: len(inside) >= 6 and len(outside) >= 6)
        _spin([executor, outside_exec], lambda: False, timeout_s=0.2)  # any duplicate lands
        assert pub.route.settled
        assert _stamps(outside) == list(range(6))
        assert _stamps(inside) == list(range(6))
        assert bus.stats()['topics']['/x'] == {'local': 0, 'middleware': 6}


def test_a_topic_nobody_subscribes_to_asks_the_middleware_once_then_settles():
    # No subscriber, so no matched event will ever come: the route must not query the
    # middleware on every message of the run (3 queries a step in lockstep, before).
    with _context() as (bus, executor, node):
        pub = CountingPublisher(node('a'), _vector3(), 'nobody')
        asked = []
        count = pub.route.count_matched
        pub.route.count_matched = lambda: asked.append(1) or count()
        send = pub.raw_sender()
        for k in range(10):
            send(_msg(k))
        assert pub.route.settled and len(asked) == 1
        assert bus.stats()['topics']['/nobody'] == {'local': 10, 'middleware': 0}
        # one who subscribes later is matched by the middleware's event, as mid-run
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        got = []
        volatile = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        transport.create_subscription(node('b'), _vector3(), 'nobody', got.append,
                                      volatile)
        assert _spin([executor], lambda: pub.route.matched >= 1)
        send(_msg(10))
        assert _spin([executor], lambda: len(got) >= 1)
        assert _stamps(got) == [10] and len(asked) == 1


def test_a_full_queue_drops_its_oldest_as_a_keep_last_reader_does():
    with _context() as (bus, executor, node):
        pub = CountingPublisher(node('a'), _vector3(), 'x')
        got = []
        transport.create_subscription(node('b'), _vector3(), 'x', got.append,
                                      control_qos())  # KEEP_LAST 10
        for k in range(25):
            pub.publish(_msg(k))  # faster than the subscriber takes them
        assert _spin([executor], lambda: len(got) >= 10)
        _spin([executor], lambda: False, timeout_s=0.1)
        assert _stamps(got) == list(range(15, 25))
        assert bus.stats()['dropped'] == {'/x': 15}


def test_a_pair_the_middleware_would_not_match_is_not_delivered():
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    best_effort = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)
    with _context() as (bus, executor, node):
        pub = CountingPublisher(node('a'), _vector3(), 'x', qos=best_effort)
        reliable, any_ = [], []
        transport.create_subscription(node('b'), _vector3(), 'x', reliable.append,
                                      control_qos())  # reliable: incompatible
        transport.create_subscription(node('c'), _vector3(), 'x', any_.append, best_effort)
        pub.publish(_msg(1))
        assert _spin([executor], lambda: len(any_) == 1)
        _spin([executor], lambda: False, timeout_s=0.1)
        assert reliable == [] and _stamps(any_) == [1]


def test_a_late_transient_local_subscriber_gets_the_history_a_volatile_one_does_not():
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
    late_qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.TRANSIENT_LOCAL)
    with _context() as (bus, executor, node):
        pub = CountingPublisher(node('a'), _vector3(), 'x', qos=publisher_qos())
        for k in range(5):
            pub.publish(_msg(k))
        late, volatile = [], []
        transport.create_subscription(node('late'), _vector3(), 'x', late.append, late_qos)
        transport.create_subscription(node('vol'), _vector3(), 'x', volatile.append,
                                      control_qos())
        pub.publish(_msg(5))
        assert _spin([executor], lambda: len(late) >= 6 and len(volatile) >= 1)
        assert _stamps(late) == [0, 1, 2, 3, 4, 5]
        assert _stamps(volatile) == [5]


def test_an_endless_chain_runs_in_batches_and_lets_the_executor_run_timers():
    with _context() as (bus, executor, node):
        a, b = node('a'), node('b')
        ping = CountingPublisher(a, _vector3(), 'ping')
        pong = CountingPublisher(b, _vector3(), 'pong')
        send_ping, send_pong = ping.raw_sender(), pong.raw_sender()
        depth = []
        in_publish = [False]

        def on_ping(data):
            depth.append(in_publish[0])
            in_publish[0] = True
            send_pong(data)
            in_publish[0] = False

        def on_pong(data):
            depth.append(in_publish[0])
            send_ping(data)  # a lockstep loop: every answer asks again

        transport.create_subscription(b, _vector3(), 'ping', on_ping, control_qos())
        transport.create_subscription(a, _vector3(), 'pong', on_pong, control_qos())
        ticks = []
        a.create_timer(0.005, lambda: ticks.append(1))
        send_ping(_msg(0))
        _spin([executor], lambda: len(ticks) >= 5, timeout_s=5.0)
        assert len(ticks) >= 5  # the chain did not starve the timer
        assert len(depth) > 4 * intra_process.DRAIN_BATCH
        assert not any(depth)  # no callback ran inside a publish


def test_after_close_nothing_is_delivered_and_publishing_still_works():
    with _context() as (bus, executor, node):
        pub = CountingPublisher(node('a'), _vector3(), 'x')
        got = []
        transport.create_subscription(node('b'), _vector3(), 'x', got.append,
                                      control_qos())
        pub.publish(_msg(0))
        bus.close()
        pub.route.on_matched(type('Status', (), {'current_count': 0})())
        assert pub.route.external  # a matched event after close does not bring the bus back
        pub.publish(_msg(1))  # through the middleware now
        assert intra_process.bus_for(bus.context) is None
        _spin([executor], lambda: len(got) >= 1, timeout_s=1.0)
        assert 0 not in _stamps(got)  # what was queued at close is dropped, not run late


def test_an_observer_waits_behind_the_loop_and_still_keeps_pace_with_an_endless_chain():
    from mr_common.topics import record_qos
    with _context() as (bus, executor, node):
        a, b, rec = node('a'), node('b'), node('recorder')
        ping = CountingPublisher(a, _vector3(), 'ping')
        pong = CountingPublisher(b, _vector3(), 'pong')
        send_ping, send_pong = ping.raw_sender(), pong.raw_sender()
        events = []
        running = [True]

        def on_ping(data):
            events.append(('loop', data))
            send_pong(data)

        def on_pong(data):
            events.append(('answer', data))
            k = wire.decode_vector3_stamped(data)[0] // 1000
            if running[0]:
                send_ping(_msg(k + 1))

        transport.create_subscription(b, _vector3(), 'ping', on_ping, control_qos())
        transport.create_subscription(a, _vector3(), 'pong', on_pong, control_qos())
        transport.create_subscription(rec, _vector3(), 'ping',
                                      lambda d: events.append(('observer', d)),
                                      record_qos(), observer=True)
        running[0] = False  # one sample first, as a realtime tick sends it
        send_ping(_msg(0))
        _spin([executor], lambda: len(events) >= 3, timeout_s=5)
        # the loop's whole answer ran before the observer saw the sample
        assert [kind for kind, _ in events] == ['loop', 'answer', 'observer']
        running[0] = True
        events.clear()
        send_ping(_msg(1))
        _spin([executor], lambda: ping.count > 20 * intra_process.DRAIN_BATCH, timeout_s=10)
        running[0] = False
        _spin([executor], lambda: not bus.pending and not bus.background, timeout_s=5)
        seen = [_stamps([d])[0] for kind, d in events if kind == 'observer']
        # every one, in order: none pushed out of its queue by the chain that never paused
        assert seen == list(range(1, ping.count))
        assert bus.stats()['dropped'] == {}
