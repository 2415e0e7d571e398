# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""What a foreign node may change on a running node over the parameter services."""
import os
import time

from mr_common import params as cp


def test_use_sim_time_is_fixed_once_the_node_is_built():
    import rclpy
    from rcl_interfaces.msg import Parameter as ParameterMsg, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(os.environ['ROS_DOMAIN_ID']))
    executor = SingleThreadedExecutor(context=ctx)
    nodes = []
    try:
        # A value given at start applies (a lockstep node started with use_sim_time:=true).
        started_sim = Node('started_sim', context=ctx,
                           parameter_overrides=[Parameter('use_sim_time', value=True)])
        nodes.append(started_sim)
        cp.declare_parameters(started_sim, (cp.Param('gain', 1.0, 'a gain', read_only=False),))
        assert started_sim.get_parameter('use_sim_time').value is True

        loop = Node('loop_node', context=ctx)
        nodes.append(loop)
        cp.declare_parameters(loop, (cp.Param('gain', 1.0, 'a gain', read_only=False),))
        descriptor = loop.describe_parameter('use_sim_time')
        assert descriptor.read_only and 'collapse its stamps' in descriptor.additional_constraints
        before = loop.get_clock().now().nanoseconds
        # A foreign node, over the service `ros2 param set` uses.
        foreign = Node('foreign', context=ctx)
        nodes.append(foreign)
        client = foreign.create_client(SetParameters, '/loop_node/set_parameters')
        for node in (loop, foreign, started_sim):
            executor.add_node(node)
        assert client.wait_for_service(timeout_sec=10)

        def set_remote(name, value):
            request = SetParameters.Request(parameters=[ParameterMsg(name=name, value=value)])
            future = client.call_async(request)
            executor.spin_until_future_complete(future, timeout_sec=10)
            return future.result().results[0]

        refused = set_remote('use_sim_time', ParameterValue(type=ParameterType.PARAMETER_BOOL,
                                                            bool_value=True))
        assert not refused.successful and 'read-only' in refused.reason
        assert loop.get_parameter('use_sim_time').value is False
        time.sleep(0.01)
        assert loop.get_clock().now().nanoseconds > before + 5_000_000  # wall time goes on
        # What is meant to be tunable still is.
        tuned = set_remote('gain', ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                  double_value=2.0))
        assert tuned.successful and loop.get_parameter('gain').value == 2.0
    finally:
        executor.shutdown()
        for node in nodes:  # before the context goes: a handle freed later by gc crashes
            node.destroy_node()
        rclpy.try_shutdown(context=ctx)
