# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Nodes under a corner namespace: parameter files reach them, and /clock has one owner."""
from __future__ import annotations

import json
import os
import subprocess

from graph_support import ros_env  # noqa: F401 - fixture
from mr_common.params import node_key_matches
from mr_suspension_control.graph.separate import find_executable
import pytest

RUN = ['-p', 'duration_s:=0.02', '-p', 'min_subscribers:=0', '-p', 'settle_s:=0.0']


def _plant(tmp_path, key, namespace='/front_left'):
    params = tmp_path / 'plant.yaml'
    params.write_text(f'{key}:\n  ros__parameters:\n    seed: 7\n')
    stats = tmp_path / 'stats.json'
    out = subprocess.run([find_executable('plant_node'), '--ros-args', '-r',
                          f'__ns:={namespace}', '--params-file', str(params), *RUN, '-p',
                          f'stats_file:={stats}'], capture_output=True, text=True, timeout=60,
                         env=dict(os.environ))
    return out, stats


def test_a_bare_key_under_a_namespace_is_refused_not_ignored(tmp_path, ros_env):  # noqa: F811
    # This is the case that silently ran with seed 0.
    out, stats = _plant(tmp_path, 'plant_node')
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert out.returncode == 2 and len(lines) == 1, out.stderr
    assert "block 'plant_node' does not apply to node /front_left/plant_node" in lines[0]
    assert "'/**/plant_node'" in lines[0]
    assert not stats.exists()


@pytest.mark.parametrize('key', ['/**/plant_node', '/front_left/plant_node'])
def test_a_matching_key_under_a_namespace_sets_the_seed(tmp_path, ros_env, key):  # noqa: F811
    out, stats = _plant(tmp_path, key)
    assert out.returncode == 0, out.stderr
    assert json.loads(stats.read_text())['seed'] == 7


def test_key_matching_follows_rcl():
    assert node_key_matches('plant_node', '/plant_node')
    assert not node_key_matches('plant_node', '/front_left/plant_node')
    assert node_key_matches('/**/plant_node', '/front_left/plant_node')
    assert node_key_matches('/**/plant_node', '/plant_node')
    assert node_key_matches('/*/plant_node', '/rear_right/plant_node')
    assert not node_key_matches('/*/plant_node', '/plant_node')
    assert node_key_matches('/**', '/a/b/c')
    assert not node_key_matches('/front_right/plant_node', '/front_left/plant_node')


def test_only_the_root_plant_publishes_clock(ros_env):  # noqa: F811
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from mr_damper_plant.nodes.plant_node import PlantNode

    ctx = Context()
    rclpy.init(args=[], context=ctx)
    nodes = []
    try:
        lockstep = [Parameter('mode', value='lockstep')]
        for ns in ('front_left', 'front_right'):
            nodes.append(PlantNode(context=ctx, namespace=ns, parameter_overrides=lockstep))
        assert not any(n.publishes_clock for n in nodes)
        assert nodes[0].count_publishers('/clock') == 0
        nodes.append(PlantNode(context=ctx, parameter_overrides=lockstep))
        assert nodes[-1].publishes_clock
        forced = lockstep + [Parameter('publish_clock', value='true')]
        nodes.append(PlantNode('other_plant', context=ctx, namespace='rear_left',
                               parameter_overrides=forced))
        assert nodes[-1].publishes_clock
    finally:
        for n in nodes:
            n.destroy_node()
        rclpy.try_shutdown(context=ctx)
