# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The ``nice`` realtime option: read from the command line, applied to every thread, refused."""
from __future__ import annotations

import os
import subprocess
import sys

from mr_common import realtime
import pytest


def test_nice_is_read_and_checked():
    args = ['--ros-args', '-p', 'nice:=-10']
    assert realtime.from_ros_args(args, 'recorder_node').nice == -10
    assert realtime.from_ros_args(['--ros-args'], 'recorder_node').nice == 0
    assert realtime.RealtimeOptions(nice=3).active
    assert not realtime.RealtimeOptions().active
    for bad in ('-21', '20', 'x'):
        with pytest.raises(ValueError, match="'nice'") as err:
            realtime.from_ros_args(['--ros-args', '-p', f'nice:={bad}'], 'n')
        assert '\n' not in str(err.value)


_CHILD = r"""
import os, threading, time
from mr_common import realtime
stop = threading.Event()
before = threading.Thread(target=stop.wait, daemon=True)
before.start()  # made before the option is applied (as an import's pool thread)
level = min(os.getpriority(os.PRIO_PROCESS, 0) + 1, 19)  # a rise: allowed unprivileged
done = realtime.apply(realtime.RealtimeOptions(nice=level))
after = threading.Thread(target=stop.wait, daemon=True)
after.start()
time.sleep(0.05)
tids = [int(t) for t in os.listdir('/proc/self/task')]
print(len(tids), level, sorted({os.getpriority(os.PRIO_PROCESS, t) for t in tids}),
      done.in_effect.get('nice'), done.warnings)
"""


def test_nice_applies_to_every_thread_of_the_process():
    # In a child: the test process keeps its own niceness.
    out = subprocess.run([sys.executable, '-c', _CHILD], capture_output=True, text=True,
                         timeout=60, env=dict(os.environ))
    assert out.returncode == 0, out.stderr
    count, level, levels, in_effect, warnings = out.stdout.split(' ', 4)
    assert int(count) >= 3
    assert levels == f'[{level}]'  # main, the thread from before and the one from after
    assert in_effect == level and warnings.strip() == '[]'


def test_a_refused_nice_is_one_warning_and_the_process_runs_on(monkeypatch):
    def refuse(which, who, value):
        raise PermissionError(13, 'Permission denied')
    monkeypatch.setattr(os, 'setpriority', refuse)
    done = realtime.apply(realtime.RealtimeOptions(nice=-10))
    assert 'nice' not in done.in_effect
    assert done.report()['rt_nice'] == 'off'
    assert len(done.warnings) == 1
    assert 'nice -10 refused' in done.warnings[0] and 'ulimit -e' in done.warnings[0]
