# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""MCAP recording: schemas independent readers accept, round trips, the graph's file, recovery."""
import io
import math
import shutil

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import TwistStamped, Vector3Stamped
from graph_support import ros_env, weights  # noqa: F401 - fixtures
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from mr_common import topics as contract_topics
from mr_suspension_control.graph.in_process import GraphConfig, run_in_process
from mr_suspension_control.recording.mcap_run import (iter_messages, McapWriter,
                                                      message_definition, read_summary,
                                                      RecordingError, recover, recover_main)
import pytest
from rosbags.highlevel import AnyReader
from rosgraph_msgs.msg import Clock


def _twist(i):
    m = TwistStamped()
    m.header.stamp = Time(sec=i // 1000, nanosec=(i % 1000) * 1_000_000)
    m.header.frame_id = 'body'
    m.twist.linear.z = 0.001 * i - 0.5
    return m


def test_schema_text_is_msg_file_then_dependencies():
    text = message_definition('geometry_msgs/msg/TwistStamped')
    assert text.startswith('# A twist with reference coordinate frame and timestamp')
    sections = text.split('\n' + '=' * 80 + '\n')
    names = [s.splitlines()[0] for s in sections[1:]]
    assert names == ['MSG: std_msgs/Header', 'MSG: builtin_interfaces/Time',
                     'MSG: geometry_msgs/Twist', 'MSG: geometry_msgs/Vector3']
    diag = message_definition('diagnostic_msgs/msg/DiagnosticArray')
    assert 'MSG: diagnostic_msgs/DiagnosticStatus' in diag
    assert 'MSG: diagnostic_msgs/KeyValue' in diag
    with pytest.raises(RecordingError, match='not a message type'):
        message_definition('TwistStamped')


def test_writer_round_trip_in_memory_with_mcap_ros2():
    stream = io.BytesIO()
    writer = McapWriter(stream, compression='lz4', chunk_size=4096)
    for i in range(300):
        writer.write_message('/body/velocity', _twist(i), log_time_ns=1_000 + i)
    status = DiagnosticStatus(level=b'\x01', name='/plant_node', message='complete',
                              hardware_id='mr_damper_plant',
                              values=[KeyValue(key='steps', value='300')])
    writer.write_message('/diagnostics', DiagnosticArray(status=[status]), 2_000)
    writer.write_message('/clock', Clock(clock=Time(sec=3, nanosec=7)), 2_001)
    writer.add_metadata('note', {'a': 1})
    writer.close()
    assert writer.written == 302 and writer.per_topic['/body/velocity'] == 300

    stream.seek(0)
    reader = make_reader(stream, decoder_factories=[DecoderFactory()])
    summary = reader.get_summary()
    schemas = {s.name: s for s in summary.schemas.values()}
    assert set(schemas) == {'geometry_msgs/msg/TwistStamped',
                            'diagnostic_msgs/msg/DiagnosticArray', 'rosgraph_msgs/msg/Clock'}
    assert all(s.encoding == 'ros2msg' for s in schemas.values())
    assert all(ch.message_encoding == 'cdr' for ch in summary.channels.values())
    assert reader.get_header().profile == 'ros2'
    decoded = list(reader.iter_decoded_messages())
    twists = [d for s, ch, m, d in decoded if ch.topic == '/body/velocity']
    assert len(twists) == 300
    for i, d in enumerate(twists):
        assert d.twist.linear.z == _twist(i).twist.linear.z
        assert (d.header.stamp.sec, d.header.stamp.nanosec) == (i // 1000, (i % 1000) * 10**6)
        assert d.header.frame_id == 'body'
    diag = [d for s, ch, m, d in decoded if ch.topic == '/diagnostics'][0]
    assert diag.status[0].values[0].value == '300' and diag.status[0].level == 1
    clock = [d for s, ch, m, d in decoded if ch.topic == '/clock'][0]
    assert (clock.clock.sec, clock.clock.nanosec) == (3, 7)


def test_writer_file_read_by_rosbags_and_rclpy(tmp_path):
    path = tmp_path / 'w.mcap'
    with McapWriter(path) as writer:
        for i in range(50):
            writer.write_message('/body/velocity', _twist(i), 10 + i)
        msg = Vector3Stamped()
        msg.vector.x = math.nan
        writer.write_message('/damper/current_command', msg, 100)
    with AnyReader([path]) as reader:
        conns = {c.topic: c for c in reader.connections}
        assert conns['/body/velocity'].msgtype == 'geometry_msgs/msg/TwistStamped'
        assert conns['/body/velocity'].msgcount == 50
        values = [reader.deserialize(raw, conn.msgtype).twist.linear.z
                  for conn, _t, raw in reader.messages(connections=[conns['/body/velocity']])]
        assert values == [_twist(i).twist.linear.z for i in range(50)]
    got = list(iter_messages(path, ['/damper/current_command']))
    assert len(got) == 1 and math.isnan(got[0][3].vector.x)
    assert read_summary(path)['topics']['/body/velocity'] == {
        'type': 'geometry_msgs/msg/TwistStamped', 'count': 50}


def test_graph_recording_holds_every_published_message(tmp_path, ros_env, weights):  # noqa: F811
    path = tmp_path / 'graph.mcap'
    cfg = GraphConfig(law='fuzzy', mode='lockstep', duration_s=0.5, record=str(path),
                      settle_s=0.0, weights=weights or None)
    result = run_in_process(cfg, timeout_s=60)
    with AnyReader([path]) as reader:
        counts = {}
        types = {}
        for conn in reader.connections:
            counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
            types[conn.topic] = conn.msgtype
        n = sum(1 for _ in reader.messages())
    expected_types = {('/' + t.name).replace('//', '/'): t.type_name
                      for t in contract_topics.TOPICS}
    assert types == expected_types
    published = result.published
    assert published['/damper/state'] == 501 and published['/clock'] == 501
    for topic in expected_types:
        assert counts[topic] == published.get(topic, 0), topic
    assert n == sum(published.values()) == result.recorder['written']
    assert result.recorder['received'] == result.recorder['written']


def _recording(path, n=3000, chunk=2048):
    with McapWriter(path, chunk_size=chunk) as writer:
        for i in range(n):
            writer.write_message('/body/velocity', _twist(i), 1_000 + i)
    return path


def test_recover_truncated_file(tmp_path):
    full = _recording(tmp_path / 'full.mcap')
    data = full.read_bytes()
    cut = tmp_path / 'cut.mcap'
    cut.write_bytes(data[:int(len(data) * 0.6)])
    with pytest.raises(RecordingError, match='recover_mcap'):
        read_summary(cut)
    fixed = tmp_path / 'fixed.mcap'
    report = recover(cut, fixed)
    assert not report.complete and report.channels == 1
    assert 0 < report.messages < 3000
    with AnyReader([fixed]) as reader:
        values = [reader.deserialize(raw, conn.msgtype).twist.linear.z
                  for conn, _t, raw in reader.messages()]
    # What is recovered is the run's beginning, message for message.
    assert values == [_twist(i).twist.linear.z for i in range(len(values))]
    assert len(values) == report.messages
    # A complete file is copied whole.
    again = recover(full, tmp_path / 'again.mcap')
    assert again.complete and again.messages == 3000


def test_recover_cli(tmp_path, capsys):
    full = _recording(tmp_path / 'full.mcap', n=500, chunk=1024)
    cut = tmp_path / 'cut.mcap'
    shutil.copy(full, cut)
    with open(cut, 'r+b') as f:
        f.truncate(full.stat().st_size // 2)
    assert recover_main([str(cut), str(tmp_path / 'out.mcap')]) == 0
    assert 'truncated' in capsys.readouterr().out
    assert read_summary(tmp_path / 'out.mcap')['topics']['/body/velocity']['count'] > 0
    assert recover_main([str(tmp_path / 'none.mcap'), str(tmp_path / 'o.mcap')]) == 2
