# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The live view: contract topics reach a Foxglove WebSocket client, throttled, decodable."""
import asyncio
import json
import struct
import threading
import time

from graph_support import ros_env  # noqa: F401 - fixture
import pytest


def _client(port, want_topic, seconds, out):
    import websockets

    async def run():
        uri = f'ws://127.0.0.1:{port}'
        async with websockets.connect(uri, subprotocols=['foxglove.sdk.v1']) as ws:
            channels = {}
            deadline = time.monotonic() + seconds
            subscribed = False
            while time.monotonic() < deadline:
                try:
                    msg = await asyncio.wait_for(ws.recv(), timeout=0.5)
                except asyncio.TimeoutError:
                    continue
                if isinstance(msg, str):
                    data = json.loads(msg)
                    out.setdefault('ops', []).append(data.get('op'))
                    if data.get('op') == 'advertise':
                        for ch in data['channels']:
                            channels[ch['id']] = ch
                        target = [c for c in channels.values() if c['topic'] == want_topic]
                        if target and not subscribed:
                            out['channel'] = target[0]
                            await ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                                {'id': 7, 'channelId': target[0]['id']}]}))
                            subscribed = True
                elif msg[0] == 1:  # MessageData: opcode, subscription id, log time, payload
                    sub, log_time = struct.unpack_from('<IQ', msg, 1)
                    out.setdefault('messages', []).append((sub, log_time, bytes(msg[13:])))
    asyncio.run(run())


@pytest.mark.parametrize('server', ['live_view', 'recorder'])
def test_live_view_serves_the_contract_topics_throttled(server, ros_env, tmp_path):  # noqa: F811
    """The live_view node, and the recorder with live_port (what run_graph --live uses)."""
    import rclpy
    from geometry_msgs.msg import TwistStamped
    from mr_common import topics as t
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    from rclpy.serialization import deserialize_message

    from mr_suspension_control.recording.live_view import LiveViewNode
    from mr_suspension_control.nodes.recorder_node import RecorderNode

    ctx = Context()
    rclpy.init(context=ctx)
    if server == 'live_view':
        view = LiveViewNode(context=ctx, parameter_overrides=[
            Parameter('port', value=0), Parameter('max_rate_hz', value=20.0)])
        port = view.port
    else:
        view = RecorderNode(context=ctx, parameter_overrides=[
            Parameter('output', value=str(tmp_path / 'live' / 'live.mcap')),
            Parameter('live_port', value=0), Parameter('live_max_rate_hz', value=20.0)])
        port = view.live.port
    source = rclpy.create_node('source', context=ctx)
    pub = source.create_publisher(TwistStamped, t.BODY_VELOCITY, t.publisher_qos())
    executor = SingleThreadedExecutor(context=ctx)
    executor.add_node(view)
    executor.add_node(source)
    out: dict = {}
    client = threading.Thread(target=_client, args=(port, '/body/velocity', 4.0, out))
    client.start()
    sent = 0
    try:
        t_end = time.monotonic() + 4.0
        while time.monotonic() < t_end:
            msg = TwistStamped()
            msg.twist.linear.z = 0.001 * sent
            pub.publish(msg)  # about 1 kHz, as the plant
            sent += 1
            executor.spin_once(timeout_sec=0.0)
            time.sleep(0.001)  # leave the client thread the interpreter between samples
        client.join(10)
    finally:
        view.finish()
        for node in (view, source):
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=ctx)
    assert 'serverInfo' in out.get('ops', []) and 'advertise' in out['ops']
    channel = out['channel']
    assert (channel['encoding'] == 'cdr'
            and channel['schemaName'] == 'geometry_msgs/msg/TwistStamped')
    assert channel['schemaEncoding'] == 'ros2msg'
    messages = out.get('messages', [])
    received = view.received['/body/velocity']
    # Throttled to 20 per second over the ~4 s run, whatever the publisher managed (a busy
    # machine publishes fewer than 1000 a second): far fewer forwarded than received.
    assert sent >= 200 and received >= 100, (sent, received)
    assert 5 <= len(messages) <= 4.5 * 20 + 5, len(messages)
    assert len(messages) < received / 3
    assert all(sub == 7 for sub, _, _ in messages)
    decoded = deserialize_message(messages[-1][2], TwistStamped)
    assert 0.0 < decoded.twist.linear.z <= 0.001 * sent
    if server == 'recorder':  # and it recorded every message as well
        assert view.written['/body/velocity'] == received


def test_live_view_refuses_a_taken_port(ros_env):  # noqa: F811
    import socket

    import rclpy
    from mr_common.params import NodeParameterError
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from mr_suspension_control.recording.live_view import LiveViewNode

    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen(1)
        port = taken.getsockname()[1]
        ctx = Context()
        rclpy.init(context=ctx)
        try:
            with pytest.raises(NodeParameterError, match='cannot serve'):
                LiveViewNode(context=ctx, parameter_overrides=[Parameter('port', value=port)])
        finally:
            rclpy.try_shutdown(context=ctx)


@pytest.mark.parametrize('name', ['foxglove_layout.json', 'foxglove_layout_full_vehicle.json'])
def test_shipped_foxglove_layout_plots_contract_fields(name):
    """Every plotted path names a graph topic and a float field of its message type."""
    import json
    from pathlib import Path

    from mr_common import topics as t
    from mr_damper_plant.full_vehicle import CORNERS

    from mr_suspension_control.recording.foxglove_layout import render

    config = Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src' / 'mr_suspension_control'
    path = config / 'config' / name
    assert path.read_text(encoding='utf-8') == render(name), \
        'out of date: python -m mr_suspension_control.recording.foxglove_layout --write config'
    layout = json.loads(path.read_text())
    from mr_suspension_control.recording.foxglove_layout import FOXGLOVE_PANEL_TYPES
    types = {panel.split('!')[0] for panel in layout['configById']}
    assert types <= FOXGLOVE_PANEL_TYPES and 'DiagnosticSummary' in types, types
    known = t.TOPIC_BY_NAME if name == 'foxglove_layout.json' else t.full_vehicle_topics(CORNERS)
    paths = [p['value'] for panel in layout['configById'].values() for p in panel.get('paths', [])]
    assert len(paths) >= 6
    for plotted in paths:
        topic, _, field = plotted.partition('.')
        msg = known[topic.lstrip('/')].msg_type()
        value = msg
        for part in field.split('.'):
            value = getattr(value, part)
        assert isinstance(value, float), plotted
    if name != 'foxglove_layout.json':  # one column of plots per corner, each corner whole
        for corner in CORNERS:
            mine = {p.split('.')[0] for p in paths if p.startswith(f'/{corner}/')}
            assert len(mine) == 5, (corner, mine)
    # Every panel the layout tree names is configured, and every configured panel is placed.
    placed = set()

    def walk(node):
        if isinstance(node, str):
            placed.add(node)
        else:
            walk(node['first'])
            walk(node['second'])
    walk(layout['layout'])
    assert placed == set(layout['configById'])
