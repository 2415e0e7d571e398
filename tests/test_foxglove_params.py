# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
A real WebSocket client tunes a controller through the live view's parameters capability.

The recorder's live view (what ``run_graph --live`` serves) advertises ``parameters`` and,
recording simulated time, ``time``; a client speaking ``foxglove.sdk.v1`` sets a gain,
the controller validates it as ``ros2 param set`` would, and its diagnostics show it.
"""
import json
import threading
import time

from graph_support import InProcessGraph, ros_env  # noqa: F401 - fixtures


def _exchange(port, requests, replies, timeout_s=30.0):
    """Connect, send the requests once serverInfo came, collect ``replies`` parameterValues."""
    from websockets.sync.client import connect
    got = {}
    with connect(f'ws://127.0.0.1:{port}', subprotocols=['foxglove.sdk.v1'],
                 open_timeout=timeout_s) as ws:
        deadline = time.monotonic() + timeout_s  # a hang bound only
        sent = False
        while time.monotonic() < deadline and len(got.get('parameterValues', [])) < replies:
            try:
                raw = ws.recv(timeout=0.5)
            except TimeoutError:
                continue
            if not isinstance(raw, str):
                continue
            message = json.loads(raw)
            got.setdefault(message.get('op'), []).append(message)
            if message.get('op') == 'serverInfo' and not sent:
                for request in requests:
                    ws.send(json.dumps(request))
                sent = True
    return got


def test_a_gain_set_from_foxglove_reaches_the_controller(ros_env, tmp_path):  # noqa: F811
    from rclpy.parameter import Parameter

    from mr_common import diagnostics as diag
    from mr_suspension_control.nodes.controller_node import ControllerNode
    from mr_suspension_control.nodes.recorder_node import RecorderNode
    with InProcessGraph() as graph:
        controller = ControllerNode(context=graph.context, parameter_overrides=[
            Parameter('law', value='fuzzy')])
        recorder = RecorderNode(context=graph.context, parameter_overrides=[
            Parameter('output', value=str(tmp_path / 'r' / 'r.mcap')),
            Parameter('live_port', value=0), Parameter('time_source', value='clock'),
            Parameter('run_metadata', value=json.dumps(
                {'parameters': {'controller_node': {'law': 'fuzzy'}}}))])
        executor = graph.spin(controller, recorder)
        stop = threading.Event()

        def spin():
            while not stop.is_set():
                executor.spin_once(timeout_sec=0.05)
        spinner = threading.Thread(target=spin, daemon=True)
        spinner.start()
        try:
            got = _exchange(recorder.live.port, [
                # an integer for a double gain, as a JSON client sends 3; then a refused one
                {'op': 'setParameters', 'id': 'set', 'parameters': [
                    {'name': 'controller_node:fuzzy.k_u', 'value': 3}]},
                {'op': 'setParameters', 'id': 'bad', 'parameters': [
                    {'name': 'controller_node:fuzzy.k_a', 'value': -1.0}]},
                {'op': 'getParameters', 'id': 'all', 'parameterNames': []}], 3)
        finally:
            stop.set()
            spinner.join(10)
        info = got['serverInfo'][0]
        assert {'parameters', 'time'} <= set(info['capabilities']), info
        values = {v['id']: {p['name']: p.get('value') for p in v['parameters']}
                  for v in got['parameterValues'] if 'id' in v}
        assert values['set'] == {'controller_node:fuzzy.k_u': 3.0}
        k_a = controller.gains['k_a']
        assert values['bad'] == {'controller_node:fuzzy.k_a': k_a}  # refused: value kept
        assert values['all']['controller_node:fuzzy.k_u'] == 3.0
        assert 'controller_node:law' in values['all']
        # Applied at the next sample, then in the controller's diagnostics.
        controller._answer(1, {'v': 0.3, 's': (0.004, 0.2, 150.0)})
        status = diag.diagnostic_status(controller.get_fully_qualified_name(), 'x',
                                        controller.report())
        assert diag.status_values(status)['gain:k_u'] == '3.0'
        assert recorder.live.server is not None
        recorder.finish()
