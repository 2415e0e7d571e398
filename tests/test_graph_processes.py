# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The nodes as separate processes (the installed console scripts, as ``ros2 run`` starts them).

* lockstep: plant, controller and recorder talk and the run completes; the
  plant and the recorder end by themselves with status 0, the controller
  with 0 on SIGINT;
* realtime: plant, controller and two recorders run until stopped; SIGINT
  (plant, controller) and SIGTERM (one recorder) end them with status 0 and
  a finished MCAP; the recorder killed with SIGKILL leaves a truncated file
  that ``recover_mcap`` makes readable;
* a bad parameter stops a node at start-up with one clear line and status 2.
"""
import os
from pathlib import Path
import signal
import subprocess
import time

from graph_support import ros_env, shm_clean, weights  # noqa: F401 - fixtures
from mr_suspension_control.graph.separate import find_executable, node_command
from mr_suspension_control.recording.mcap_run import load_run, read_summary, RecordingError
import numpy as np
import pytest
from rosbags.highlevel import AnyReader


def _start(node, params, log):
    return subprocess.Popen(node_command(node, params), stdout=log, stderr=subprocess.STDOUT,
                            env=dict(os.environ))


def _wait(proc, timeout):
    try:
        return proc.wait(timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        raise


@pytest.fixture
def procs():
    started = []
    yield started
    killed = False
    for proc in started:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
            killed = True
    if killed:
        shm_clean()


def test_console_scripts_are_where_ros2_run_looks():
    for node, pkg in (('plant_node', 'mr_damper_plant'), ('inverse_node', 'mr_inverse_model'),
                      ('controller_node', 'mr_suspension_control'),
                      ('recorder_node', 'mr_suspension_control')):
        path = Path(find_executable(node))
        assert path.parent.name == pkg and path.parent.parent.name == 'lib', path


def test_separate_processes_lockstep_and_realtime(tmp_path, ros_env, procs):  # noqa: F811
    logs = {name: open(tmp_path / f'{name}.log', 'w') for name in (
        'plant', 'controller', 'recorder', 'plant_rt', 'controller_rt', 'rec_term', 'rec_kill')}
    # -- lockstep: runs to completion by itself --
    lock = tmp_path / 'lockstep' / 'lockstep.mcap'  # one recording (bag) per folder
    recorder = _start('recorder_node', {'output': str(lock), 'stop_on_complete': True,
                                        # as run_graph has it: the commands' publisher known
                                        # before the recording can be complete
                                        'wait_for_publishers': ['damper/current_command']},
                      logs['recorder'])
    controller = _start('controller_node', {'law': 'skyhook'}, logs['controller'])
    plant = _start('plant_node', {'mode': 'lockstep', 'duration_s': 0.5, 'min_subscribers': 2,
                                  'settle_s': 0.3}, logs['plant'])
    procs += [recorder, controller, plant]
    assert _wait(plant, 60) == 0, (tmp_path / 'plant.log').read_text()
    assert _wait(recorder, 30) == 0, (tmp_path / 'recorder.log').read_text()
    controller.send_signal(signal.SIGINT)
    assert _wait(controller, 20) == 0, (tmp_path / 'controller.log').read_text()
    run = load_run(lock)
    assert run.stamp_ns.size == 501
    assert run.loop()['steps'] == 500 and run.loop()['fallback'] == 0
    assert int(run.recorder['received']) == int(run.recorder['written'])
    assert int(run.recorder['missing']) == 0
    # every sample was answered
    assert not any(v != v for v in run.current), (np.flatnonzero(np.isnan(run.current)),
                                                  run.stamp_ns[:3])

    # -- realtime: runs until stopped --
    term = tmp_path / 'term' / 'term.mcap'
    kill = tmp_path / 'kill' / 'kill.mcap'
    # Each recorder subscribes to the plant once it knows the controller's publisher, and the
    # plant waits for their subscriptions: under load a recorder matched the controller only
    # after the run (no command recorded, once in a fresh-clone suite).
    awaited = ['damper/current_command']
    rec_term = _start('recorder_node', {'output': str(term), 'wait_for_publishers': awaited},
                      logs['rec_term'])
    rec_kill = _start('recorder_node', {'output': str(kill), 'chunk_size_kib': 8,
                                        'wait_for_publishers': awaited}, logs['rec_kill'])
    controller = _start('controller_node', {'law': 'skyhook'}, logs['controller_rt'])
    plant = _start('plant_node', {'mode': 'realtime', 'loop_rate_hz': 500.0,
                                  'duration_s': 600.0, 'min_subscribers': 3, 'settle_s': 0.3},
                   logs['plant_rt'])
    procs += [rec_term, rec_kill, controller, plant]
    deadline = time.monotonic() + 60
    while 'realtime at' not in (tmp_path / 'plant_rt.log').read_text():
        assert plant.poll() is None and time.monotonic() < deadline
        time.sleep(0.1)
    # The loop runs and the recorders get a few chunks. Under load a recorder can match the
    # plant's writers seconds after the plant saw it, so wait for data rather than a fixed time.
    deadline = time.monotonic() + 60
    while not (kill.is_file() and kill.stat().st_size > 32 * 1024):
        assert plant.poll() is None and time.monotonic() < deadline, 'no chunk in 60 s'
        time.sleep(0.1)
    time.sleep(1.0)
    rec_kill.send_signal(signal.SIGKILL)
    rec_kill.wait(10)
    plant.send_signal(signal.SIGINT)
    controller.send_signal(signal.SIGINT)
    rec_term.send_signal(signal.SIGTERM)
    for proc, name in ((plant, 'plant_rt'), (controller, 'controller_rt'),
                       (rec_term, 'rec_term')):
        assert _wait(proc, 30) == 0, (tmp_path / f'{name}.log').read_text()
    for log in logs.values():
        log.close()
    assert 'steps at' in (tmp_path / 'plant_rt.log').read_text()  # final statistics logged

    summary = read_summary(term)  # a finished file: it has its summary
    topics = summary['topics']
    assert topics['/damper/state']['count'] > 100
    assert topics['/damper/current_command']['count'] > 100  # they talked
    rec = summary['metadata']['mrsus_recorder']
    assert rec['received'] == rec['written']

    # SIGKILL: no summary; recover_mcap rewrites what was complete.
    with pytest.raises(RecordingError):
        read_summary(kill)
    fixed = tmp_path / 'fixed.mcap'
    out = subprocess.run([find_executable_recover(), str(kill), str(fixed)],
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    with AnyReader([fixed]) as reader:
        counts = {conn.topic: conn.msgcount for conn in reader.connections}
    assert counts['/damper/state'] > 0
    assert sum(counts.values()) > 100
    shm_clean()


def find_executable_recover():
    for prefix in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep):
        candidate = Path(prefix) / 'lib' / 'mr_suspension_control' / 'recover_mcap'
        if candidate.is_file():
            return str(candidate)
    return 'recover_mcap'


@pytest.mark.parametrize('node, args, words', [
    ('plant_node', ['-p', 'mode:=fast'], ["'mode'", 'realtime', 'lockstep']),
    ('plant_node', ['-p', 'loop_rate_hz:=1e6'], ["'loop_rate_hz'", '[10.0, 5000.0]']),
    ('plant_node', ['-p', 'damper_yaml:=/no/such/damper.yaml'], ["'damper_yaml'", 'no such file']),
    ('controller_node', ['-p', 'law:=bangbang'], ["'law'", 'passive', 'skyhook', 'fuzzy']),
])
def test_bad_parameter_stops_the_node_with_one_clear_line(node, args, words,
                                                          ros_env):  # noqa: F811
    out = subprocess.run([find_executable(node), '--ros-args', *args], capture_output=True,
                         text=True, timeout=60, env=dict(os.environ))
    assert out.returncode == 2
    lines = [line for line in out.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, out.stderr
    assert lines[0].startswith(f'{node}: error: parameter ')
    for word in words:
        assert word in lines[0]


def test_params_file_is_read(tmp_path, ros_env):  # noqa: F811
    bad = tmp_path / 'plant.yaml'
    bad.write_text('plant_node:\n  ros__parameters:\n    road: moon\n')
    out = subprocess.run([find_executable('plant_node'), '--ros-args', '--params-file',
                          str(bad)], capture_output=True, text=True, timeout=60)
    assert out.returncode == 2 and "'road'" in out.stderr and 'iso8608_C' in out.stderr
    shipped = _share('mr_damper_plant') / 'config' / 'plant_node.yaml'
    out = subprocess.run([find_executable('plant_node'), '--ros-args', '--params-file',
                          str(shipped), '-p', 'duration_s:=0.2', '-p', 'min_subscribers:=0',
                          '-p', 'settle_s:=0.0'], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    assert 'realtime: 200 steps' in out.stderr


def _share(package):
    from ament_index_python.packages import get_package_share_directory
    return Path(get_package_share_directory(package))


def test_shipped_parameter_files_declare_cleanly(tmp_path, ros_env, weights):  # noqa: F811
    """Every shipped config/*.yaml parameter file is accepted by the node it names."""
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from graph_support import make_inverse
    from mr_damper_plant.nodes.plant_node import PlantNode
    from mr_inverse_model.inverse_node import InverseNode
    from mr_suspension_control.nodes.controller_node import ControllerNode
    from mr_suspension_control.nodes.recorder_node import RecorderNode

    classes = {'plant_node': PlantNode, 'controller_node': ControllerNode,
               'inverse_node': InverseNode, 'recorder_node': RecorderNode}
    files = sorted(p for pkg in ('mr_damper_plant', 'mr_inverse_model', 'mr_suspension_control')
                   for p in (_share(pkg) / 'config').glob('*.yaml')
                   if not p.name.startswith(('paper_damper', 'quarter_car', 'tuned_gains',
                                             'full_vehicle', 'diagnostic_aggregator')))
    assert len(files) >= 6
    import yaml
    for path in files:
        # Keys are '/**/<node>' (every namespace, so the files work per wheel corner).
        names = [n.split('/')[-1] for n in yaml.safe_load(path.read_text())
                 if n.split('/')[-1] in classes]
        assert names, path
        ctx = Context()
        rclpy.init(args=['--ros-args', '--params-file', str(path)], context=ctx)
        try:
            for name in names:
                extra = {}
                overrides = []
                if name == 'inverse_node':
                    extra['inverse'] = make_inverse(weights)
                if name == 'recorder_node':
                    overrides.append(Parameter('output', value=str(tmp_path / path.stem
                                                                   / 'x.mcap')))
                node = classes[name](context=ctx, parameter_overrides=overrides, **extra)
                node.destroy_node()
        finally:
            rclpy.try_shutdown(context=ctx)
