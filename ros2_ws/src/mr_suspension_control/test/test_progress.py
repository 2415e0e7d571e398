# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Progress of the long jobs: a bar on a pseudo-terminal, lines in a log, --no-progress.

``tune_gwo``, ``train_inverse`` and ``identify_damper`` run for real on a pseudo-terminal on
a tiny budget (``make bench``'s run_all: ``tests/test_bench_progress.py``); ``run_study``'s
Dask engine is wired to the same :class:`~mr_common.progress.Progress` (checked with a
stand-in client, so no cluster starts).
"""
from concurrent.futures import Future
import io
import json
import re
import subprocess

from mr_common.progress import Progress
from mr_common.testing import run_on_terminal as _on_pty
from mr_suspension_control.study.pipeline import _Engine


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


_TRAIN = ['train_inverse', '--epochs', '2', '--duration-s', '0.6', '--class-duration-s', '0.3',
          '--closed-loop-seeds', '1', '--no-plots']


def test_train_inverse_shows_each_phase_and_no_progress_silences_it(tmp_path):
    shown = _on_pty(_TRAIN + ['--out', str(tmp_path / 'w')])
    # Every phase: what it does, how far (n/total) and tqdm's time left ('<').
    for phase, done in (('data: the test runs', r'\d+/\d+'), ('BP network', '2/2'),
                        ('Elman network', '2/2'), ('evaluation: bp in the closed loop', '6/6')):
        assert re.search(f'train_inverse: {phase}:.*{done}.*<', shown), (phase, shown)
    assert 'loss' in shown and '"elman.rms_current_error_A"' in shown  # the note: its loss
    quiet = _on_pty(['train_inverse', '--out', str(tmp_path / 'w'), '--evaluate-only',
                     '--no-plots', '--class-duration-s', '0.3', '--closed-loop-seeds', '1',
                     '--no-progress'])
    assert 'train_inverse:' not in quiet and '"elman.rms_current_error_A"' in quiet, quiet


def test_identify_damper_shows_each_fit_step_and_no_progress_silences_it(tmp_path):
    subprocess.run(['damper_bench_records', '--out', str(tmp_path / 'data'), '--duration-s',
                    '4'], check=True, capture_output=True, timeout=120)
    argv = ['identify_damper', '--data', str(tmp_path / 'data'), '--quick', '--model',
            'spencer', '--out']
    shown = _on_pty(argv + [str(tmp_path / 'a.yaml')])
    for stage in ('spencer: 16 multi-start candidates', 'spencer: refining the best 2 starts',
                  'spencer: the final fit on every sample', 'spencer: held-out scoring'):
        assert f'identify_damper: {stage}:' in shown, (stage, shown)
    assert re.search(r'20/20 \[\d\d:\d\d<00:00', shown), shown
    assert re.search(r'\d+/20 \[\d\d:\d\d<\d\d:\d\d', shown), shown  # the time left
    assert 'wrote spencer to' in shown
    # In a log (not a terminal): one line per stage, with how far and the time left.
    log = subprocess.run(argv + [str(tmp_path / 'c.yaml')], capture_output=True, text=True,
                         timeout=300, check=True).stderr
    assert re.search(r'^identify_damper: spencer: refining the best 2 starts: 16/20 steps '
                     r'\(80 %\), .*left$', log, re.M), log
    assert 'identify_damper: spencer: held-out scoring: 20/20 steps (100 %)' in log, log
    quiet = _on_pty(argv + [str(tmp_path / 'b.yaml'), '--no-progress'])
    assert 'identify_damper:' not in quiet and 'wrote spencer to' in quiet, quiet
    assert json.loads((tmp_path / 'b_report.json').read_text())['families']['spencer']
