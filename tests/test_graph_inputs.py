# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Bad values on every input topic: dropped, counted, never passed on; the loop keeps running.

A saboteur node, in the same process as the graph (realtime, 1 kHz), sends
NaN, inf and absurd values on body/velocity, damper/state,
damper/force_request and damper/current_command while the plant runs.
"""
import math

from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from graph_support import InProcessGraph, ros_env, weights  # noqa: F401 - fixtures
from mr_common import topics as t
from mr_damper_plant.nodes.plant_node import PlantNode
from mr_inverse_model.inverse_node import InverseNode
from mr_suspension_control.nodes.controller_node import ControllerNode
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter

NAN, INF = math.nan, math.inf
BAD_VELOCITY = [NAN, INF, -INF, 1e9]
BAD_STATE = [(NAN, 0.0, 0.0), (0.0, NAN, 0.0), (0.0, 0.0, NAN), (INF, 0.0, 0.0),
             (0.0, -INF, 0.0), (5.0, 0.0, 0.0), (0.0, 0.0, 1e12)]
BAD_REQUEST = [NAN, INF, -INF, 1e12]
BAD_CURRENT = [NAN, INF, -INF, -1.0, 5.0]


class Saboteur(Node):
    """Publishes one bad message per topic every 20 ms, stamped now, then stops."""

    def __init__(self, context):
        super().__init__('saboteur', context=context)
        qos = t.publisher_qos()
        self.pub_v = self.create_publisher(TwistStamped, t.BODY_VELOCITY, qos)
        self.pub_s = self.create_publisher(Vector3Stamped, t.DAMPER_STATE, qos)
        self.pub_f = self.create_publisher(WrenchStamped, t.FORCE_REQUEST, qos)
        self.pub_i = self.create_publisher(Vector3Stamped, t.CURRENT_COMMAND, qos)
        self.sent = {'v': 0, 's': 0, 'f': 0, 'i': 0}
        self.round = 0
        self.timer = self.create_timer(0.02, self.tick,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    def tick(self):
        r = self.round
        if r >= 12:
            self.timer.cancel()
            return
        self.round += 1
        stamp = self.get_clock().now().to_msg()
        m = TwistStamped()
        m.header.stamp = stamp
        m.twist.linear.z = BAD_VELOCITY[r % len(BAD_VELOCITY)]
        self.pub_v.publish(m)
        self.sent['v'] += 1
        m = Vector3Stamped()
        m.header.stamp = stamp
        m.vector.x, m.vector.y, m.vector.z = BAD_STATE[r % len(BAD_STATE)]
        self.pub_s.publish(m)
        self.sent['s'] += 1
        m = WrenchStamped()
        m.header.stamp = stamp
        m.wrench.force.z = BAD_REQUEST[r % len(BAD_REQUEST)]
        self.pub_f.publish(m)
        self.sent['f'] += 1
        m = Vector3Stamped()
        m.header.stamp = stamp
        m.vector.x = BAD_CURRENT[r % len(BAD_CURRENT)]
        self.pub_i.publish(m)
        self.sent['i'] += 1


class Spy(Node):
    """
    Keeps every force request and current command on the wire.

    The saboteur's are all bad, so the good ones are the graph's own.
    """

    def __init__(self, context):
        super().__init__('spy', context=context)
        self.requests = []
        self.currents = []
        self.create_subscription(WrenchStamped, t.FORCE_REQUEST,
                                 lambda m: self.requests.append(m.wrench.force.z),
                                 t.record_qos())
        self.create_subscription(Vector3Stamped, t.CURRENT_COMMAND,
                                 lambda m: self.currents.append(m.vector.x), t.record_qos())


def test_bad_values_are_dropped_and_counted(ros_env, weights):  # noqa: F811
    with InProcessGraph() as graph:
        ctx = graph.context
        controller = ControllerNode(context=ctx, parameter_overrides=[
            Parameter('law', value='fuzzy')])
        inverse = InverseNode(context=ctx, parameter_overrides=[
            Parameter('weights', value=weights)])
        saboteur = Saboteur(ctx)
        spy = Spy(ctx)
        plant = PlantNode(context=ctx, parameter_overrides=[
            Parameter('mode', value='realtime'), Parameter('duration_s', value=1.0),
            Parameter('min_subscribers', value=2), Parameter('settle_s', value=0.0),
            Parameter('command_timeout_ms', value=50.0)])
        executor = graph.spin(controller, inverse, saboteur, spy, plant)
        while not plant.done.done():
            executor.spin_until_future_complete(plant.done, timeout_sec=0.2)
        # Let the last messages in flight arrive.
        for _ in range(3):
            executor.spin_until_future_complete(rclpy.task.Future(), timeout_sec=0.1)

        sent = saboteur.sent
        assert sent['v'] == 12
        # Every bad message was counted by every node that takes its topic ...
        assert plant.stats.dropped == sent['i']
        assert controller.dropped == sent['v'] + sent['s']
        assert inverse.dropped == sent['s'] + sent['f']
        # ... the loop kept running to the end ...
        assert plant.stats.steps == 1000
        assert controller.answered == 1001
        assert inverse.answered == 1001
        # ... and nothing bad was passed on by the graph's own nodes.
        good_currents = [x for x in spy.currents if 0.0 <= x <= 1.0]
        assert len(good_currents) == inverse.answered
        assert len(spy.currents) == inverse.answered + sent['i']
        good_requests = [f for f in spy.requests if math.isfinite(f) and abs(f) < 1e5]
        assert len(good_requests) == controller.answered
        assert len(spy.requests) == controller.answered + sent['f']
        # The counters are in the diagnostics too.
        assert plant.report()['dropped'] == sent['i']
        assert controller.report()['dropped'] == controller.dropped
        assert inverse.report()['dropped'] == inverse.dropped


def _garbage(seed):
    """Bytes that are no message: random, empty, a huge string length, a truncated header."""
    import random
    import struct
    rng = random.Random(seed)
    cases = [b'', b'\x00\x01\x00\x00', b'\x00\x01\x00\x00' + struct.pack('<iII', 1, 2, 0xFFFFFFFF),
             b'\x00\x01\x00\x00\x01\x00\x00\x00\x02\x00']
    cases += [bytes(rng.getrandbits(8) for _ in range(rng.randrange(1, 120))) for _ in range(8)]
    return cases


class RawSaboteur(Node):
    """Publishes malformed bytes on every input topic of every node, 12 rounds, then stops."""

    TOPICS = ((TwistStamped, t.BODY_VELOCITY), (Vector3Stamped, t.DAMPER_STATE),
              (WrenchStamped, t.FORCE_REQUEST), (Vector3Stamped, t.CURRENT_COMMAND))

    def __init__(self, context):
        super().__init__('raw_saboteur', context=context)
        self.pubs = [self.create_publisher(cls, name, t.publisher_qos())
                     for cls, name in self.TOPICS]
        self.payloads = _garbage(3)
        self.sent = 0
        self.round = 0
        self.timer = self.create_timer(0.02, self.tick,
                                       clock=Clock(clock_type=ClockType.STEADY_TIME))

    def tick(self):
        if self.round >= len(self.payloads):
            self.timer.cancel()
            return
        data = self.payloads[self.round]
        self.round += 1
        for pub in self.pubs:
            pub.publish(data)  # raw bytes, straight onto the wire
        self.sent += 1


def test_malformed_bytes_never_kill_a_node_and_are_counted(ros_env, weights):  # noqa: F811
    with InProcessGraph() as graph:
        ctx = graph.context
        controller = ControllerNode(context=ctx, parameter_overrides=[
            Parameter('law', value='fuzzy')])
        inverse = InverseNode(context=ctx, parameter_overrides=[
            Parameter('weights', value=weights)])
        saboteur = RawSaboteur(ctx)
        plant = PlantNode(context=ctx, parameter_overrides=[
            Parameter('mode', value='realtime'), Parameter('duration_s', value=1.0),
            Parameter('min_subscribers', value=2), Parameter('settle_s', value=0.0),
            Parameter('command_timeout_ms', value=50.0)])
        executor = graph.spin(controller, inverse, saboteur, plant)
        while not plant.done.done():
            executor.spin_until_future_complete(plant.done, timeout_sec=0.2)
        for _ in range(3):
            executor.spin_until_future_complete(rclpy.task.Future(), timeout_sec=0.1)
        n = saboteur.sent
        assert n == len(saboteur.payloads)
        # Nobody died: the loop ran to its end and every node kept answering.
        assert plant.stats.steps == 1000
        assert controller.answered == 1001 and inverse.answered == 1001
        # Each unreadable message was dropped and counted by each node that takes its topic
        # (a payload that happens to parse as a message is refused by the value checks).
        assert plant.malformed + plant.stats.dropped + plant.stats.late >= n - 1
        assert plant.malformed >= n - 3
        assert controller.malformed >= 2 * (n - 3)
        assert inverse.malformed >= 2 * (n - 3)
        assert plant.report()['malformed'] == plant.malformed
        assert controller.report()['malformed'] == controller.malformed


class Hijacker(Node):
    """A second publisher on damper/current_command answering every state with 1.0 A."""

    def __init__(self, context):
        super().__init__('hijacker', context=context)
        self.pub = self.create_publisher(Vector3Stamped, t.CURRENT_COMMAND, t.publisher_qos())
        self.sent = 0
        self.create_subscription(Vector3Stamped, t.DAMPER_STATE, self.answer, t.control_qos())

    def answer(self, state):
        m = Vector3Stamped()
        m.header.stamp = state.header.stamp
        m.vector.x = 1.0
        self.pub.publish(m)
        self.sent += 1


def test_a_second_command_publisher_never_drives_the_damper(ros_env):  # noqa: F811
    """While a hijacker publishes, every step takes the fail-safe current; then normal again."""
    from rclpy.executors import SingleThreadedExecutor
    with InProcessGraph() as graph:
        ctx = graph.context
        other = Context()  # the hijacker is another participant, as another process would be
        rclpy.init(context=other)
        hijacker = None
        try:
            controller = ControllerNode(context=ctx, parameter_overrides=[
                Parameter('law', value='skyhook')])
            hijacker = Hijacker(other)
            side = SingleThreadedExecutor(context=other)
            side.add_node(hijacker)
            import threading
            stop = threading.Event()

            def spin_side():
                while not stop.is_set() and other.ok():
                    side.spin_once(timeout_sec=0.01)
            thread = threading.Thread(target=spin_side, daemon=True)
            thread.start()
            plant = PlantNode(context=ctx, parameter_overrides=[
                Parameter('mode', value='realtime'), Parameter('duration_s', value=3.0),
                Parameter('min_subscribers', value=1), Parameter('settle_s', value=0.5),
                Parameter('command_timeout_ms', value=50.0)])
            executor = graph.spin(controller, plant)
            at_leave, cleared = {}, {}
            while not plant.done.done():
                executor.spin_until_future_complete(plant.done, timeout_sec=0.002)
                if hijacker is not None and plant.stats.steps >= 500:
                    at_leave = {'steps': plant.stats.steps, 'fallback': plant.stats.fallback,
                                'level': plant.health.worst, 'extra': dict(plant.guard.extra),
                                'sent': hijacker.sent}
                    stop.set()
                    thread.join(5)
                    hijacker.destroy_node()
                    side.shutdown()
                    rclpy.try_shutdown(context=other)
                    hijacker = None
                elif at_leave and not cleared and not plant.guard.hijacked:
                    cleared = {'steps': plant.stats.steps, 'fallback': plant.stats.fallback}
            s = plant.stats
            # While it was there: detected, named, ERROR, and not one step took its 1.0 A.
            assert at_leave['sent'] > 100
            assert at_leave['extra'] and any('hijacker' in n
                                             for n in next(iter(at_leave['extra'].values())))
            assert at_leave['level'] == 2  # ERROR
            assert at_leave['fallback'] == at_leave['steps']
            assert plant.guard.refused > 0 and plant.guard.detections == 1
            # Once the graph no longer shows it: the legitimate answers drive the damper again.
            assert cleared, 'the extra publisher never left the graph'
            assert s.steps == plant.n_steps and cleared['steps'] < plant.n_steps - 100, (
                s.steps, plant.n_steps)
            assert s.fallback - cleared['fallback'] <= 5
            assert not plant.guard.hijacked
            assert plant.report()['hijack_detections'] == 1
        finally:
            if hijacker is not None:
                stop.set()
                hijacker.destroy_node()
            rclpy.try_shutdown(context=other)
