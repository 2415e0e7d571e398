# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
When the bridge's ECU is silent, and how much that matters (free of ROS).

The ECU owes the host a frame at known times; :meth:`EcuWatch.quiet_ns` is how long it
has been quiet when it should have spoken, :meth:`EcuWatch.level` what that means:

while the loop runs
    Every step waits for the ECU's sensor frame: quiet beyond ``timeout_ns``
    (``ecu_timeout_ms``) is an ERROR, the ECU is silent.
before the loop, between activations, after it
    Nothing depends on fresh frames (the loop has not commanded the ECU, or no longer
    does), so a gap is a WARN with its cause; only one beyond ``idle_timeout_ns``
    (``ecu_idle_timeout_ms``, several status periods) is an ERROR: the line is dead,
    not late. A loaded host delayed the ECU's status frames by 187 ms before a healthy
    loop started; that is no reason for an ERROR (``run_graph`` exits 3 on one).
"""
from __future__ import annotations

from mr_common import loop_timing

__all__ = ['EcuWatch']


class EcuWatch:
    """
    The times the ECU last spoke and the host last commanded it; the level of a silence.

    Parameters
    ----------
    timeout_ns : int
        While the loop runs, quiet beyond this is an ERROR (ns).
    idle_timeout_ns : int
        While it does not, quiet beyond this (at least ``timeout_ns``) is an ERROR, beyond
        ``timeout_ns`` a WARN (ns).
    lockstep : bool
        The ECU steps on each command (it owes a sample only after a command).
    now_ns : int
        The start of the count (monotonic, ns).

    """

    def __init__(self, timeout_ns: int, idle_timeout_ns: int, lockstep: bool,
                 now_ns: int) -> None:
        self.timeout_ns = int(timeout_ns)
        self.idle_timeout_ns = max(int(idle_timeout_ns), self.timeout_ns)
        self.lockstep = lockstep
        self.since_ns = now_ns
        self.sensor_ns: int | None = None   # the last sensor frame
        self.status_ns: int | None = None   # the last status frame
        self.command_ns: int | None = None  # the last command sent

    def quiet_ns(self, now_ns: int, running: bool) -> int:
        """
        Return how long (ns) the ECU has been quiet when it should have spoken.

        A realtime loop: since the last sensor frame (the ECU sends one a period). A
        lockstep loop: since the command the ECU has not yet answered with a sample (0
        while none is owed: the ECU waits for the host, as it should). Not running: since
        the last frame of any kind (an ECU not yet commanded sends its status every few ms).
        """
        if running and not self.lockstep:
            return now_ns - (self.since_ns if self.sensor_ns is None else self.sensor_ns)
        if running:
            owed = self.command_ns is not None and (self.sensor_ns or 0) < self.command_ns
            return now_ns - self.command_ns if owed else 0
        heard = [t for t in (self.sensor_ns, self.status_ns) if t is not None]
        return now_ns - max(heard, default=self.since_ns)

    def level(self, now_ns: int, running: bool) -> tuple[int, int]:
        """Return (the level of the ECU's quiet: OK, WARN or ERROR, the quiet in ns)."""
        quiet = self.quiet_ns(now_ns, running)
        if quiet > (self.timeout_ns if running else self.idle_timeout_ns):
            return loop_timing.ERROR, quiet
        if quiet > self.timeout_ns:
            return loop_timing.WARN, quiet
        return loop_timing.OK, quiet
