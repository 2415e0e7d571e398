# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Progress of the long jobs: a bar on a pseudo-terminal, lines in a log, --no-progress.

``tune_gwo`` runs for real on a pseudo-terminal; ``run_study``'s Dask engine is wired to
the same :class:`~mr_common.progress.Progress` (checked with a stand-in client, so no
cluster starts).
"""
from concurrent.futures import Future
import io
import os
import subprocess
import time

from mr_common.progress import Progress
from mr_suspension_control.study.pipeline import _Engine


def _on_pty(argv, timeout_s=300):
    """Run ``argv`` with stdout and stderr on a pseudo-terminal; return what it wrote."""
    master, slave = os.openpty()
    proc = subprocess.Popen(argv, stdout=slave, stderr=slave, stdin=subprocess.DEVNULL)
    os.close(slave)
    chunks, deadline = [], time.monotonic() + timeout_s  # a hang bound only
    while time.monotonic() < deadline:
        try:
            data = os.read(master, 4096)
        except OSError:  # the child closed the terminal
            break
        if not data:
            break
        chunks.append(data)
    os.close(master)
    assert proc.wait(30) == 0, b''.join(chunks).decode(errors='replace')
    return b''.join(chunks).decode(errors='replace')


_TUNE = ['tune_gwo', '--law', 'fuzzy', '--population', '4', '--iterations', '2',
         '--duration', '0.6', '--settle', '0.1', '--tune-seeds', '0']


def test_tune_gwo_shows_a_bar_on_a_terminal_and_none_with_no_progress():
    shown = _on_pty(_TUNE)
    # tqdm's bar: what it does, how far (2/2), the rate and the time left ('<').
    assert 'tune_gwo: GWO fuzzy' in shown and '2/2' in shown and '<' in shown, shown
    assert 'best' in shown
    quiet = _on_pty(_TUNE + ['--no-progress'])
    assert 'GWO fuzzy' not in quiet and 'best fitness' in quiet, quiet


def test_a_log_gets_one_line_per_stage_and_tenth_with_the_time_left():
    log = io.StringIO()
    with Progress('job', 'first stage', 20, 'cells', stream=log, min_interval_s=0.0) as shown:
        for _ in range(10):
            shown.update(1, 'note')
        shown.stage('second stage')
        for _ in range(10):
            shown.update(1)
    lines = log.getvalue().splitlines()
    assert lines[0] == 'job: first stage: 0/20 cells (0 %), 0 s'
    assert any(line.startswith('job: first stage: 2/20 cells (10 %)') and 'left' in line
               for line in lines), lines
    assert 'job: second stage: 10/20 cells (50 %)' in log.getvalue()
    assert lines[-1].startswith('job: second stage: 20/20 cells (100 %)')
    assert len(lines) <= 2 + 10 + 1  # start, a tenth at most each, stage, end
    silent = io.StringIO()
    with Progress('job', 'x', 5, stream=silent, enabled=False) as shown:
        shown.update(5)
    assert silent.getvalue() == '' and shown.done == 5


class _InlineClient:
    """A stand-in Dask client: runs each cell at once."""

    def submit(self, fn, *args, pure, key):
        future = Future()
        future.set_result(fn(*args))
        return future


def test_run_study_counts_each_cell_it_submits_and_finishes():
    engine = _Engine.__new__(_Engine)
    engine.client = _InlineClient()
    log = io.StringIO()
    engine.progress = Progress('run_study', 'cells', 0, 'cells', stream=log, min_interval_s=0)
    for i in range(4):
        assert engine.submit(abs, -i).result() == i
    engine.progress.close()
    assert engine.progress.total == engine.progress.done == 4
    assert 'run_study: cells: 4/4 cells (100 %)' in log.getvalue()
    assert 'abs done' in log.getvalue()
