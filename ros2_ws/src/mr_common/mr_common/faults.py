# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Test-only fault injection on a node's answers (drop a fraction, delay each)."""
from __future__ import annotations

from collections import deque
import random
import time
from typing import Any, Callable

from .params import Param

__all__ = ['FAULT_PARAMS', 'FaultInjector']

#: Parameters of :class:`FaultInjector` (controller and inverse nodes; tests only).
FAULT_PARAMS = (
    Param('fault_drop_fraction', 0.0, 'TEST ONLY: drop this fraction of the answers (seeded '
          'random draws); 0 = off', range=(0.0, 1.0)),
    Param('fault_delay_ms', 0.0, 'TEST ONLY: publish every answer this long after it was '
          'computed (ms), without blocking; 0 = off', range=(0.0, 10000.0)),
    Param('fault_seed', 0, 'TEST ONLY: seed of the drop draws', range=(0, 2 ** 31 - 1)),
)


class FaultInjector:
    """
    Test-only faults on a node's answers: drop a fraction, delay each by a fixed time.

    ``publish(msg)`` replaces the node's publish call. A dropped answer is
    counted and never sent; a delayed one waits in a queue that a steady-clock
    timer (created here, before spinning) empties when its time has come, so
    the node's callbacks never block. The draws come from ``random.Random(seed)``
    in the order of the answers, so a lockstep run drops the same samples
    every time.
    """

    def __init__(self, node: Any, publish: Callable[[Any], None], drop_fraction: float = 0.0,
                 delay_ms: float = 0.0, seed: int = 0) -> None:
        self.drop_fraction = float(drop_fraction)
        self.delay_ns = int(round(delay_ms * 1e6))
        self.active = self.drop_fraction > 0 or self.delay_ns > 0
        self.dropped = 0
        self.delayed = 0
        self.max_in_flight = 0
        self._publish = publish
        self._rng = random.Random(seed)
        self._queue: deque[tuple[int, Any]] = deque()
        self._timer = None
        if self.delay_ns > 0:
            from rclpy.clock import Clock, ClockType
            period = min(1e-3, self.delay_ns * 1e-9 / 2)
            self._timer = node.create_timer(period, self._release,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
        if self.active:
            node.get_logger().warning(
                f'FAULT INJECTION (test only): dropping {100 * self.drop_fraction:g} % of the '
                f'answers (seed {seed}), delaying each by {delay_ms:g} ms')

    def publish(self, msg: Any) -> None:
        if self.drop_fraction > 0 and self._rng.random() < self.drop_fraction:
            self.dropped += 1
            return
        if self.delay_ns <= 0:
            self._publish(msg)
            return
        self._queue.append((time.monotonic_ns() + self.delay_ns, msg))
        self.delayed += 1
        if len(self._queue) > self.max_in_flight:
            self.max_in_flight = len(self._queue)

    def _release(self) -> None:
        queue = self._queue
        if not queue:
            return
        now = time.monotonic_ns()
        while queue and queue[0][0] <= now:
            self._publish(queue.popleft()[1])

    def report(self) -> dict[str, int]:
        return {'fault_dropped': self.dropped, 'fault_delayed': self.delayed,
                'fault_max_in_flight': self.max_in_flight}
