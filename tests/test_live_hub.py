# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``run_graph --live``: one Foxglove server for the whole invocation, every law on it.

A real WebSocket client (the ``websockets`` package, subprotocol ``foxglove.sdk.v1``)
connects once, before the first law, and stays connected while ``run_graph`` runs two
laws one after the other: one channel per topic for the whole invocation, and on it the
messages of both laws (each law's controller names itself in ``/diagnostics``).
"""
import json
import socket
import struct
import subprocess
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from graph_support import ros_env, shm_clean  # noqa: F401 - fixtures
from mr_common import diagnostics as diag
from rclpy.serialization import deserialize_message


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(('127.0.0.1', 0))
        return s.getsockname()[1]


def _watch(port, topics, seconds, out, calls=(), want_parameters=False):
    """
    Stay connected to ``port``; subscribe to every channel of ``topics`` as it is advertised.

    ``out`` gets the ops, the channels (id -> topic) and (subscription id, payload) of every
    message; ``calls`` are (service name, verb) to call once the service is advertised (the
    answers go to ``out['service_answers']``); ``want_parameters``: ask for every parameter
    while messages come, until an answer names some (``out['parameters']``).
    """
    from websockets.sync.client import connect
    deadline = time.monotonic() + seconds  # a hang bound only
    while True:  # the server starts with run_graph
        try:
            ws = connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1'],
                         open_timeout=2)
            break
        except OSError:
            if time.monotonic() > deadline:
                return
            time.sleep(0.1)
    with ws:
        next_sub, wanted, asked = 1, dict(calls), 0.0
        while time.monotonic() < deadline and not (
                calls and len(out.get('service_answers', [])) >= len(calls)):
            try:
                raw = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            except Exception:  # noqa: BLE001 - run_graph ended: the server closed
                return
            if isinstance(raw, str):
                message = json.loads(raw)
                out.setdefault('ops', []).append(message.get('op'))
                out.setdefault('events', []).append(message.get('op'))
                if message.get('op') == 'serverInfo':
                    out['serverInfo'] = message
                if message.get('op') == 'advertise':
                    for channel in message['channels']:
                        out.setdefault('channels', {})[channel['id']] = channel['topic']
                        if channel['topic'] in topics:
                            ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [
                                {'id': next_sub, 'channelId': channel['id']}]}))
                            out.setdefault('subscriptions', {})[next_sub] = channel['topic']
                            next_sub += 1
                if message.get('op') == 'advertiseServices':
                    for service in message['services']:
                        out.setdefault('services', []).append(service['name'])
                        if service['name'] in wanted:
                            # Service call request: opcode 2, service id, call id, encoding.
                            ws.send(struct.pack('<BIII', 2, service['id'], 11, 4) + b'json'
                                    + b'{}')
                if message.get('op') == 'parameterValues' and message['parameters']:
                    out['parameters'] = {p['name']: p.get('value')
                                         for p in message['parameters']}
                if message.get('op') == 'serviceCallFailure':
                    out.setdefault('service_answers', []).append(('failure', message))
            elif raw[0] == 1:  # MessageData: opcode, subscription id, log time, payload
                sub, _log_time = struct.unpack_from('<IQ', raw, 1)
                out.setdefault('messages', []).append((sub, bytes(raw[13:])))
                out.setdefault('events', []).append('message')
                # While a law runs, ask for the controller's parameters until they come.
                if (want_parameters and not out.get('parameters')
                        and time.monotonic() - asked > 0.5):
                    ws.send(json.dumps({'op': 'getParameters', 'id': 'all',
                                        'parameterNames': []}))
                    asked = time.monotonic()
            elif raw[0] == 3:  # ServiceCallResponse: service id, call id, encoding, payload
                _service, _call, n = struct.unpack_from('<III', raw, 1)
                out.setdefault('service_answers', []).append(
                    ('response', json.loads(bytes(raw[13 + n:]))))


def test_one_server_serves_every_law_of_an_invocation(ros_env, tmp_path):  # noqa: F811
    port = _free_port()
    out: dict = {}
    client = threading.Thread(target=_watch, args=(
        port, ('/body/velocity', '/diagnostics'), 240.0, out), kwargs={'want_parameters': True},
        daemon=True)
    client.start()
    try:
        run = subprocess.run(
            ['run_graph', '--laws', 'passive,skyhook', '--mode', 'realtime', '--duration',
             '2', '--out', str(tmp_path / 'out'), '--live', str(port)],
            capture_output=True, text=True, timeout=300)
    finally:
        shm_clean()
    client.join(30)
    assert run.returncode in (0, 3), run.stdout + run.stderr  # 3: a degraded loop, still run
    assert 'one server for every law' in run.stdout
    ops = out.get('ops', [])
    assert ops.count('serverInfo') == 1, ops  # connected once, never reconnected
    topics = list(out.get('channels', {}).values())
    assert topics.count('/body/velocity') == topics.count('/diagnostics') == 1, topics
    events = out.get('events', [])
    last = len(events) - 1 - events[::-1].index('message')
    assert 'unadvertise' not in events[:last], ops  # the channels outlive the first law
    by_topic = {}
    for sub, payload in out.get('messages', []):
        by_topic.setdefault(out['subscriptions'][sub], []).append(payload)
    # Throttled to 100 a second per topic: about 400 over the two 2 s laws.
    assert len(by_topic.get('/body/velocity', [])) >= 40, {k: len(v) for k, v in
                                                           by_topic.items()}
    laws = set()
    for payload in by_topic.get('/diagnostics', []):
        for status in deserialize_message(payload, DiagnosticArray).status:
            values = diag.status_values(status)
            if values.get(diag.ROLE_KEY) == 'controller' and 'law' in values:
                laws.add(values['law'])
    assert laws == {'passive', 'skyhook'}, laws  # both laws, on the one connection
    # The hub answers Foxglove's Parameters panel with the running law's controller's.
    assert 'parameters' in out['serverInfo']['capabilities']
    assert out.get('parameters', {}).get('controller_node:law') in ('passive', 'skyhook'), \
        out.get('parameters')


def test_the_bridge_lifecycle_is_offered_as_foxglove_services(ros_env, tmp_path):  # noqa: F811
    """A client calls ``bridge_node/configure`` on the hub: the bridge is configured."""
    import os
    import signal
    import sys

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter

    from mr_damper_bridge.bridge_node import BridgeNode
    from mr_suspension_control.recording.live_hub import LIFECYCLE_SERVICES, LiveHub
    link = tmp_path / 'ecu'
    with open(tmp_path / 'ecu.log', 'w') as log:
        ecu = subprocess.Popen([sys.executable, '-m', 'mr_damper_bridge.virtual_ecu',
                                '--duration', '60', '--link', str(link)], stdout=log,
                               stderr=subprocess.STDOUT, start_new_session=True)
    context = Context()
    rclpy.init(context=context)
    node = hub = None
    stop = threading.Event()
    try:
        deadline = time.monotonic() + 30  # a hang bound only
        while not link.is_symlink():
            assert time.monotonic() < deadline, (tmp_path / 'ecu.log').read_text()
            time.sleep(0.05)
        node = BridgeNode(context=context, parameter_overrides=[
            Parameter('channel', value=str(link)), Parameter('min_subscribers', value=0),
            Parameter('duration_s', value=0.0)])
        executor = SingleThreadedExecutor(context=context)
        executor.add_node(node)

        def spin():
            while not stop.is_set():
                executor.spin_once(timeout_sec=0.05)
        spinner = threading.Thread(target=spin, daemon=True)
        spinner.start()
        hub = LiveHub('127.0.0.1', 0, int(os.environ['ROS_DOMAIN_ID']), (), 'bridge_node')
        out: dict = {}
        _watch(hub.port, (), 120.0, out, calls=[('bridge_node/configure', 'configure')])
        assert 'services' in out['serverInfo']['capabilities'], out['serverInfo']
        assert sorted(out['services']) == sorted(f'bridge_node/{verb}'
                                                 for verb in LIFECYCLE_SERVICES)
        assert out.get('service_answers') == [('response', {'success': True,
                                                            'state': 'inactive'})], out
        assert node.lifecycle_state == 'inactive' and node.bus is not None
        assert hub.calls == [('configure', True, 'inactive')]
    finally:
        stop.set()
        if hub is not None:
            hub.stop()
        if node is not None:
            node._close_bus()
            node.destroy_node()
        rclpy.try_shutdown(context=context)
        os.killpg(ecu.pid, signal.SIGKILL)
        ecu.wait(10)
        shm_clean()
