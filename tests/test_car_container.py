# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The vehicle layout as shipped (mr_damper_bridge/config/car_container.yaml) runs as given."""
from __future__ import annotations

from pathlib import Path
import subprocess
import time

from graph_support import ros_env  # noqa: F401 - a fixture
import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
CAR = ROOT / 'ros2_ws' / 'src' / 'mr_damper_bridge' / 'config' / 'car_container.yaml'
#: Bound on a hang, far above the slowest host's time for a 3 s run.
HANG_S = 240


def _sections() -> dict:
    return yaml.safe_load(CAR.read_text())


def test_the_car_file_sets_only_parameters_its_nodes_have():
    from mr_suspension_control.nodes.catalogue import parameter_table, spec
    sections = _sections()
    assert set(sections) == {'bridge_node', 'controller_node', 'inverse_node', 'recorder_node'}
    for node, section in sections.items():
        assert spec(node).composable, node
        known = {p.name for p in parameter_table(node)}
        unknown = set(section['ros__parameters']) - known
        assert not unknown, (node, unknown)
    bridge = sections['bridge_node']['ros__parameters']
    recorder = sections['recorder_node']['ros__parameters']
    # sample 0 is recorded: the bridge waits for the recorder on every topic it publishes
    from mr_common import topics as t
    published = t.plant_published(recorder['topics'], t.TOPIC_BY_NAME, lockstep=False)
    assert set(bridge['wait_for_subscribers']) >= set(published) - {t.DIAGNOSTICS}
    assert bridge['duration_s'] == 0.0 and bridge['mode'] == 'realtime'


def test_the_car_file_runs_the_loop_and_records_every_sample(ros_env, tmp_path):  # noqa: F811
    """The file, with the line pointed at a virtual ECU and a 3 s run, as a user runs it."""
    from mr_suspension_control.graph.bridge import ecu_command, free_tcp_port
    from mr_suspension_control.graph.in_process import GraphConfig
    from mr_suspension_control.graph.separate import find_executable, graph_env
    from mr_suspension_control.recording.reader import read_summary
    from mr_suspension_control.recording.writer import RECORDER_METADATA
    sections = _sections()
    port = free_tcp_port()
    record = tmp_path / 'drive' / 'drive.mcap'
    sections['bridge_node']['ros__parameters'].update(
        interface='slcan', channel=f'socket://127.0.0.1:{port}', duration_s=3.0,
        realtime_priority=0, lock_memory=False)  # the options off: CI may refuse them
    sections['recorder_node']['ros__parameters']['output'] = str(record)
    params = tmp_path / 'my_car.yaml'
    params.write_text(yaml.safe_dump(sections))
    cfg = GraphConfig(law='band_skyhook', mode='realtime', duration_s=3.0, loop_rate_hz=1000.0)
    env = graph_env(ros_env)
    link, truth = tmp_path / 'ecu_link', tmp_path / 'truth.npz'
    logs = {name: open(tmp_path / f'{name}.log', 'w') for name in ('ecu', 'container')}
    ecu = subprocess.Popen(ecu_command(cfg, link, truth, 0, tcp_port=port), env=env,
                           stdout=logs['ecu'], stderr=subprocess.STDOUT)
    container = None
    try:
        deadline = time.monotonic() + HANG_S  # the ECU listens once it names its line
        while not link.is_symlink() and ecu.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
        assert link.is_symlink(), (tmp_path / 'ecu.log').read_text()
        container = subprocess.Popen(
            [find_executable('mrsus_container'), 'bridge_node', 'controller_node',
             'inverse_node', 'recorder_node', '--ros-args', '--params-file', str(params)],
            env=env, stdout=logs['container'], stderr=subprocess.STDOUT)
        drive = subprocess.run([find_executable('lifecycle_drive'), '/bridge_node',
                                'configure', 'activate', '--timeout', '90'], env=env,
                               capture_output=True, text=True, timeout=HANG_S)
        assert drive.returncode == 0, (drive.stderr, (tmp_path / 'container.log').read_text())
        assert container.wait(timeout=HANG_S) == 0, (tmp_path / 'container.log').read_text()
    finally:
        for proc in (container, ecu):
            if proc is not None and proc.poll() is None:
                proc.kill()
                proc.wait()
        for f in logs.values():
            f.close()
    meta = read_summary(record)['metadata'][RECORDER_METADATA]
    assert meta['missing'] == '0', meta
    summary = read_summary(record)
    counts = {topic: entry['count'] for topic, entry in summary['topics'].items()}
    # 3 s at 1 kHz on the ECU's clock, every sample recorded with its sensors. In real time
    # a loaded host leaves some samples unanswered (2985 commands for 3001 samples in one
    # CI run): the bridge counts those as stale steps, and the recording holds every message
    # published, so the answers are bounded only.
    states = counts['/damper/state']
    assert states >= 2990 and counts['/sensors/stroke'] == states, counts
    assert 0.5 * states <= counts['/damper/current_command'] <= states, counts
    text = (tmp_path / 'container.log').read_text()
    assert 'Traceback' not in text, text[-3000:]


if __name__ == '__main__':
    pytest.main([__file__])
