# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Diagnostics as rqt_robot_monitor and diagnostic_aggregator take them.

Stable status names, the device as hardware_id, the cause in the message, rounded values
without ``nan``, every node on the absolute /diagnostics, the shipped analyzer file, and a
live subscriber that reads the cause of a degraded run.
"""
from pathlib import Path
import time

from diagnostic_msgs.msg import DiagnosticArray
from graph_support import InProcessGraph, ros_env  # noqa: F401 - fixtures
from mr_common import diagnostics as diag
from mr_common import loop_timing
from mr_common import topics as t
from mr_damper_plant.full_vehicle import CORNERS
import yaml

_CONFIG = (Path(__file__).resolve().parents[1] / 'ros2_ws' / 'src' / 'mr_suspension_control'
           / 'config' / 'diagnostic_aggregator.yaml')


def _values(status):
    return diag.status_values(status)


def test_names_devices_and_rounded_values():
    status = diag.diagnostic_status(
        '/front_left/controller_node', 'mr_suspension_control',
        {diag.ROLE_KEY: t.ROLE_CONTROLLER, 'rtt_p50_ms': 0.33411297, 'stale_fraction': 0.863349,
         'achieved_rate_hz': 961.4471, 'rtt_max_ms': float('nan'), 'installation_ratio':
         0.631234567891, 'answered': 10}, message='custom cause', level=1)
    assert status.name == 'mrsus/front_left/controller' and status.hardware_id == 'simulation'
    values = _values(status)
    assert values['rtt_p50_ms'] == '0.334' and values['stale_fraction'] == '0.8633'
    assert values['achieved_rate_hz'] == '961.4' and values['rtt_max_ms'] == 'n/a'
    assert values['installation_ratio'] == repr(0.631234567891)  # physics stays exact
    assert values[diag.NODE_KEY] == '/front_left/controller_node'
    assert status.message == 'custom cause'  # a node's own cause is kept
    assert diag.status_name('/plant_node', 'plant') == 'mrsus/graph/plant'
    # A bridge's device is its ECU's channel.
    assert diag.device_id('mr_damper_bridge:slcan:/dev/pts/3') == 'slcan:/dev/pts/3'
    assert diag.device_id('mr_damper_bridge:slcan:socket://127.0.0.1:5012') == \
        'tcp:127.0.0.1:5012'
    assert diag.device_id('mr_damper_bridge:slcan:unix:///run/user/1000/ecu.sock') == \
        'unix:/run/user/1000/ecu.sock'
    assert diag.device_id('mr_damper_bridge:socketcan:can0') == 'socketcan:can0'
    assert diag.format_value('ecu_coil_current_A', 0.1 + 0.2) == '0.3'  # to 0.1 mA
    assert diag.value_number(values, 'rtt_max_ms', -1.0) == -1.0


def test_a_loop_message_states_the_cause():
    node = '/cause_test/plant_node'
    base = {diag.ROLE_KEY: t.ROLE_PLANT, 'dt_s': 0.001, 'commands': 5000, 'fallback': 0,
            'startup_fallback': 0}
    first = diag.diagnostic_status(node, 'mr_damper_plant', {**base, 'steps': 1000,
                                                             'stale': 0}, level=0)
    assert first.message == '0.0 % stale commands in the last 1.0 s'
    worse = diag.diagnostic_status(node, 'mr_damper_plant', {**base, 'steps': 2000,
                                                             'stale': 124}, level=2)
    assert worse.message == '12.4 % stale commands in the last 1.0 s'
    silent = diag.diagnostic_status('/silent/plant_node', 'mr_damper_plant',
                                    {**base, 'commands': 0, 'steps': 8000, 'stale': 8000,
                                     'startup_fallback': 8000}, level=2)
    assert silent.message == 'no command for 8.0 s'
    # A new node of the same name (its counters restarted): no negative period.
    again = diag.diagnostic_status(node, 'mr_damper_plant', {**base, 'steps': 500,
                                                             'stale': 5}, level=0)
    assert again.message == '1.0 % stale commands in the last 0.5 s'


def test_no_command_at_all_is_an_error_not_a_start_up():
    stats = loop_timing.LoopStats()
    health = loop_timing.LoopHealth()
    for _ in range(100):
        stats.stepped(0)
        stats.stale += 1
        stats.fallback += 1
        stats.startup_fallback += 1  # what a realtime plant counts before any command
    assert health.update(stats) == loop_timing.OK  # the first period: a start-up
    for _ in range(100):
        stats.stepped(0)
    assert health.update(stats) == loop_timing.ERROR  # the second: nothing answers
    stats.commands = 1  # once a command came, the start-up steps no longer weigh
    assert health.update(stats) == loop_timing.OK


def test_the_shipped_analyzers_take_every_status_name_once():
    analyzers = yaml.safe_load(_CONFIG.read_text())['analyzers']['ros__parameters']

    def generic(tree):
        for key, value in tree.items():
            if isinstance(value, dict) and value.get('type', '').endswith('GenericAnalyzer'):
                yield value
            elif isinstance(value, dict):
                yield from generic(value.get('analyzers', {}))

    prefixes = [p for a in generic(analyzers) for p in a['startswith']]
    roles = (*t.ROLES, 'live_view')
    names = [diag.status_name(f'/{ns}/x_node' if ns else '/x_node', role)
             for ns in ('', *CORNERS) for role in roles]
    for name in names:
        assert sum(name.startswith(p) for p in prefixes) == 1, name


def test_a_subscriber_reads_the_cause_of_a_degraded_run(ros_env, tmp_path):  # noqa: F811
    from mr_damper_plant.nodes.plant_node import PlantNode
    from rclpy.node import Node
    from rclpy.parameter import Parameter

    from mr_suspension_control.nodes.recorder_node import RecorderNode
    seen: list = []
    with InProcessGraph() as graph:
        # A realtime plant in a corner namespace that no controller answers: no command ever.
        plant = PlantNode(context=graph.context, namespace='front_left', parameter_overrides=[
            Parameter('mode', value='realtime'), Parameter('loop_rate_hz', value=200.0),
            Parameter('duration_s', value=1.5), Parameter('min_subscribers', value=0),
            Parameter('settle_s', value=0.0), Parameter('diagnostics_period_s', value=0.25)])
        recorder = RecorderNode(context=graph.context, parameter_overrides=[
            Parameter('output', value=str(tmp_path / 'r' / 'r.mcap'))])
        listener = Node('diagnostics_listener', context=graph.context)
        listener.create_subscription(DiagnosticArray, '/diagnostics',
                                     lambda msg: seen.extend(msg.status), 10)
        executor = graph.spin(plant, recorder, listener)
        deadline = time.monotonic() + 60  # a hang bound only
        while not plant.done.done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.1)
        end = time.monotonic() + 1.5  # the recorder's status comes once a second
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.1)
        plant.finish()
        recorder.finish()
    plants = [s for s in seen if s.name == 'mrsus/front_left/plant']
    assert plants, sorted({s.name for s in seen})
    errors = [s for s in plants if diag.level_of(s) == 2]
    assert errors and all(s.message.replace('complete: ', '').startswith('no command for ')
                          for s in errors), [
        (diag.level_of(s), s.message) for s in plants]
    assert all(s.hardware_id == 'simulation' for s in plants)
    assert not any(kv.value == 'nan' for s in seen for kv in s.values)
    assert _values(plants[-1])['worst_level'] == 'ERROR'
    assert plants[-1].message == 'complete: no command for 1.5 s'
    recorders = [s for s in seen if s.name == 'mrsus/graph/recorder']
    assert recorders and 'messages written in the last' in recorders[-1].message
