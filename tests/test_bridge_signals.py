# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The bridge's graph stops promptly on a signal in each layout, leaving no child behind.

``run_graph --plant bridge``: the bridge as a process of its own, and the bridge in one
container with controller and inverse (the layout that once never exited on a slow
host). SIGTERM mid-run: run_graph exits 128 + 15, every child is gone, the recording
reads back. Wall-clock limits are hang bounds only.
"""
import os
import signal
import subprocess
import time

from graph_support import ros_env, shm_clean  # noqa: F401 - fixtures
from mr_suspension_control.recording.mcap_run import read_summary
import pytest
from test_signals import _alive, _children


@pytest.mark.parametrize('layout, log_name', [
    ('separate', 'passive_bridge_node.log'), ('compose3', 'passive_container.log')])
def test_a_signal_stops_the_bridge_graph_in_each_layout(layout, log_name, tmp_path,
                                                        ros_env):  # noqa: F811
    out = tmp_path / 'run'
    extra = (['--compose', 'bridge_node,controller_node,inverse_node']
             if layout == 'compose3' else [])
    proc = subprocess.Popen(['run_graph', '--plant', 'bridge', '--mode', 'realtime',
                             '--laws', 'passive', '--duration', '600', '--out', str(out),
                             *extra], stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            text=True, env=dict(os.environ))
    kids = []
    try:
        log = out / 'logs' / log_name
        deadline = time.monotonic() + 120
        while not (log.is_file() and 'peers matched' in log.read_text()):
            assert proc.poll() is None, proc.stdout.read()
            assert time.monotonic() < deadline, 'the graph did not start'
            time.sleep(0.2)
        time.sleep(1.0)
        kids = _children(proc.pid)
        assert len(kids) >= 3  # recorder, the ECU, the bridge (in a container or not)
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(60) == 128 + signal.SIGTERM, proc.stdout.read()
        deadline = time.monotonic() + 20
        while any(_alive(k) for k in kids) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not [k for k in kids if _alive(k)], 'a child of run_graph outlived it'
        summary = read_summary(out / 'passive' / 'passive.mcap')
        assert summary['topics']['/body/velocity']['count'] > 100
    finally:
        for pid in [proc.pid, *kids]:
            try:
                os.kill(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        proc.wait(10)
        shm_clean()
