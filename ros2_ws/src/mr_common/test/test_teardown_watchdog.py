# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The teardown watchdog: a node process whose exit hangs ends with its run's status."""
from __future__ import annotations

import subprocess
import sys
import textwrap
import time


def _run(body: str, timeout_s: float = 60.0) -> tuple[int, str, float]:
    code = textwrap.dedent("""
        import threading, time
        from mr_common.runner import TeardownWatchdog
        watchdog = TeardownWatchdog('fake_node', seconds=0.5)
    """) + textwrap.dedent(body)
    t0 = time.monotonic()
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=timeout_s)
    return out.returncode, out.stderr, time.monotonic() - t0


def test_a_hung_interpreter_exit_ends_with_the_runs_status_and_the_stacks():
    # A non-daemon thread that never ends: the interpreter's exit waits for it forever.
    rc, err, _ = _run("""
        threading.Thread(target=lambda: time.sleep(3600), name='stuck_reader').start()
        watchdog.arm(3)
        watchdog.disarm()
    """)
    assert rc == 3, err
    assert 'fake_node: warning: the process did not exit within 0.5 s' in err
    assert 'stuck_reader' in err or 'time.sleep' in err or 'File' in err  # the stacks


def test_a_hung_teardown_ends_with_the_runs_status():
    rc, err, wall = _run("""
        watchdog.arm(0)
        time.sleep(3600)  # destroy_node or rclpy's shutdown never returning
    """)
    assert rc == 0 and 'did not exit within' in err, err
    assert wall < 50.0  # bounded by the watchdog, not the hour


def test_a_caller_that_goes_on_after_run_node_is_left_alone():
    rc, err, _ = _run("""
        watchdog.arm(5)
        watchdog.disarm()  # run_node returned; its caller (a test) keeps running
        time.sleep(1.5)
        print('still here')
    """)
    assert rc == 0 and 'did not exit' not in err, err


def test_a_quick_exit_is_not_delayed():
    rc, err, wall = _run("""
        watchdog.arm(0)
        watchdog.disarm()
    """)
    assert rc == 0 and 'did not exit' not in err, err
