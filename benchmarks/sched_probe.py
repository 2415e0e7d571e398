# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
What ran while a loop stalled: the scheduler's counters of every thread, sampled.

:class:`SchedProbe` (a thread of the benchmark) reads ``/proc/<pid>/task/<tid>/schedstat``
(ns on a CPU, ns waiting on a run queue, since the thread began) of every thread of the
benchmark's child processes (the graph's nodes and the CPU burners) every ``period_s``.
:func:`stall_cause` takes the samples around a stall (a window on ``CLOCK_MONOTONIC``,
the clock of the loop's step times) and says which threads ran in it and which waited
for a CPU, and the host's steal time then: the difference between "the loop waited while a
burner ran" (the scheduler), "the recorder ran" (the graph's own work), "everyone waited"
(the hypervisor gave the CPUs to another guest) and "nothing ran and nobody waited" (a
blocked read). Linux only; elsewhere the probe records nothing.
"""
from __future__ import annotations

from collections import deque
import os
import threading
import time
from typing import Any

from bench_graph import _children, _TICK_S, is_burner

__all__ = ['SchedProbe', 'stall_cause']


def _process_label(pid: int) -> str:
    try:
        with open(f'/proc/{pid}/cmdline', 'rb') as f:
            words = [w.decode(errors='replace') for w in f.read().split(b'\0') if w]
    except OSError:
        return f'pid {pid}'
    if is_burner(words):
        return f'burner {pid}'
    for word in words[1:3]:  # python SCRIPT: the script's name
        if not word.startswith('-'):
            return os.path.basename(word)
    return os.path.basename(words[0]) if words else f'pid {pid}'


def _thread_label(pid: int, tid: int) -> str:
    if tid == pid:
        return 'main'
    try:
        with open(f'/proc/{pid}/task/{tid}/comm') as f:
            comm = f.read().strip()
    except OSError:
        comm = ''
    # Python threads keep the process's name: tell them apart by tid
    return f'tid {tid}' if not comm or comm in _process_label(pid) else comm


class SchedProbe(threading.Thread):
    """
    Sample the run and wait times of every thread of this process's children.

    Parameters
    ----------
    period_s : float
        Between samples (s); a busy host spaces them more (the counters are cumulative: a
        late sample loses resolution, not time). Reading every thread's file takes a
        while, so a sample has a start and an end time, and a window is widened to both.

    """

    def __init__(self, period_s: float = 0.025) -> None:
        super().__init__(daemon=True)
        self.period_s = period_s
        #: (monotonic ns at the start, at the end, {tid: (pid, run ns, wait ns)}, the host's
        #: steal time in ms: what the hypervisor gave other guests of this machine's CPUs)
        self.samples: deque[tuple[int, int, dict[int, tuple[int, int, int]], float]] = deque()
        self.cpu_s = 0.0  #: the probe's own CPU time (s): what it took from the graph
        self.labels: dict[int, str] = {}
        self.stop = threading.Event()

    def run(self) -> None:
        cpu0 = time.thread_time()
        me, pids, listed = os.getpid(), [], 0.0
        files: dict[int, Any] = {}  # tid -> its schedstat, kept open: a seek, not an open
        try:
            while not self.stop.is_set():
                if time.monotonic() - listed > 0.5:
                    pids, listed = _children(me), time.monotonic()
                    self._open_new(pids, files)
                now = time.monotonic_ns()
                sample: dict[int, tuple[int, int, int]] = {}
                for tid, (pid, f) in list(files.items()):
                    try:
                        f.seek(0)
                        run_ns, wait_ns = (int(x) for x in f.read().split()[:2])
                    except (OSError, ValueError):  # the thread ended
                        f.close()
                        del files[tid]
                        continue
                    sample[tid] = (pid, run_ns, wait_ns)
                self.samples.append((now, time.monotonic_ns(), sample, _steal_ms()))
                self.cpu_s = time.thread_time() - cpu0
                self.stop.wait(self.period_s)
        finally:
            for _, f in files.values():
                f.close()

    def _open_new(self, pids: list[int], files: dict[int, Any]) -> None:
        for pid in pids:
            try:
                tids = [int(t) for t in os.listdir(f'/proc/{pid}/task')]
            except OSError:
                continue
            for tid in tids:
                if tid in files:
                    continue
                try:
                    files[tid] = (pid, open(f'/proc/{pid}/task/{tid}/schedstat'))
                except OSError:
                    continue
                if tid not in self.labels:
                    self.labels[tid] = f'{_process_label(pid)}/{_thread_label(pid, tid)}'




def _steal_ms() -> float:
    """The host's steal time over all CPUs (ms, /proc/stat; NaN where not known)."""
    try:
        with open('/proc/stat') as f:
            fields = f.readline().split()
        return int(fields[8]) * _TICK_S * 1e3
    except (OSError, IndexError, ValueError):
        return float('nan')


def stall_cause(probe: SchedProbe, begin_ns: int, end_ns: int, top: int = 4) -> dict[str, Any]:
    """
    Which threads ran and which waited for a CPU between ``begin_ns`` and ``end_ns``.

    The window is widened to the probe's samples around it (``window_ms``). Returns the
    ``top`` threads by time on a CPU (``ran_ms``) and by time runnable but waiting
    (``waited_ms``), and ``cause``, one line of both; ``{'cause': 'not sampled'}`` when
    the probe has no sample on each side.
    """
    samples = list(probe.samples)
    before = [s for s in samples if s[1] <= begin_ns]  # read whole before the stall
    after = [s for s in samples if s[0] >= end_ns]    # begun after it
    if not before or not after:
        return {'cause': 'not sampled'}
    (t0, _, first, steal0), (_, t1, last, steal1) = before[-1], after[0]
    ran, waited = {}, {}
    for tid, (_, run1, wait1) in last.items():
        _, run0, wait0 = first.get(tid, (0, 0, 0))  # a thread born in the window: from 0
        label = probe.labels.get(tid, f'tid {tid}')
        ran[label] = ran.get(label, 0.0) + (run1 - run0) * 1e-6
        waited[label] = waited.get(label, 0.0) + (wait1 - wait0) * 1e-6

    def largest(d: dict[str, float]) -> dict[str, float]:
        return {k: round(v, 2) for k, v in sorted(d.items(), key=lambda kv: -kv[1])[:top]
                if v >= 0.01}
    ran_top, waited_top = largest(ran), largest(waited)
    window = (t1 - t0) * 1e-6
    text = (f'in the {window:.1f} ms around it ran: '
            + (', '.join(f'{k} {v:.1f}' for k, v in ran_top.items()) or 'nothing sampled')
            + '; waited for a CPU: '
            + (', '.join(f'{k} {v:.1f}' for k, v in waited_top.items()) or 'nobody')
            + f'; the hypervisor took {steal1 - steal0:.0f} (ms)')
    return {'window_ms': round(window, 2), 'ran_ms': ran_top, 'waited_ms': waited_top,
            'steal_ms': round(steal1 - steal0, 1), 'cause': text}
