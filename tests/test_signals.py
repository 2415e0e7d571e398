# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Signals to run_graph: every child stops (even after SIGKILL) and the recordings read back."""
import os
from pathlib import Path
import signal
import subprocess
import time

from graph_support import ros_env  # noqa: F401 - fixture
from mr_suspension_control.recording.mcap_run import read_summary
import pytest


def _children(pid):
    out = []
    for entry in Path('/proc').iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / 'stat').read_text().rsplit(')', 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def _alive(pid):
    try:
        state = (Path('/proc') / str(pid) / 'stat').read_text().rsplit(')', 1)[1].split()[0]
    except OSError:
        return False
    return state != 'Z'


#: (extra run_graph arguments, plant log, word the plant logs when running, children at
#: least, a recorded topic) of the quarter car and of the full vehicle.
GRAPHS = {
    'quarter': ([], 'passive_plant_node.log', 'peers matched', 3, '/body/velocity'),
    'full': (['--vehicle', 'full'], 'passive_full_vehicle_node.log', 'running', 6,
             '/front_left/body/velocity'),
}


def _as_a_background_job():
    # A shell without job control (a script's `cmd &`, nohup, a CI step) starts a command
    # with SIGINT ignored; run_graph must stop on SIGINT all the same (it once ran on for
    # ever, whatever started the suite decided the outcome).
    signal.signal(signal.SIGINT, signal.SIG_IGN)


@pytest.mark.parametrize('graph, signum', [('quarter', s) for s in (
    signal.SIGTERM, signal.SIGINT, signal.SIGHUP, signal.SIGKILL)] + [('full', signal.SIGTERM)])
def test_a_signal_leaves_no_child_and_readable_recordings(graph, signum, tmp_path,
                                                          ros_env):  # noqa: F811
    extra, log_name, running, at_least, topic = GRAPHS[graph]
    out = tmp_path / 'run'
    proc = subprocess.Popen(['run_graph', *extra, '--mode', 'realtime', '--laws', 'passive',
                             '--duration', '600', '--out', str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=dict(os.environ), preexec_fn=_as_a_background_job)
    kids = []
    try:
        plant_log = out / 'logs' / log_name
        deadline = time.monotonic() + 90
        while not (plant_log.is_file() and running in plant_log.read_text()):
            assert proc.poll() is None, proc.stdout.read()
            assert time.monotonic() < deadline, 'the graph did not start'
            time.sleep(0.2)
        time.sleep(1.5)
        kids = _children(proc.pid)
        assert len(kids) >= at_least  # recorder, controller(s), plant (and the inverse)
        proc.send_signal(signum)
        try:
            # A bound on a hang, far above the slowest exit seen (over 60 s once, at load 10
            # on 2 cores: the children finish and the recorder writes one after the other).
            code = proc.wait(180)
        except subprocess.TimeoutExpired:
            proc.kill()
            pytest.fail(f'run_graph still running 180 s after signal {signum}:\n'
                        f'{proc.communicate(timeout=30)[0][-4000:]}')
        if signum == signal.SIGKILL:
            assert code == -signal.SIGKILL
        else:
            assert code == 128 + signum, proc.stdout.read()
        deadline = time.monotonic() + 20
        while any(_alive(k) for k in kids) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert not [k for k in kids if _alive(k)], 'a child of run_graph outlived it'
        summary = read_summary(out / 'passive' / 'passive.mcap')  # the recorder finished it
        assert summary['topics'][topic]['count'] > 100
    finally:
        for pid in [proc.pid, *kids]:
            try:
                os.kill(pid, signal.SIGKILL)
            except (ProcessLookupError, PermissionError):
                pass
        proc.wait(10)
