# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Progress of a long job: a tqdm bar on a terminal, one line per stage and tenth in a log.

Every long command (``tune_gwo``, ``run_study``, ...) says what it does, how far it is and
the time left. On a terminal (``stream.isatty()``) that is a tqdm bar; anywhere else (a log
file, CI) a line ``PROG: WHAT: DONE/TOTAL UNIT (PCT %), ELAPSED s, about LEFT s left``
at each new stage, each tenth of the work and at the end, at most one every
``min_interval_s`` between tenths; ``--no-progress`` (:func:`add_argument`) silences both.
Updates may come from other threads (a Dask future's callback): they are serialised.
"""
from __future__ import annotations

import argparse
import os
import sys
import threading
import time
from typing import Any, IO

__all__ = ['Progress', 'add_argument']


def add_argument(parser: argparse.ArgumentParser) -> None:
    """Add ``--no-progress`` (read it as ``args.no_progress``)."""
    parser.add_argument('--no-progress', action='store_true',
                        help='no progress bar on a terminal nor progress lines in a log')


def _seconds(value: float) -> str:
    return f'{value:.0f} s' if value < 120 else f'{value / 60:.1f} min'


class Progress:
    """
    The progress of one job of ``total`` units (``total`` may grow, :meth:`add_total`).

    Parameters
    ----------
    prog : str
        The command (the lines begin with it).
    what : str
        What is being done; :meth:`stage` changes it.
    total : int
        Units of work known so far.
    unit : str
        Their name (``iterations``, ``cells``).
    enabled : bool
        False: nothing is shown.
    stream : text stream, optional
        Where to write (standard error by default).
    min_interval_s : float
        Least time between two tenth lines in a log.

    """

    def __init__(self, prog: str, what: str, total: int = 0, unit: str = 'steps',
                 enabled: bool = True, stream: IO[str] | None = None,
                 min_interval_s: float = 5.0) -> None:
        self.prog, self.what, self.unit = prog, what, unit
        self.total, self.done = int(total), 0
        self.enabled = bool(enabled)
        self.stream = sys.stderr if stream is None else stream
        self.min_interval_s = float(min_interval_s)
        self._lock = threading.Lock()
        self._start = time.monotonic()
        self._last_line = -float('inf')
        self._last_tenth = 0
        self.note = ''
        self._bar: Any = None
        if self.enabled and _is_terminal(self.stream):
            from tqdm import tqdm  # the optional dependency of the terminal view
            # A terminal that reports no size (a fresh pseudo-terminal) gets no bar at all
            # from tqdm (0 rows): 80 x 24 then.
            width = ({'dynamic_ncols': True} if _columns(self.stream) > 0
                     else {'ncols': 80, 'nrows': 24})
            self._bar = tqdm(total=self.total or None, desc=f'{prog}: {what}', unit=f' {unit}',
                             file=self.stream, **width)
        elif self.enabled:
            self._line()

    # -- reporting -------------------------------------------------------------------------
    def text(self) -> str:
        """Return the log line of the progress now."""
        elapsed = time.monotonic() - self._start
        line = f'{self.prog}: {self.what}: {self.done}'
        if self.total:
            share = self.done / self.total
            line += f'/{self.total} {self.unit} ({100 * share:.0f} %), {_seconds(elapsed)}'
            if 0 < self.done < self.total:
                line += f', about {_seconds(elapsed * (1 - share) / share)} left'
        else:
            line += f' {self.unit}, {_seconds(elapsed)}'
        return line + (f'; {self.note}' if self.note else '')

    def _line(self) -> None:
        self._last_line = time.monotonic()
        print(self.text(), file=self.stream, flush=True)

    # -- updates ---------------------------------------------------------------------------
    def add_total(self, n: int = 1) -> None:
        """More work became known."""
        with self._lock:
            self.total += int(n)
            if self._bar is not None:
                self._bar.total = self.total
                self._bar.refresh()

    def update(self, n: int = 1, note: str = '') -> None:
        """``n`` more units are done; ``note`` (the best fitness so far, ...) is shown too."""
        if not self.enabled:
            self.done += int(n)
            return
        with self._lock:
            self.done += int(n)
            if note:
                self.note = note
            if self._bar is not None:
                self._bar.update(int(n))
                if note:
                    self._bar.set_postfix_str(note, refresh=False)
                return
            tenth = int(10 * self.done / self.total) if self.total else 0
            if (tenth > self._last_tenth and 0 < self.done < self.total
                    and time.monotonic() - self._last_line >= self.min_interval_s):
                self._last_tenth = tenth
                self._line()

    def stage(self, what: str) -> None:
        """Begin a new stage, named by ``what``: a line in a log, the bar's label on a terminal."""
        with self._lock:
            self.what = what
            if not self.enabled:
                return
            if self._bar is not None:
                self._bar.set_description_str(f'{self.prog}: {what}')
            else:
                self._line()

    def close(self) -> None:
        """End: the bar closes, a log gets its final line."""
        with self._lock:
            if self._bar is not None:
                self._bar.close()
                self._bar = None
            elif self.enabled:
                self._line()
            self.enabled = False

    def __enter__(self) -> 'Progress':
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _columns(stream: Any) -> int:
    try:
        return os.get_terminal_size(stream.fileno()).columns
    except (AttributeError, OSError, ValueError):
        return 0


def _is_terminal(stream: Any) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):
        return False
