# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The plant's start-up wait for a recorder on every topic it records (``wait_for_subscribers``).

A recorder subscribes to its topics one by one; the plant used to wait for its subscription
of ``damper/state`` only, so a short lockstep run could start and end before the others
matched (seen: a 0.5 s recording without any body/acceleration, wheel/dynamic_load or /clock
message).
"""
from __future__ import annotations

import time

from geometry_msgs.msg import AccelStamped, Vector3Stamped, WrenchStamped
from graph_support import InProcessGraph, ros_env  # noqa: F401 - fixture
from mr_common import params as cp
from mr_common import topics as t
from mr_damper_plant.nodes.plant_node import PlantNode
from mr_suspension_control.graph.bridge import bridge_parameters, recorded_topics
from mr_suspension_control.graph.in_process import GraphConfig, node_parameters
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg

AWAITED = [t.BODY_ACCELERATION, t.WHEEL_LOAD, t.CLOCK]


def _spin(executor, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        executor.spin_once(timeout_sec=0.02)


def test_plant_waits_for_a_reader_on_each_awaited_topic(ros_env):  # noqa: F811
    with InProcessGraph() as graph:
        ctx = graph.context
        plant = PlantNode(context=ctx, parameter_overrides=[
            Parameter('mode', value='lockstep'), Parameter('duration_s', value=0.01),
            Parameter('min_subscribers', value=1), Parameter('settle_s', value=0.0),
            Parameter('lockstep_timeout_ms', value=20.0),
            Parameter('wait_for_subscribers', value=AWAITED)])
        spy = Node('spy', context=ctx)
        got: dict[str, list[int]] = {name: [] for name in (t.DAMPER_STATE, *AWAITED)}

        def keep(name):
            def on(msg):
                stamp = msg.clock if name == t.CLOCK else msg.header.stamp
                got[name].append(stamp.sec * 1_000_000_000 + stamp.nanosec)
            return on

        qos = t.record_qos(True)
        spy.create_subscription(Vector3Stamped, t.DAMPER_STATE, keep(t.DAMPER_STATE), qos)
        # A command publisher, so min_subscribers' other half (a publisher) is there too.
        spy.create_publisher(Vector3Stamped, t.CURRENT_COMMAND, t.control_qos())
        executor = graph.spin(plant, spy)
        _spin(executor, 1.0)
        # damper/state has its subscriber and the command its publisher: without the
        # awaited readers the plant has not started.
        assert got[t.DAMPER_STATE] == []
        types = {t.BODY_ACCELERATION: AccelStamped, t.WHEEL_LOAD: WrenchStamped,
                 t.CLOCK: ClockMsg}
        for name in AWAITED[:-1]:
            spy.create_subscription(types[name], name, keep(name), qos)
        _spin(executor, 0.6)
        assert got[t.DAMPER_STATE] == []  # /clock still has no reader
        spy.create_subscription(ClockMsg, t.CLOCK, keep(t.CLOCK), qos)
        deadline = time.monotonic() + 10.0
        while not all(got.values()) and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        # Started now, and every awaited reader has the run from its first sample.
        assert got[t.DAMPER_STATE][0] == 0
        for name in AWAITED:
            assert got[name] and got[name][0] == 0, name


def test_plant_refuses_a_topic_it_does_not_publish(ros_env):  # noqa: F811
    with InProcessGraph() as graph:
        ctx = graph.context
        with pytest.raises(cp.NodeParameterError, match="'wait_for_subscribers'.*force_request"):
            PlantNode(context=ctx, parameter_overrides=[
                Parameter('wait_for_subscribers', value=[t.FORCE_REQUEST])])
        # a namespaced plant is one corner: /clock is not its own
        with pytest.raises(cp.NodeParameterError, match='/clock'):
            PlantNode(context=ctx, namespace='front_left', parameter_overrides=[
                Parameter('mode', value='lockstep'),
                Parameter('wait_for_subscribers', value=[t.CLOCK])])


@pytest.mark.parametrize('mode', ['lockstep', 'realtime'])
def test_graphs_wait_for_what_their_recorder_records(mode, tmp_path):
    cfg = GraphConfig(law='fuzzy', mode=mode, record=str(tmp_path / 'x.mcap'))
    clock = [t.CLOCK] if mode == 'lockstep' else []
    params = node_parameters(cfg)
    assert params['plant_node']['wait_for_subscribers'] == [*t.PLANT_TOPICS, *clock]
    bridge = bridge_parameters(cfg, tmp_path / 'ecu')
    sensors = [topic.name for topic in t.SENSOR_TOPICS]
    assert bridge['wait_for_subscribers'] == [*t.PLANT_TOPICS, *clock, *sensors]
    assert set(bridge['wait_for_subscribers']) <= set(recorded_topics())
    # No recorder: nothing to wait for beyond damper/state.
    bare = GraphConfig(law='fuzzy', mode=mode)
    assert 'wait_for_subscribers' not in node_parameters(bare)['plant_node']
    assert 'wait_for_subscribers' not in bridge_parameters(bare, tmp_path / 'ecu')
