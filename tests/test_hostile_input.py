# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Hostile and bad input: refused, the loop runs on, nothing recorded is lost.

Each refusal comes with a clear message and a counter.

* On the wire (lockstep, one process, with the recorder): a saboteur node sends,
  in step with the plant, NaN / inf / huge / negative values stamped with the very
  sample the graph is working on, and valid values with stamps from the past and
  the future, on every input topic (body/velocity, damper/state,
  damper/force_request, damper/current_command). Every node counts exactly what
  it refused, nothing resets, the run is figure for figure the offline
  simulation, and the recorder holds every message, the saboteur's too.
  (Bad values at 1 kHz in real time: test_graph_inputs.py.)
* At start-up: a truncated weights file, one of the wrong shape, a pickle, a damper
  YAML with missing or extra keys or broken syntax, a malformed ROS parameter file,
  a misspelt parameter: the node exits with status 2 and one line saying what is
  wrong. (Bad parameter values and an unknown law: test_graph_processes.py.)
"""
import hashlib
import json
import math
import os
import pickle
import subprocess
import time

from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from graph_support import (InProcessGraph, make_inverse, ros_env, weights,  # noqa: F401
                           write_test_weights)
from mr_common import topics as t
from mr_common import wire
from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import load_quarter_car
from mr_damper_plant.roads import make_road
from mr_suspension_control.graph.in_process import GraphConfig, node_parameters
from mr_suspension_control.graph.separate import find_executable
from mr_suspension_control.recording.mcap_run import load_run, read_summary
from mr_suspension_control.sim.closed_loop import simulate_closed_loop
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg

NAN, INF = math.nan, math.inf
DT_NS = 1_000_000
#: Bad values, stamped with the sample being answered.
BAD_V = [NAN, INF, -INF, 1e12, -1e12, 25.0]
BAD_S = [(NAN, 0.0, 0.0), (0.0, NAN, 0.0), (0.0, 0.0, NAN), (INF, 0.0, 0.0), (0.0, -INF, 0.0),
         (-5.0, 0.0, 0.0), (0.0, 0.0, -1e12), (1e300, -1e300, 1e300)]
BAD_F = [NAN, INF, -INF, 1e12, -1e12, -2e5]
BAD_I = [NAN, INF, -INF, -1.0, -1e-6, 5.0, 1e300]
#: Stamp offsets (ns) from the sample being answered: from the past and from the future.
#: None: 1 ns after the epoch; none is a whole number of samples (that would be a repeat).
ODD_STAMPS = [None, -DT_NS // 2, DT_NS // 2, -5 * wire.NS_PER_S - 7, 86_400 * wire.NS_PER_S + 3,
              -(2 ** 31) * wire.NS_PER_S // 4 + 11]


class Saboteur(Node):
    """
    On every ``every``-th /clock, sends one bad and one valid value per input topic.

    For the sample k the plant publishes next, the bad value is stamped k and the valid
    value carries a stamp from the past/future.
    """

    def __init__(self, context, every, first_k, last_k):
        super().__init__('saboteur', context=context)
        qos = t.publisher_qos()  # transient local, as the recorder asks
        self.pub = {'v': self.create_publisher(TwistStamped, t.BODY_VELOCITY, qos),
                    's': self.create_publisher(Vector3Stamped, t.DAMPER_STATE, qos),
                    'f': self.create_publisher(WrenchStamped, t.FORCE_REQUEST, qos),
                    'i': self.create_publisher(Vector3Stamped, t.CURRENT_COMMAND, qos)}
        self.bad = dict.fromkeys(self.pub, 0)
        self.odd = dict.fromkeys(self.pub, 0)
        self.every, self.first_k, self.last_k, self.round = every, first_k, last_k, 0
        self.create_subscription(ClockMsg, t.CLOCK, self.on_clock, t.control_qos())

    def _send(self, key, ns, value):
        if key == 'v':
            m = TwistStamped()
            m.twist.linear.z = value
        elif key == 'f':
            m = WrenchStamped()
            m.wrench.force.z = value
        else:
            m = Vector3Stamped()
            m.vector.x, m.vector.y, m.vector.z = value if key == 's' else (value, 0.0, 0.0)
        wire.set_stamp(m.header.stamp, ns)
        self.pub[key].publish(m)

    def on_clock(self, msg):
        ns = wire.stamp_ns(msg.clock)
        k = ns // DT_NS
        if k % self.every or not self.first_k <= k <= self.last_k:
            return
        r = self.round
        self.round += 1
        for key, values in (('v', BAD_V), ('s', BAD_S), ('f', BAD_F), ('i', BAD_I)):
            self._send(key, ns, values[r % len(values)])
            self.bad[key] += 1
        offset = ODD_STAMPS[r % len(ODD_STAMPS)]
        odd = 1 if offset is None else ns + offset
        # A nanosecond apart per topic: lone messages. (The same stamp on body/velocity and
        # damper/state is a whole sample; one from the past is, by the contract, a restart.)
        for j, (key, value) in enumerate((('v', 0.05), ('s', (0.001, 0.02, 40.0)),
                                          ('f', 120.0), ('i', 0.5))):
            self._send(key, odd + j, value)
            self.odd[key] += 1


def _spin(executor, future, timeout_s):
    deadline = time.monotonic() + timeout_s
    while not future.done():
        assert time.monotonic() < deadline, 'timed out'
        executor.spin_until_future_complete(future, timeout_sec=0.2)


def test_hostile_messages_on_every_input_topic_lockstep(tmp_path, ros_env, weights,  # noqa: F811
                                                        capfd):
    from mr_damper_plant.nodes.plant_node import PlantNode
    from mr_inverse_model.inverse_node import InverseNode
    from mr_suspension_control.nodes.controller_node import ControllerNode
    from mr_suspension_control.nodes.recorder_node import RecorderNode

    duration, speed, ratio, seed = 0.6, 16.0, 0.63, 5
    record = tmp_path / 'hostile.mcap'
    cfg = GraphConfig(law='fuzzy', mode='lockstep', duration_s=duration, speed_m_per_s=speed,
                      installation_ratio=ratio, seed=seed, record=str(record), settle_s=0.0,
                      weights=weights or None)
    params = node_parameters(cfg)
    # The hostile node publishes bad values on damper/current_command too; here the value
    # checks are under test, so the plant's hijack guard (test_graph_inputs) is off.
    params['plant_node']['max_command_publishers'] = 0
    n = int(round(duration * 1000))
    with InProcessGraph() as graph:
        ctx = graph.context

        def make(name, cls):
            node = cls(context=ctx, parameter_overrides=[
                Parameter(k, value=v) for k, v in params[name].items()])
            graph.nodes.append(node)
            return node

        recorder = make('recorder_node', RecorderNode)
        controller = make('controller_node', ControllerNode)
        inverse = make('inverse_node', InverseNode)
        saboteur = Saboteur(ctx, every=12, first_k=24, last_k=n - 30)
        graph.nodes.append(saboteur)
        plant = make('plant_node', PlantNode)
        executor = graph.spin()
        _spin(executor, plant.done, 120)
        for node in (controller, inverse):
            node.stop_reporting()
            node.publish_diagnostics()
        _spin(executor, recorder.done, 30)
        plant.finish()
        recorder.finish()
        rec = recorder.counts()
        published = {}
        for node in (plant, controller, inverse):
            for topic, count in node.published().items():
                published[topic] = published.get(topic, 0) + count

    rounds = saboteur.round
    assert rounds == len(range(24, n - 30 + 1, 12))
    assert all(v == rounds for v in saboteur.bad.values())
    assert all(v == rounds for v in saboteur.odd.values())
    # Every refusal counted, by every node that takes the topic, exactly.
    s = plant.stats
    assert s.dropped == rounds           # bad currents
    assert s.late == rounds              # currents answering no awaited sample
    assert controller.dropped == 2 * rounds and controller.join.unmatched == 2 * rounds
    assert inverse.dropped == 2 * rounds and inverse.join.unmatched == 2 * rounds
    assert controller.report()['unmatched'] == inverse.report()['unmatched'] == 2 * rounds
    # Nothing reset, nothing passed on, the loop ran to the end without a fallback.
    assert controller.resets == inverse.resets == 0
    assert controller.bad_output == inverse.bad_output == 0
    assert s.steps == n and s.fallback == 0 and s.resent == 0
    assert controller.answered == inverse.answered == n + 1
    # The run is the offline closed loop, figure for figure: nothing hostile got in.
    run = load_run(record)
    damper = BoucWenDamper()
    from mr_suspension_control.laws.gains import tuned_defaults
    d = tuned_defaults()
    from mr_suspension_control.laws.registry import make_controller
    law = make_controller('fuzzy', damper, **{k: d.gain('fuzzy', k) for k in (
        'k_a', 'k_v', 'k_u', 'skyhook_damping_N_s_per_m')})
    offline = simulate_closed_loop(law, make_road('iso8608_C', speed, duration, 1e-3, seed),
                                   load_quarter_car(installation_ratio=ratio), damper,
                                   inverse=make_inverse(weights))
    assert run.stamp_ns.size == n + 1
    np.testing.assert_array_equal(run.body_acceleration, offline.body_acceleration[0])
    np.testing.assert_array_equal(run.tire_load, offline.tire_load[0])
    # The recorder kept everything, the hostile messages included.
    sent = {'/body/velocity': 'v', '/damper/state': 's', '/damper/force_request': 'f',
            '/damper/current_command': 'i'}
    assert rec['received'] == rec['written'] and rec['failed'] == 0
    topics = read_summary(record)['topics']
    for topic, count in published.items():
        extra = 2 * rounds if topic in sent else 0
        assert topics[topic]['count'] == count + extra, topic
    # ... and said so in the log, with the counts.
    err = capfd.readouterr().err
    assert 'damper/current_command: dropped a command with x = nan A' in err
    assert 'damper/current_command (late): ignored a command stamped' in err
    assert 'body/velocity: dropped twist.linear.z = nan m/s' in err
    assert 'damper/force_request: dropped wrench.force.z = nan N' in err
    assert 'pairs with no sample (from the past or the future)' in err
    assert '(1 so far)' in err


# -- start-up: bad files and parameters --------------------------------------------------------
def _main(node, args, capsys):
    """Run the node's main() in this process; (exit status, the lines it wrote on stderr)."""
    if node == 'plant_node':
        from mr_damper_plant.nodes.plant_node import main
    elif node == 'inverse_node':
        from mr_inverse_model.inverse_node import main
    elif node == 'controller_node':
        from mr_suspension_control.nodes.controller_node import main
    else:
        from mr_suspension_control.nodes.recorder_node import main
    capsys.readouterr()
    code = main([node, '--ros-args', *args])
    lines = [line for line in capsys.readouterr().err.splitlines() if line.strip()]
    return code, lines


