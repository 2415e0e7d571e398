# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The node processes of one graph run: started with a log each, watched, stopped.

One definition for every ``run_graph`` form that runs one process per node
(the quarter car, the bridge with its virtual ECU, the full vehicle):

* each process gets its own log file ``<log_dir>/<prefix>_<key>.log`` and is
  asked to receive SIGTERM when the runner dies, even by SIGKILL
  (``PR_SET_PDEATHSIG``), so no node outlives an interrupted run;
* :meth:`NodeProcesses.wait` returns once the awaited processes (the plant,
  the recorder) have ended; any other process that ends meanwhile, or an awaited
  one that fails, raises RuntimeError with the tail of its log;
* :meth:`NodeProcesses.finish` ends the others with SIGINT (then SIGTERM, then
  SIGKILL) and checks every exit status; leaving the ``with`` block stops whatever
  still runs.
"""
from __future__ import annotations

import os
from pathlib import Path
import signal
import subprocess
import time
from typing import Any, Callable, Iterable, Mapping

__all__ = ['NodeProcesses', 'stop_process', 'log_tail', 'die_with_parent']


def _load_libc() -> Any:
    import ctypes
    try:
        return ctypes.CDLL('libc.so.6', use_errno=True)
    except OSError:
        return None  # not Linux: the children then only stop on the runner's own signals


#: Loaded here, in the parent: a dlopen in the child between fork and exec can deadlock on
#: the loader's lock when another thread of the parent held it at the fork.
_LIBC = _load_libc()


def die_with_parent(parent_pid: int | None = None) -> None:  # pragma: no cover - in the child
    """
    Ask Linux to send SIGTERM to this child when its parent dies, even by SIGKILL.

    Runs between fork and exec. With ``parent_pid``, a parent that died before the request
    took effect is caught too: the child then ends itself.
    """
    if _LIBC is not None:
        _LIBC.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        if parent_pid is not None and os.getppid() != parent_pid:
            os.kill(os.getpid(), signal.SIGTERM)


def stop_process(proc: subprocess.Popen, timeout_s: float) -> int:
    """End ``proc`` with SIGINT, after ``timeout_s`` SIGTERM, 5 s later SIGKILL; its status."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout_s)
        except subprocess.TimeoutExpired:
            proc.terminate()
            try:
                proc.wait(5.0)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    return proc.returncode


def log_tail(path: Path, lines: int = 15) -> str:
    """Return the last ``lines`` lines of a log file (empty if it cannot be read)."""
    try:
        return '\n'.join(path.read_text(errors='replace').splitlines()[-lines:])
    except OSError:
        return ''


class NodeProcesses:
    """
    The processes of one run, keyed by name (``controller_node``, ``front_left/inverse_node``).

    Parameters
    ----------
    log_dir : Path
        Folder of the log files (made if missing).
    prefix : str
        First part of each log file's name (the law).
    env : mapping
        Environment of every process (the run's ROS domain, discovery range).

    """

    def __init__(self, log_dir: Path, prefix: str, env: Mapping[str, str]) -> None:
        self.log_dir = Path(log_dir)
        self.prefix = prefix
        self.env = dict(env)
        self.procs: dict[str, subprocess.Popen] = {}
        self.logs: dict[str, Path] = {}
        self.log_dir.mkdir(parents=True, exist_ok=True)

    def __enter__(self) -> 'NodeProcesses':
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def start(self, key: str, cmd: list[str]) -> subprocess.Popen:
        """Start ``cmd`` as process ``key``, its output in its log file."""
        self.logs[key] = self.log_dir / f'{self.prefix}_{key.replace("/", "_")}.log'
        parent = os.getpid()
        with open(self.logs[key], 'w') as out:
            self.procs[key] = subprocess.Popen(cmd, env=self.env, stdout=out,
                                               stderr=subprocess.STDOUT,
                                               preexec_fn=lambda: die_with_parent(parent))
        return self.procs[key]

    def tail(self, key: str, lines: int = 15) -> str:
        """Return the last lines of process ``key``'s log."""
        return log_tail(self.logs[key], lines)

    def wait(self, waited: Iterable[str], timeout_s: float, tolerate: Iterable[str] = (),
             until: Callable[[], bool] | None = None) -> None:
        """
        Return once every process in ``waited`` has ended (or ``until()`` is true).

        Raises RuntimeError when one of them fails, when any other process ends
        first (the nodes in ``tolerate`` may end, with any status), or after
        ``timeout_s`` (with the first awaited process's log).
        """
        waited = [k for k in waited if k in self.procs]
        tolerate = set(tolerate)
        deadline = time.monotonic() + timeout_s
        while any(self.procs[k].poll() is None for k in waited):
            if until is not None and until():
                return
            for key, proc in self.procs.items():
                code = proc.poll()
                if code is not None and key not in tolerate and (code != 0
                                                                 or key not in waited):
                    raise RuntimeError(f'{key} exited with status {code}:\n{self.tail(key)}')
            if time.monotonic() > deadline:
                raise RuntimeError(f'timed out after {timeout_s:g} s; {waited[0]} log:\n'
                                   f'{self.tail(waited[0])}')
            time.sleep(0.05)

    def stop(self, keys: Iterable[str] | None = None, timeout_s: float = 10.0
             ) -> dict[str, int]:
        """Stop the processes ``keys`` (default: all) in turn; their exit statuses."""
        keys = list(self.procs) if keys is None else [k for k in keys if k in self.procs]
        return {key: stop_process(self.procs[key], timeout_s) for key in keys}

    def check(self, codes: Mapping[str, int], tolerate: Iterable[str] = ()) -> None:
        """Raise RuntimeError naming every process of ``codes`` that failed (not tolerated)."""
        tolerate = set(tolerate)
        bad = {k: code for k, code in codes.items() if code != 0 and k not in tolerate}
        if bad:
            raise RuntimeError('processes failed: ' + ', '.join(
                f'{k} (status {code}):\n{self.tail(k)}' for k, code in bad.items()))

    def finish(self, waited: Iterable[str], tolerate: Iterable[str] = ()) -> dict[str, int]:
        """
        End a run whose ``waited`` processes have ended: stop the others, check every status.

        Returns every process's exit status; raises RuntimeError (see :meth:`check`) for one
        that failed and is not in ``tolerate``.
        """
        waited = list(waited)
        codes = self.stop([key for key in self.procs if key not in waited])
        codes.update({key: self.procs[key].returncode for key in waited if key in self.procs})
        self.check(codes, tolerate)
        return codes

    def close(self) -> None:
        """Stop whatever still runs (5 s each for SIGINT)."""
        for proc in self.procs.values():
            if proc.poll() is None:
                stop_process(proc, 5.0)
