# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The recorder's bag folders as rosbag2 tools take them, read with rosbags (not our reader).

starting_time and duration against the messages' log times, counts per topic, exact
log times in lockstep, the time and replay notes, every node's full parameter set, and a
failed run that leaves no empty bag behind.
"""
import json

from graph_support import InProcessGraph, ros_env, weights  # noqa: F401 - fixtures
from mr_common import wire
from mr_damper_plant.nodes.plant_node import PLANT_PARAMS
from mr_suspension_control.graph.in_process import GraphConfig, run_in_process
from mr_suspension_control.nodes.recorder_node import RecorderNode
from rosbags.highlevel import AnyReader
import yaml


def _metadata(folder):
    return yaml.safe_load((folder / 'metadata.yaml').read_text())['rosbag2_bagfile_information']


def test_lockstep_bag_times_counts_and_parameters(tmp_path, ros_env, weights):  # noqa: F811
    folder = tmp_path / 'bag'
    cfg = GraphConfig(law='fuzzy', mode='lockstep', duration_s=0.3, record=str(folder / 'r.mcap'),
                      settle_s=0.0, weights=weights or None)
    result = run_in_process(cfg, timeout_s=60)
    meta = _metadata(folder)
    log_times, counts, off_stamp = [], {}, {}
    with AnyReader([folder]) as reader:
        for conn, log_ns, raw in reader.messages():
            log_times.append(log_ns)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            msg = reader.deserialize(raw, conn.msgtype)
            if conn.topic not in ('/clock', '/diagnostics'):
                stamp = msg.header.stamp.sec * wire.NS_PER_S + msg.header.stamp.nanosec
                off_stamp[conn.topic] = off_stamp.get(conn.topic, 0) + (stamp != log_ns)
            elif conn.topic == '/clock':
                assert msg.clock.sec * wire.NS_PER_S + msg.clock.nanosec == log_ns
    # Simulated time from 0 to the last step (0.3 s at 1 kHz), as the messages say.
    assert meta['starting_time']['nanoseconds_since_epoch'] == min(log_times) == 0
    assert meta['duration']['nanoseconds'] == max(log_times) - min(log_times) == 300_000_000
    assert meta['message_count'] == len(log_times) == result.recorder['written']
    assert {t['topic_metadata']['name']: t['message_count']
            for t in meta['topics_with_message_count']} == counts
    assert counts['/damper/state'] == counts['/damper/current_command'] == 301
    # The QoS the loop's publishers offer (reliable, transient local: mr_common.topics), so
    # a player republishes as the loop did.
    qos = {t['topic_metadata']['name']: t['topic_metadata']['offered_qos_profiles']
           for t in meta['topics_with_message_count']}
    assert [(q['reliability'], q['durability']) for q in qos['/damper/state']] == [
        ('reliable', 'transient_local')]
    # Exact in lockstep: every sample logged at its own stamp (the latest /clock lagged).
    assert off_stamp and set(off_stamp.values()) == {0}, off_stamp
    custom = meta['custom_data']
    assert custom['mrsus.time'].startswith('simulated')
    assert '--exclude-topics /clock' in custom['mrsus.replay']
    # Every node's whole parameter set, not only what the launcher overrode.
    overrides = json.loads(custom['mrsus_run.parameters'])
    assert set(overrides) == {'plant_node', 'controller_node', 'inverse_node'}
    plant = json.loads(custom['mrsus_parameters.plant_node'])
    assert {p.name for p in PLANT_PARAMS} <= set(plant)
    assert 'command_timeout_ms' not in overrides['plant_node']  # a default, still recorded
    for name, value in overrides['plant_node'].items():
        assert plant[name] == value, name
    for node in ('controller_node', 'inverse_node', 'recorder_node'):
        values = json.loads(custom[f'mrsus_parameters.{node}'])
        assert 'unavailable' not in values and len(values) > 5, (node, values)


def test_failed_run_without_plant_samples_leaves_no_bag(tmp_path, ros_env):  # noqa: F811
    kept, failed = tmp_path / 'kept' / 'r.mcap', tmp_path / 'failed' / 'r.mcap'
    with InProcessGraph() as graph:
        for path, code in ((kept, 0), (failed, 1)):
            node = RecorderNode(context=graph.context, parameter_overrides=[
                _param('output', str(path))])
            graph.nodes.append(node)
            node.exit_code = code  # what a plant that vanished or an I/O failure sets
            node.finish()
    assert kept.is_file() and (kept.parent / 'metadata.yaml').is_file()
    assert _metadata(kept.parent)['custom_data']['mrsus.time'].startswith('wall')
    assert not failed.exists() and not (failed.parent / 'metadata.yaml').exists()


def _param(name, value):
    from rclpy.parameter import Parameter
    return Parameter(name, value=value)