def _rehash(stem):
    """Make the metadata's SHA-256 match the (altered) .npz, so the content check is reached."""
    meta_path = f'{stem}.json'
    meta = json.loads(open(meta_path).read())
    meta['arrays_sha256'] = hashlib.sha256(open(f'{stem}.npz', 'rb').read()).hexdigest()
    open(meta_path, 'w').write(json.dumps(meta))


def _bad_weights(tmp_path, kind):
    stem = write_test_weights(tmp_path)
    npz = f'{stem}.npz'
    if kind == 'truncated':
        data = open(npz, 'rb').read()
        open(npz, 'wb').write(data[:len(data) // 2])
    elif kind == 'wrong_shape':
        with np.load(npz) as archive:
            arrays = {k: archive[k] for k in archive.files}
        arrays['W1'] = np.zeros((10, 4))
        np.savez(npz, **arrays)
        _rehash(stem)
    elif kind == 'pickle':
        open(npz, 'wb').write(pickle.dumps({'W1': [[0.0] * 3] * 10}))
        _rehash(stem)
    elif kind == 'object_array':
        with np.load(npz) as archive:
            arrays = {k: archive[k] for k in archive.files}
        arrays['W1'] = np.array([{'evil': 1}] * 30, dtype=object).reshape(10, 3)
        np.savez(npz, **arrays)
        _rehash(stem)
    elif kind == 'nan_values':
        with np.load(npz) as archive:
            arrays = {k: archive[k] for k in archive.files}
        arrays['b_h'][3] = np.nan
        np.savez(npz, **arrays)
        _rehash(stem)
    elif kind == 'not_json':
        open(f'{stem}.json', 'w').write('{"format": ')
    return stem


@pytest.mark.parametrize('kind, words', [
    ('truncated', ['does not match', 'truncated']),
    ('wrong_shape', ['W1', 'shape', '(10, 4)']),
    ('pickle', ['pickle', 'refused']),
    ('object_array', ['refused', 'pickle']),
    ('nan_values', ['b_h', 'NaN']),
    ('not_json', ['not a JSON metadata file']),
])
def test_bad_weights_file_stops_the_inverse_node(kind, words, tmp_path, ros_env,  # noqa: F811
                                                 capsys):
    stem = _bad_weights(tmp_path, kind)
    code, lines = _main('inverse_node', ['-p', f'weights:={stem}'], capsys)
    assert code == 2
    assert len(lines) == 1, lines
    assert lines[0].startswith("inverse_node: error: parameter 'weights' = ")
    for word in words:
        assert word in lines[0], lines[0]


def test_pickled_weights_stop_the_inverse_process_with_status_2(tmp_path, ros_env):  # noqa: F811
    """The console script itself (as ``ros2 run`` starts it): non-zero status, one line."""
    stem = _bad_weights(tmp_path, 'pickle')
    out = subprocess.run([find_executable('inverse_node'), '--ros-args', '-p',
                          f'weights:={stem}'], capture_output=True, text=True, timeout=60,
                         env=dict(os.environ))
    assert out.returncode == 2
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and 'pickle' in lines[0] and 'refused' in lines[0], out.stderr


def _damper_yaml(tmp_path, kind):
    from mr_damper_plant.params import default_damper_path
    text = default_damper_path().read_text()
    path = tmp_path / f'damper_{kind}.yaml'
    if kind == 'missing':
        import yaml
        data = yaml.safe_load(text)
        del data[sorted(data)[0]]
        path.write_text(yaml.safe_dump(data))
        return path, ['missing key(s)']
    if kind == 'extra':
        path.write_text(text + '\nspring_rate_typo: [1.0, 2.0]\n')
        return path, ['unknown key(s)', 'spring_rate_typo']
    path.write_text('c0: [1.0, 2.0\nalpha: {')
    return path, ['not valid YAML']


@pytest.mark.parametrize('node', ['plant_node', 'controller_node'])
@pytest.mark.parametrize('kind', ['missing', 'extra', 'syntax'])
def test_bad_damper_yaml_stops_the_node(node, kind, tmp_path, ros_env, capsys):  # noqa: F811
    path, words = _damper_yaml(tmp_path, kind)
    code, lines = _main(node, ['-p', f'damper_yaml:={path}'], capsys)
    assert code == 2
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"{node}: error: parameter 'damper_yaml'")
    for word in words:
        assert word in lines[0], lines[0]


@pytest.mark.parametrize('node', ['plant_node', 'inverse_node', 'controller_node',
                                  'recorder_node'])
def test_malformed_parameter_file_stops_the_node(node, tmp_path, ros_env, capsys):  # noqa: F811
    broken = tmp_path / 'broken.yaml'
    broken.write_text(f'{node}:\n  ros__parameters:\n    duration_s: [1.0,\n')
    code, lines = _main(node, ['--params-file', str(broken)], capsys)
    assert code == 2
    assert len(lines) == 1, lines
    assert lines[0].startswith(f'{node}: error: cannot read the ROS arguments: ')
    assert 'params file' in lines[0] and str(broken) in lines[0]
    # A file that is not there, likewise.
    code, lines = _main(node, ['--params-file', str(tmp_path / 'none.yaml')], capsys)
    assert code == 2 and len(lines) == 1 and 'cannot read the ROS arguments' in lines[0]


@pytest.mark.parametrize('node, typo', [('plant_node', 'duraton_s'),
                                        ('controller_node', 'K_aa'),
                                        ('inverse_node', 'weight'),
                                        ('recorder_node', 'outptu')])
def test_misspelt_parameter_stops_the_node(node, typo, tmp_path, ros_env, capsys):  # noqa: F811
    params = tmp_path / 'typo.yaml'
    params.write_text(f'{node}:\n  ros__parameters:\n    {typo}: 1.0\n')
    args = ['--params-file', str(params)]
    if node == 'recorder_node':
        args += ['-p', f'output:={tmp_path / "x.mcap"}']
    code, lines = _main(node, args, capsys)
    assert code == 2
    assert len(lines) == 1, lines
    assert lines[0].startswith(f'{node}: error: parameter(s) [{typo!r}] given but {node} has '
                               'no such parameter')
