# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The topic contract module: names, wire format, joins by stamp, parameter handling."""
import math

from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from mr_common import params as cp
from mr_common import stamp_join
from mr_common import topics as t
from mr_common import wire
import pytest
from rclpy.serialization import deserialize_message, serialize_message


def test_topics_are_relative_except_clock_and_typed():
    names = [topic.name for topic in t.TOPICS]
    assert names == ['body/velocity', 'damper/state', 'damper/force_request',
                     'damper/current_command', 'body/acceleration', 'wheel/dynamic_load',
                     '/clock', 'diagnostics']
    assert t.TOPIC_BY_NAME['damper/state'].type_name == 'geometry_msgs/msg/Vector3Stamped'
    assert t.TOPIC_BY_NAME['/clock'].type_name == 'rosgraph_msgs/msg/Clock'
    assert t.TOPIC_BY_NAME['diagnostics'].type_name == 'diagnostic_msgs/msg/DiagnosticArray'
    assert t.publisher_qos().depth == t.PUBLISH_DEPTH


def test_wire_format_matches_rclpy():
    assert wire.raw_codec_ok()
    stamp = 17 * wire.NS_PER_S + 123
    msg = deserialize_message(wire.encode_vector3_stamped(stamp, 0.01, -0.2, 150.0),
                              Vector3Stamped)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (17, 123)
    assert (msg.vector.x, msg.vector.y, msg.vector.z) == (0.01, -0.2, 150.0)
    nan = deserialize_message(wire.encode_vector3_stamped(stamp, 0.5, math.nan, 0.0),
                              Vector3Stamped)
    assert math.isnan(nan.vector.y)
    assert deserialize_message(wire.encode_wrench_force_z(stamp, -3.5),
                               WrenchStamped).wrench.force.z == -3.5
    # Decoders read what rclpy writes, whatever the frame_id.
    # 'abc' has the size of an empty frame_id's message: the fast path must not take it
    for frame in ('', 'a', 'abc', 'abcd', 'front_left_damper'):
        m = TwistStamped()
        m.header.frame_id = frame
        m.header.stamp.sec, m.header.stamp.nanosec = 3, 4
        m.twist.linear.z = -1.25
        m.twist.angular.z = 9.0
        assert wire.decode_twist_linear_z(serialize_message(m)) == (3 * wire.NS_PER_S + 4, -1.25)
        v = Vector3Stamped()
        v.header.frame_id = frame
        v.vector.x, v.vector.y, v.vector.z = 1.0, math.inf, -2.0
        stamp_ns, x, y, z = wire.decode_vector3_stamped(serialize_message(v))
        assert (stamp_ns, x, y, z) == (0, 1.0, math.inf, -2.0)
        w = WrenchStamped()
        w.header.frame_id = frame
        w.wrench.force.z = 42.0
        assert wire.decode_wrench_force_z(serialize_message(w)) == (0, 42.0)


def test_six_field_twist_and_accel_match_rclpy():
    from geometry_msgs.msg import AccelStamped
    stamp = 5 * wire.NS_PER_S + 6
    values = (0.5, -1.0, 2.25, -3.5, 4.0, 1e-9)
    tw = deserialize_message(wire.encode_twist(stamp, *values), TwistStamped)
    ac = deserialize_message(wire.encode_accel(stamp, *values), AccelStamped)
    for part in (tw.twist, ac.accel):
        assert (part.linear.x, part.linear.y, part.linear.z, part.angular.x, part.angular.y,
                part.angular.z) == values
    assert (tw.header.stamp.sec, tw.header.stamp.nanosec) == (5, 6)
    m = AccelStamped()
    m.header.frame_id = 'body'
    m.accel.angular.y = -7.0
    assert wire.decode_accel(serialize_message(m)) == (0, (0.0, 0.0, 0.0, 0.0, -7.0, 0.0))
    assert wire.decode_twist(wire.encode_twist(stamp, *values)) == (stamp, values)


def test_full_vehicle_topics_are_corner_contract_topics_modal_and_one_clock():
    corners = ('front_left', 'rear_right')
    names = t.full_vehicle_topics(corners)
    assert '/clock' in names and 'front_left//clock' not in names
    assert names['rear_right/damper/state'] is t.TOPIC_BY_NAME['damper/state']
    # Every node reports on the one absolute /diagnostics, not <corner>/diagnostics.
    assert 'front_left/diagnostics' not in names and 'diagnostics' in names
    assert names['body/modal_acceleration'].type_name == 'geometry_msgs/msg/AccelStamped'
    assert len(names) == 2 * (len(t.TOPICS) - 2) + 2 + 2
    assert t.full_vehicle_topic('rear_left/body/velocity', corners) is None
    assert t.full_vehicle_topic('front_left/sensors/stroke', corners) is None


