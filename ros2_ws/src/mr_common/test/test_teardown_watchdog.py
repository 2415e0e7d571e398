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


def test_a_signal_while_the_nodes_finish_cannot_cut_their_last_write(tmp_path):
    # The nodes' finish() writes its file while two more SIGTERMs arrive (the signal every
    # node of a graph gets at once when run_graph is killed, and one more): the write is
    # completed and the status is the run's, not a KeyboardInterrupt halfway through.
    out = tmp_path / 'finished.txt'
    code = textwrap.dedent(f"""
        import os, signal, sys, time
        from pathlib import Path
        from rclpy.node import Node
        from rclpy.task import Future
        from mr_common.runner import run_node

        class Finisher(Node):
            def __init__(self, context):
                super().__init__('finisher', context=context)
                self.done = Future()
                self.exit_code = 0
                self.create_timer(0.05, lambda: self.done.done() or self.done.set_result(0))

            def finish(self):
                for _ in range(2):
                    os.kill(os.getpid(), signal.SIGTERM)
                    time.sleep(0.2)
                Path({str(out)!r}).write_text('complete')

        sys.exit(run_node('finisher', lambda context: Finisher(context), ['finisher']))
    """)
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert out.read_text() == 'complete'
