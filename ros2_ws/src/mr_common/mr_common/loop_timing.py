# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The loop's scheduler, free of ROS: what a plant or a hardware bridge decides each sample.

Two ways to run the loop, one object each, both counting into :class:`LoopStats`:

:class:`RealtimeHold`
    A steady tick steps the plant every dt. Between ticks the newest valid
    command is held (zero-order hold). A command is *fresh* if it answers
    the sample published at the previous tick; a step taken with anything
    else is *stale*. With no valid command for ``timeout_ns`` the fail-safe
    current is applied and the step counts as a *fallback* (and stale).
:class:`LockstepGate`
    Sample k goes out; the step waits for the command that answers k. If
    none comes within half of ``timeout_ns`` the caller resends sample k
    once; at ``timeout_ns`` it steps with the fail-safe current (a fallback),
    so the loop never hangs.

Both measure the round trip (sample published -> its answer received) and
count commands that answer no awaited sample (*late*). Every time is an
integer of nanoseconds from a steady clock the caller passes in
(``time.monotonic_ns()`` in the nodes, anything in a test), so the logic is
deterministic and testable without a ROS graph.

=================  ==========================================================  ====
counter            meaning                                                     unit
=================  ==========================================================  ====
steps              plant steps taken                                           --
stale              steps with a command that does not answer the last sample   --
fallback           steps with the fail-safe current (watchdog or timeout)      --
startup_fallback   of those, realtime steps before the first valid command     --
commands           command messages received (valid or not)                    --
dropped            commands refused by the caller (NaN, out of range)          --
late               valid commands that answer no awaited sample                --
resent             lockstep samples published a second time                    --
rtt                round trip of each answered sample                          ns
=================  ==========================================================  ====