def test_within_rejects_nan_inf_and_absurd_values():
    assert t.within(0.5, 1.0) and t.within(-1.0, 1.0)
    assert not t.within(math.nan, 1.0)
    assert not t.within(math.inf, 1e300) and not t.within(-math.inf, 1e300)
    assert not t.within(1.5, 1.0)


def test_stamp_join_pairs_repeats_and_restarts():
    join = stamp_join.StampJoin(('a', 'b'), reset_gap_ns=1000)
    assert join.offer('a', 10, 1) is None
    done = join.offer('b', 10, 2)
    assert done.values == {'a': 1, 'b': 2} and not done.repeat and not done.restarted
    # Halves of later samples pair up whatever order they come in.
    assert join.offer('b', 20, 4) is None
    assert join.offer('a', 20, 3).values == {'a': 3, 'b': 4}
    # The same sample again on every slot: a repeat (answer from the cache).
    assert join.offer('a', 20, 3) is None
    assert join.offer('b', 20, 4).repeat
    # An older stamp: the source restarted.
    assert join.offer('a', 0, 5) is None
    restarted = join.offer('b', 0, 6)
    assert restarted.restarted and restarted.values == {'a': 5, 'b': 6}
    assert join.restarts == 1
    # A gap beyond reset_gap_ns (realtime): a restart too.
    join.offer('a', 5000, 7)
    assert join.offer('b', 5000, 8).restarted and join.restarts == 2
    # Stale halves older than a completed sample are dropped.
    join.offer('a', 5500, 0)
    join.offer('a', 5600, 1)
    assert join.offer('b', 5600, 2).values == {'a': 1, 'b': 2}
    assert join.pending == {}


def test_declare_parameters_one_line_errors_and_int_to_double():
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    params = (cp.Param('rate', 100.0, 'rate', range=(1.0, 1000.0)),
              cp.Param('mode', 'a', 'mode', choices=('a', 'b')),
              cp.Param('n', 3, 'count', range=(0, 10)))
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        def make(**over):
            node = Node('p', context=ctx, parameter_overrides=[
                Parameter(k, value=v) for k, v in over.items()])
            try:
                return cp.declare_parameters(node, params), node.describe_parameter('rate')
            finally:
                node.destroy_node()

        values, desc = make(rate=500)  # an integer for a double parameter is taken
        assert values == {'rate': 500.0, 'mode': 'a', 'n': 3}
        assert desc.floating_point_range[0].to_value == 1000.0
        for over, words in (({'rate': 5000.0}, ["'rate'", '[1.0, 1000.0]']),
                            ({'mode': 'z'}, ["'mode'", '[a, b]']),
                            ({'n': 11}, ["'n'", '[0, 10]']),
                            ({'rate': 'fast'}, ["'rate'", 'a double']),
                            ({'rate': math.nan}, ["'rate'"])):
            with pytest.raises(cp.NodeParameterError) as err:
                make(**over)
            text = str(err.value)
            assert '\n' not in text and all(w in text for w in words), text
    finally:
        rclpy.try_shutdown(context=ctx)


def test_one_core_id_is_a_cpu_affinity_on_the_command_line_and_on_the_node():
    # YAML reads `-p cpu_affinity:=1` as the integer 1: once refused at process start and
    # by the node's string parameter alike, so `run_graph --cpu-affinity 0` failed.
    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.parameter import Parameter
    from mr_common import realtime
    assert realtime.from_ros_args(['--ros-args', '-p', 'cpu_affinity:=1'], 'n').cpu_affinity \
        == (1,)
    assert realtime.from_ros_args(['--ros-args', '-p', 'cpu_affinity:=0,1'],
                                  'n').cpu_affinity == (0, 1)
    for bad in ('true', 'x,y'):
        with pytest.raises(ValueError, match='cpu_affinity'):
            realtime.from_ros_args(['--ros-args', '-p', f'cpu_affinity:={bad}'], 'n')
    params = (cp.Param('cpu_affinity', '', 'cores'), cp.Param('mode', 'a', 'mode',
                                                              choices=('a', 'b')))
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        def make(**over):
            node = Node('q', context=ctx, parameter_overrides=[
                Parameter(k, value=v) for k, v in over.items()])
            try:
                return cp.declare_parameters(node, params)
            finally:
                node.destroy_node()
        assert make(cpu_affinity=1)['cpu_affinity'] == '1'
        with pytest.raises(cp.NodeParameterError, match=r"'mode' = '3'.*\[a, b\]"):
            make(mode=3)  # taken as text, then refused by the choices, in one line
        with pytest.raises(cp.NodeParameterError, match="'cpu_affinity'"):
            make(cpu_affinity=1.5)
    finally:
        rclpy.try_shutdown(context=ctx)
