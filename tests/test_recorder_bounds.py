# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The recorder's waits and outputs are bounded: a vanished plant, a failing sink, an old file.

Nodes are started by hand (one process each, as ``ros2 run`` would), not by ``run_graph``.
"""
import os
import signal
import subprocess
import time

from graph_support import procs, ros_env, use_short_lease  # noqa: F401 - fixtures
from mr_suspension_control.graph.separate import node_command
from mr_suspension_control.recording.mcap_run import read_summary
import pytest


def _start(procs, tmp_path, name, node, params, env=None):  # noqa: F811 - the fixture's dict
    log = tmp_path / f'{name}.log'
    with open(log, 'w') as out:
        procs[name] = subprocess.Popen(node_command(node, params), stdout=out,
                                       stderr=subprocess.STDOUT, env=env or dict(os.environ))
    return log


def test_recorder_ends_when_the_plant_vanishes_without_a_report(tmp_path, ros_env,  # noqa
                                                                procs, monkeypatch):  # noqa: F811
    use_short_lease(tmp_path, monkeypatch)  # the killed plant leaves the graph in ~2 s
    record = tmp_path / 'run' / 'run.mcap'
    timeout_s = 2.0
    rec_log = _start(procs, tmp_path, 'recorder', 'recorder_node', {
        'output': str(record), 'stop_on_complete': True, 'complete_timeout_s': timeout_s})
    plant_log = _start(procs, tmp_path, 'plant', 'plant_node', {
        'mode': 'realtime', 'loop_rate_hz': 200.0, 'duration_s': 600.0, 'min_subscribers': 1,
        'settle_s': 0.2})
    deadline = time.monotonic() + 60
    while 'peers matched' not in plant_log.read_text(errors='replace'):
        assert procs['plant'].poll() is None, plant_log.read_text()
        assert time.monotonic() < deadline, 'the plant did not start'
        time.sleep(0.1)
    time.sleep(1.0)  # some data recorded
    procs['plant'].send_signal(signal.SIGKILL)  # no final report can come now
    procs['plant'].wait(10)
    killed = time.monotonic()
    # Bounded: lease (2 s) + complete_timeout_s (2 s) + polling, not 300 s nor forever.
    code = procs['recorder'].wait(30)
    waited = time.monotonic() - killed
    log = rec_log.read_text(errors='replace')
    assert code == 1, log
    assert timeout_s < waited < 20.0, log
    assert 'left the graph' in log and 'missing is unknown' in log
    summary = read_summary(record)  # finished, readable
    counts = summary['metadata']['mrsus_recorder']
    assert counts['missing'] == 'unknown'  # never a 0 it cannot know
    assert int(counts['received']) == int(counts['written']) > 100
    assert (record.parent / 'metadata.yaml').is_file()


def test_recorder_stops_on_a_failing_sink_with_throttled_errors(tmp_path, ros_env, procs):  # noqa
    if not os.access('/dev/full', os.W_OK):
        pytest.skip('no writable /dev/full here')
    # /dev/full takes the open and fails every write with ENOSPC: a disk that filled up.
    log = _start(procs, tmp_path, 'recorder', 'recorder_node', {
        'output': '/dev/full', 'overwrite': True, 'bag_metadata': False,
        'flush_period_s': 0.02, 'io_give_up_s': 1.5})
    started = time.monotonic()
    code = procs['recorder'].wait(30)
    text = log.read_text(errors='replace')
    assert code == 1, text
    assert 1.5 <= time.monotonic() - started < 25, text
    # 1.5 s of failures every 20 ms: about 75, of which at most one line a second is printed.
    reported = text.count('flush failed')
    assert 1 <= reported <= 3, text
    assert 'more failures since the last report' in text or reported == 1
    assert 'writing has failed for 1.5 s' in text and 'stopping' in text


def test_recorder_never_overwrites_unasked(tmp_path, ros_env, procs):  # noqa: F811
    old = tmp_path / 'old.mcap'
    old.write_bytes(b'an earlier recording')
    log = _start(procs, tmp_path, 'recorder', 'recorder_node', {'output': str(old)})
    assert procs['recorder'].wait(30) == 2
    text = log.read_text(errors='replace')
    assert 'old.mcap exists; pass -p overwrite:=true' in text and 'Traceback' not in text
    assert old.read_bytes() == b'an earlier recording'
    # Another bag's metadata.yaml in the folder: refused too (it would be replaced).
    (tmp_path / 'metadata.yaml').write_text('rosbag2_bagfile_information: {}\n')
    log = _start(procs, tmp_path, 'recorder2', 'recorder_node',
                 {'output': str(tmp_path / 'new.mcap')})
    assert procs['recorder2'].wait(30) == 2
    assert 'keep one recording per folder' in log.read_text(errors='replace')
    assert not (tmp_path / 'new.mcap').exists()


def test_wait_for_publishers_must_name_recorded_topics(tmp_path, ros_env):  # noqa: F811
    from mr_common.params import NodeParameterError
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from mr_suspension_control.nodes.recorder_node import RecorderNode

    ctx = Context()
    rclpy.init(context=ctx)
    try:
        with pytest.raises(NodeParameterError, match="'wait_for_publishers'"):
            RecorderNode(context=ctx, parameter_overrides=[
                Parameter('output', value=str(tmp_path / 'r' / 'r.mcap')),
                Parameter('wait_for_publishers', value=['front_left/damper/state'])])
    finally:
        rclpy.try_shutdown(context=ctx)
