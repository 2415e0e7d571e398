# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Reading a node's ROS clock on a loop's hot path, without a ``Time`` object a sample."""
from __future__ import annotations

from typing import Any, Callable

__all__ = ['now_ns_reader']


def now_ns_reader(clock: Any) -> Callable[[], int]:
    """
    Return a function giving ``clock.now().nanoseconds`` (int ns) of an rclpy ``Clock``.

    The same reading, under the same handle guard, without building and checking an
    ``rclpy.time.Time`` each call: 1.4 us instead of 3.4 us here, for a stamp taken on
    every sample at 1 kHz. The clock must outlive the function (a node's own clock does).
    """
    handle = clock.handle

    def now_ns() -> int:
        with handle:
            return handle.get_now().nanoseconds
    return now_ns