Round trips go into a fixed histogram (log-spaced bins 0.1 % wide from 1 us to 100 s), so
a run of any length keeps the same memory; percentiles are read at a bin's upper edge,
never below the true value and at most 0.1 % above it (the maximum is exact).
"""
from __future__ import annotations

from array import array
from collections import deque
import math
from typing import Any

import numpy as np

__all__ = ['LoopStats', 'RealtimeHold', 'LockstepGate', 'LoopHealth', 'StartupGate',
           'RateLimit', 'RESEND', 'FALLBACK', 'START', 'GIVE_UP', 'OK', 'WARN', 'ERROR',
           'LEVEL_NAMES']

#: :meth:`LockstepGate.poll` results.
RESEND, FALLBACK = 'resend', 'fallback'
#: :meth:`StartupGate.poll` results.
START, GIVE_UP = 'start', 'give_up'
#: Levels of ``diagnostic_msgs/DiagnosticStatus`` (OK, WARN, ERROR) and their names.
OK, WARN, ERROR = 0, 1, 2
LEVEL_NAMES = ('OK', 'WARN', 'ERROR')
#: Round-trip histogram: bin 0 holds <= 1 us, bin i (MIN R^(i-1), MIN R^i] ns, the last all
#: beyond 100 s.
_RTT_MIN_NS = 1_000
_RTT_RATIO = 1.001
_RTT_INV_LOG = 1.0 / math.log(_RTT_RATIO)
_RTT_BINS = int(math.ceil(math.log(1e11 / _RTT_MIN_NS) * _RTT_INV_LOG)) + 2
#: Round trips also kept one by one (the first ones), for inspection.
RTT_KEPT = 4096


class LoopStats:
    """
    Counters and round-trip times of one run (see the module table).

    Parameters
    ----------
    capacity : int
        Round trips kept one by one in :attr:`rtt_ns` (at most :data:`RTT_KEPT`); every
        round trip counts in the percentiles whatever this is.

    """

    def __init__(self, capacity: int = RTT_KEPT) -> None:
        self.rtt_ns = np.zeros(min(max(int(capacity), 1), RTT_KEPT), dtype=np.int64)
        self.n_rtt = 0  #: round trips measured
        # array('q'), not NumPy: one increment a sample costs a third of a NumPy item update
        self._rtt_hist = array('q', bytes(8 * _RTT_BINS))
        self._rtt_max_ns = 0
        self._rtt_max_at_ns: int | None = None  #: when the longest round trip ended
        #: the longest interval between two steps (the loop's longest stall) and its end
        self._gap_max_ns = 0
        self._gap_max_at_ns: int | None = None
        self.steps = 0
        self.stale = 0
        self.fallback = 0
        self.startup_fallback = 0
        self.commands = 0
        self.dropped = 0
        self.late = 0
        self.resent = 0
        self.first_tick_ns: int | None = None
        self.last_tick_ns: int | None = None

    def add_rtt(self, ns: int, at_ns: int | None = None) -> None:
        """Count one round trip of ``ns``, ended at ``at_ns`` (the loop's clock) if known."""
        n = self.n_rtt
        if n < self.rtt_ns.size:
            self.rtt_ns[n] = ns
        self.n_rtt = n + 1
        if ns > _RTT_MIN_NS:
            self._rtt_hist[min(int(math.log(ns / _RTT_MIN_NS) * _RTT_INV_LOG) + 1,
                               _RTT_BINS - 1)] += 1
        else:
            self._rtt_hist[0] += 1
        if ns > self._rtt_max_ns:
            self._rtt_max_ns = ns
            self._rtt_max_at_ns = at_ns

    def rtt_percentile_ns(self, q: float) -> float:
        """
        Round trip below which ``q`` percent of them lie (nearest rank), ns; NaN if none.

        Read at the upper edge of its histogram bin and capped at the exact maximum.
        """
        if self.n_rtt == 0:
            return math.nan
        rank = max(1, math.ceil(q / 100.0 * self.n_rtt))
        index = int(np.searchsorted(np.cumsum(self._rtt_hist), rank))
        return float(min(_RTT_MIN_NS * _RTT_RATIO ** index, self._rtt_max_ns))

    def stepped(self, now_ns: int) -> None:
        """Count one plant step taken at ``now_ns``."""
        self.steps += 1
        last = self.last_tick_ns if self.last_tick_ns is not None else self.first_tick_ns
        if last is not None and now_ns - last > self._gap_max_ns:
            self._gap_max_ns = now_ns - last
            self._gap_max_at_ns = now_ns
        self.last_tick_ns = now_ns

    def started(self, now_ns: int) -> None:
        """Time the loop's first step from ``now_ns`` (the achieved rate counts from it)."""
        self.first_tick_ns = now_ns

    def failsafe_step(self) -> None:
        """Count a step taken with the fail-safe current, not an answer: a fallback, stale."""
        self.fallback += 1
        self.stale += 1

    def refused(self) -> None:
        """Count a command that came but cannot be applied (NaN, out of range)."""
        self.commands += 1
        self.dropped += 1

    def as_dict(self) -> dict[str, Any]:
        """Counters, achieved rate (Hz) and round-trip percentiles (ms)."""
        p50, p99 = (self.rtt_percentile_ns(50) * 1e-6, self.rtt_percentile_ns(99) * 1e-6)
        peak = self._rtt_max_ns * 1e-6 if self.n_rtt else math.nan
        span = ((self.last_tick_ns - self.first_tick_ns) * 1e-9
                if self.first_tick_ns is not None and self.last_tick_ns is not None else 0.0)
        return {
            'steps': self.steps,
            'achieved_rate_hz': self.steps / span if span > 0 else math.nan,
            'rtt_p50_ms': p50, 'rtt_p99_ms': p99, 'rtt_max_ms': peak,
            'stale': self.stale,
            'stale_fraction': self.stale / self.steps if self.steps else 0.0,
            'fallback': self.fallback, 'startup_fallback': self.startup_fallback,
            'commands': self.commands, 'dropped': self.dropped,
            'late': self.late, 'resent': self.resent,
            # The longest stall: the longest interval between two steps, and when the worst
            # round trip and that interval ended (s after the first step; NaN: not known).
            'step_gap_max_ms': (self._gap_max_ns * 1e-6 if self._gap_max_at_ns is not None
                                else math.nan),
            'step_gap_max_at_s': self._since_start_s(self._gap_max_at_ns),
            'rtt_max_at_s': self._since_start_s(self._rtt_max_at_ns),
        }

    def _since_start_s(self, ns: int | None) -> float:
        if ns is None or self.first_tick_ns is None:
            return math.nan
        return (ns - self.first_tick_ns) * 1e-9


class RealtimeHold:
    """
    Zero-order hold of the newest valid command, with a watchdog (see the module).

    Parameters
    ----------
    stats : LoopStats
    timeout_ns : int
        No valid command for this long -> the fail-safe current.
    failsafe_current : float
        Current (A) held when commands stop.
    memory : int
        Samples whose publish time is kept to measure round trips.

    """

    def __init__(self, stats: LoopStats, timeout_ns: int, failsafe_current: float,
                 memory: int = 512) -> None:
        self.stats = stats
        self.timeout_ns = int(timeout_ns)
        self.failsafe_current = float(failsafe_current)
        self.memory = int(memory)
        self.current = float(failsafe_current)   # the command held
        self.command_stamp = -1                  # stamp of the sample it answers
        self.command_rx_ns: int | None = None
        self.last_stamp = -1                     # stamp of the last sample published
        self.blocked = False                     # commands are refused: fail-safe each step
        self._sent: dict[int, int] = {}
        self._order: deque[int] = deque()

    def next_stamp(self, clock_ns: int) -> int:
        """Return the stamp of the next sample: the clock, kept strictly increasing."""
        return clock_ns if clock_ns > self.last_stamp else self.last_stamp + 1

    def sample_sent(self, stamp: int, now_ns: int) -> None:
        """Sample ``stamp`` was published at ``now_ns`` (steady clock)."""
        self.last_stamp = stamp
        self._sent[stamp] = now_ns
        self._order.append(stamp)
        if len(self._order) > self.memory:
            del self._sent[self._order.popleft()]

    def offer(self, stamp: int, current: float, now_ns: int) -> bool:
        """
        Take a valid command answering sample ``stamp``.

        Returns False (and counts it late) if it answers no tracked sample or is older
        than the one held.
        """
        sent = self._sent.get(stamp)
        if sent is None:
            self.stats.late += 1
            return False
        self.stats.add_rtt(now_ns - sent, now_ns)
        if stamp < self.command_stamp:
            self.stats.late += 1
            return False
        self.current = float(current)
        self.command_stamp = stamp
        self.command_rx_ns = now_ns
        return True

    def current_for_step(self, now_ns: int) -> float:
        """
        Return the current to step with now.

        That is the held command, or the fail-safe after the watchdog.

        Counts the step as stale (and as a fallback) where it applies.
        """
        stats = self.stats
        if (self.blocked or self.command_rx_ns is None
                or now_ns - self.command_rx_ns > self.timeout_ns):
            stats.fallback += 1
            stats.stale += 1
            if self.command_rx_ns is None and not self.blocked:  # no peer has answered yet
                stats.startup_fallback += 1
            return self.failsafe_current
        if self.command_stamp != self.last_stamp:
            stats.stale += 1
        return self.current


class LockstepGate:
    """
    Step when the answer to the awaited sample arrives (see the module).

    Parameters
    ----------
    stats : LoopStats
    timeout_ns : int
        Wall time to wait for an answer before stepping with the fail-safe
        current; the sample is resent once at half of it.
    failsafe_current : float

    """

    def __init__(self, stats: LoopStats, timeout_ns: int, failsafe_current: float) -> None:
        self.stats = stats
        self.timeout_ns = int(timeout_ns)
        self.failsafe_current = float(failsafe_current)
        self.awaiting = False
        self.stamp = -1
        self.since_ns = 0
        self._resent = False

    def sample_sent(self, stamp: int, now_ns: int) -> None:
        """Sample ``stamp`` went out; wait for its answer."""
        self.awaiting = True
        self.stamp = stamp
        self.since_ns = now_ns
        self._resent = False

    def offer(self, stamp: int, now_ns: int) -> bool:
        """Offer a valid command for ``stamp``: True if it is the awaited answer (step now)."""
        if not self.awaiting or stamp != self.stamp:
            self.stats.late += 1
            return False
        self.stats.add_rtt(now_ns - self.since_ns, now_ns)
        self.awaiting = False
        return True

    def stepped_unanswered(self) -> None:
        """
        Count a step taken without the awaited answer (an ECU on its own timeout).

        A fallback and stale, if an answer was awaited; the gate stops waiting.
        """
        if self.awaiting:
            self.awaiting = False
            self.stats.failsafe_step()

    def poll(self, now_ns: int) -> str | None:
        """
        Tell what the waiting loop must do now: :data:`RESEND` once, then :data:`FALLBACK`.

        On :data:`FALLBACK` the step is counted as a fallback and stale and the
        caller steps with :attr:`failsafe_current`.
        """
        if not self.awaiting:
            return None
        waited = now_ns - self.since_ns
        if not self._resent and waited >= self.timeout_ns // 2:
            self._resent = True
            self.stats.resent += 1
            return RESEND
        if self._resent and waited >= self.timeout_ns:
            self.awaiting = False
            self.stats.fallback += 1
            self.stats.stale += 1
            return FALLBACK
        return None


class LoopHealth:
    """
    The level a loop reports for each diagnostics period, from its :class:`LoopStats`.

    Over the steps taken since the previous :meth:`update`: ERROR on any fail-safe
    fallback (but those of a realtime start, before the first command ever came,
    which are counted apart) or a stale fraction above ``error_stale``; WARN above
    ``warn_stale``; else OK. The start-up steps do not count as stale for the level
    either: no loop has answered yet, unless none ever does (a second period of steps
    and no command at all: ERROR). :attr:`worst` keeps the worst level of the run so far.

    Parameters
    ----------
    warn_stale, error_stale : float
        Stale fractions (0-1) of the period's steps.

    """

    def __init__(self, warn_stale: float = 0.01, error_stale: float = 0.10) -> None:
        self.warn_stale = float(warn_stale)
        self.error_stale = float(error_stale)
        self.worst = OK
        self.level = OK
        self._steps = 0
        self._stale = 0
        self._fallback = 0
        self._silent_periods = 0

    def update(self, stats: LoopStats) -> int:
        """Return the level of the period that ends now, and start the next one."""
        startup = stats.startup_fallback
        steps = stats.steps - self._steps
        stale = stats.stale - startup - self._stale
        fallback = stats.fallback - startup - self._fallback
        self._steps = stats.steps
        self._stale = stats.stale - startup
        self._fallback = stats.fallback - startup
        fraction = stale / steps if steps else 0.0
        # A second period of steps without one command ever: nothing answers at all (the
        # start-up never ended); the first is the start-up the loop is allowed.
        self._silent_periods = (self._silent_periods + 1 if steps > 0 and stats.commands == 0
                                else 0)
        if fallback > 0 or fraction > self.error_stale or self._silent_periods >= 2:
            level = ERROR
        elif fraction > self.warn_stale:
            level = WARN
        else:
            level = OK
        self.level = level
        self.worst = max(self.worst, level)
        return level


class StartupGate:
    """
    The wait before sample 0: peers matched for ``settle_ns`` -> :data:`START`.

    No match within ``timeout_ns`` of the (re)start -> :data:`GIVE_UP` (the caller decides
    whether that ends the run or starts it anyway). A match that breaks restarts the
    settle time. Free of ROS: the caller passes whether its peers are there and the
    steady time.

    Parameters
    ----------
    settle_ns, timeout_ns : int
        Settle time after the match and the longest wait, ns.
    now_ns : int
        When the wait begins.

    """

    def __init__(self, settle_ns: int, timeout_ns: int, now_ns: int) -> None:
        self.settle_ns = int(settle_ns)
        self.timeout_ns = int(timeout_ns)
        self.restart(now_ns)

    def restart(self, now_ns: int) -> None:
        """Begin waiting again (a lifecycle node activated anew)."""
        self.since_ns = int(now_ns)
        self.matched_ns: int | None = None

    def poll(self, ready: bool, now_ns: int) -> str | None:
        """Return :data:`START`, :data:`GIVE_UP` or None (keep waiting)."""
        if ready:
            if self.matched_ns is None:
                self.matched_ns = now_ns
            return START if now_ns - self.matched_ns >= self.settle_ns else None
        self.matched_ns = None
        return GIVE_UP if now_ns - self.since_ns > self.timeout_ns else None


class RateLimit:
    """
    A token bucket: at most ``burst`` events at once, refilled one per ``period_ns``.

    What keeps a loop clocked by its input (the bridge: each sensor frame is a tick) at its
    rate whatever the input delivers: :meth:`admit` says whether an event may step the loop;
    those it refuses are extra (a flood, a sender running fast) and are counted by the caller.

    Parameters
    ----------
    period_ns : int
        The shortest mean period between admitted events, ns.
    burst : int
        Events admitted back to back after a pause (frames a serial line delivers at once).

    """

    def __init__(self, period_ns: int, burst: int = 8) -> None:
        self.period_ns = max(int(period_ns), 1)
        self.burst = float(burst)
        self.tokens = float(burst)
        self.last_ns: int | None = None
        self.refused = 0

    def admit(self, now_ns: int) -> bool:
        """Return True if an event at ``now_ns`` may step the loop (and take its token)."""
        if self.last_ns is not None:
            self.tokens = min(self.burst,
                              self.tokens + (now_ns - self.last_ns) / self.period_ns)
        self.last_ns = now_ns
        if self.tokens >= 1.0:
            self.tokens -= 1.0
            return True
        self.refused += 1
        return False
