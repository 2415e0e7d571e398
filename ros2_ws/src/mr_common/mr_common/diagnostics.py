# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Diagnostics: the ``DiagnosticStatus`` each node publishes, and throttled refusal logs.

One ``diagnostic_msgs/DiagnosticStatus`` per node on ``diagnostics``: ``name``
the node's fully qualified name, ``hardware_id`` its package (or the hardware
it bridges), ``values`` string key/values including :data:`ROLE_KEY` (the
node's role in the contract), so readers find the plant by role.
"""
from __future__ import annotations

import math
import time
from typing import Any, Iterable, Mapping

from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

__all__ = ['COMPLETE_KEY', 'PUBLISHED_PREFIX', 'ROLE_KEY', 'Refusals', 'diagnostic_status',
           'diagnostic_array', 'status_values']

#: Diagnostics key that marks the plant's final report.
COMPLETE_KEY = 'complete'
#: Prefix of the plant's per-topic published counts in its diagnostics.
PUBLISHED_PREFIX = 'published:'
#: Diagnostics key of the node's role in the contract (:data:`~mr_common.topics.ROLES`).
ROLE_KEY = 'role'


class Refusals:
    """
    Log refused inputs: at most once per ``period_s`` per key, with the count so far.

    The counters the diagnostics carry stay in the nodes; this only makes the
    refusal visible in the log without flooding it at 1 kHz.
    """

    def __init__(self, logger: Any, period_s: float = 1.0) -> None:
        self.logger = logger
        self.period_ns = int(period_s * 1e9)
        self.counts: dict[str, int] = {}
        self._last: dict[str, int] = {}

    def refuse(self, key: str, text: str) -> None:
        n = self.counts[key] = self.counts.get(key, 0) + 1
        now = time.monotonic_ns()
        last = self._last.get(key)
        if last is None or now - last >= self.period_ns:
            self._last[key] = now
            self.logger.warning(f'{key}: {text} ({n} so far)')


def _format(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ('nan' if value != value else
                                                         ('inf' if value > 0 else '-inf'))
    return str(value)


def diagnostic_status(name: str, hardware_id: str, values: Mapping[str, Any],
                      message: str = 'running', level: int = 0) -> DiagnosticStatus:
    """One node's status with ``values`` as string key/values."""
    return DiagnosticStatus(level=bytes([level]), name=name, message=message,
                            hardware_id=hardware_id,
                            values=[KeyValue(key=str(k), value=_format(v))
                                    for k, v in values.items()])


def diagnostic_array(stamp: TimeMsg, statuses: Iterable[DiagnosticStatus]) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = list(statuses)
    return msg


def status_values(status: DiagnosticStatus) -> dict[str, str]:
    """Return the key/values of a status as a dict of strings."""
    return {kv.key: kv.value for kv in status.values}
