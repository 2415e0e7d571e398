# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Output files and folders: never overwritten unless asked, I/O failures throttled.

Every console script and node that writes a file checks its outputs before
it does any work: :func:`check_output_file` refuses an existing file and
:func:`check_output_dir` a folder that already holds one of the files the
command is about to write, unless the user said so (``--force`` on a command
line, ``overwrite:=true`` for a node). The refusal is an
:class:`OutputExists` (a ``ValueError``), so the command's usual one-line
error path, exit 2, reports it. Nothing here imports ROS.

:class:`FailureThrottle` is for a sink that fails while a node runs (a full
disk, a removed folder): it lets one line per ``period_s`` through, counts the
rest, and says when the failures have gone on long enough that the node
should stop with a clear status instead of printing the same error forever.
"""
from __future__ import annotations

from pathlib import Path
import time
from typing import Iterable

__all__ = ['OutputExists', 'check_output_file', 'check_output_dir', 'FailureThrottle']


class OutputExists(ValueError):
    """An output exists and the user did not ask to overwrite it."""


def check_output_file(path: str | Path, overwrite: bool, how: str = '--force') -> Path:
    """
    Return ``path`` if a file may be written there.

    Parameters
    ----------
    path : str or Path
        The file to write.
    overwrite : bool
        The user asked to replace an existing file.
    how : str
        How the user says so (``--force``, ``overwrite:=true``), quoted in the error.

    Raises
    ------
    OutputExists
        ``path`` exists and ``overwrite`` is false.
    ValueError
        ``path`` is a folder, or its parent is not a folder.

    """
    path = Path(path).expanduser()
    if path.is_dir():
        raise ValueError(f'{path} is a folder; give a file name')
    if path.exists() and not overwrite:
        raise OutputExists(f'{path} exists; pass {how} to overwrite it or choose another name')
    parent = path.parent
    if parent.exists() and not parent.is_dir():
        raise ValueError(f'{parent} is not a folder, so {path.name} cannot be written in it')
    return path


def check_output_dir(path: str | Path, overwrite: bool, products: Iterable[str],
                     how: str = '--force') -> Path:
    """
    Return folder ``path`` if the command's ``products`` may be written in it.

    A folder that exists is fine as long as none of ``products`` (file names or
    glob patterns relative to the folder) is in it; the command does not own the
    rest of the folder, so nothing else is looked at or removed.

    Raises
    ------
    OutputExists
        One of ``products`` exists and ``overwrite`` is false (the first three are named).
    ValueError
        ``path`` exists and is not a folder.

    """
    path = Path(path).expanduser()
    if path.exists() and not path.is_dir():
        raise ValueError(f'{path} exists and is not a folder; give a folder')
    if overwrite or not path.is_dir():
        return path
    found = sorted({str(hit.relative_to(path)) for pattern in products
                    for hit in path.glob(pattern)})
    if found:
        shown = ', '.join(found[:3]) + (f' and {len(found) - 3} more' if len(found) > 3 else '')
        raise OutputExists(f'{path} already holds {shown}; pass {how} to overwrite or choose '
                           'another folder')
    return path


class FailureThrottle:
    """
    Throttled reporting of a repeating failure, and when to give up.

    Parameters
    ----------
    period_s : float
        At most one reported line per this many seconds (s).
    give_up_s : float
        Failing without a single success for this long (s) means the sink is gone:
        :meth:`failed` then returns ``'give_up'``.
    clock : callable
        Monotonic time in seconds (injectable for tests).

    """

    def __init__(self, period_s: float = 1.0, give_up_s: float = 5.0,
                 clock=time.monotonic) -> None:
        self.period_s = float(period_s)
        self.give_up_s = float(give_up_s)
        self._clock = clock
        self.failures = 0          #: every failure so far
        self.suppressed = 0        #: failures not reported since the last reported one
        self._first_s: float | None = None  # start of the current run of failures
        self._last_report_s = -float('inf')

    def ok(self) -> None:
        """Count a success: the current run of failures is over."""
        self._first_s = None

    def failed(self) -> str:
        """
        Count one failure; return ``'report'``, ``'quiet'`` or ``'give_up'``.

        ``'report'``: print a line now (mention :attr:`suppressed`, then it is reset).
        ``'quiet'``: counted only. ``'give_up'``: failures without a success have lasted
        ``give_up_s``; end with a clear status.
        """
        now = self._clock()
        self.failures += 1
        if self._first_s is None:
            self._first_s = now
        if now - self._first_s >= self.give_up_s:
            return 'give_up'
        if now - self._last_report_s >= self.period_s:
            self._last_report_s = now
            return 'report'
        self.suppressed += 1
        return 'quiet'

    def take_suppressed(self) -> int:
        """Failures not reported since the last report; resets the count."""
        n, self.suppressed = self.suppressed, 0
        return n
