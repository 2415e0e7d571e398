# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The recorder's own status on /diagnostics: what it wrote in the last period, or why not.

ERROR once writing failed in the period (or gave up), WARN while unreadable diagnostics
or clock messages were recorded, else OK; the message says which, with the counts.
"""
from __future__ import annotations

import time
__all__ = ['RecorderStatus']


class RecorderStatus:
    """The recorder's (level, message) per report, from its counters' change since the last."""

    def __init__(self) -> None:
        self._before = (time.monotonic(), 0, 0)

    def level_and_message(self, written: int, failed: int, malformed: int, gave_up: bool
                          ) -> tuple[int, str]:
        """Return (level, message) of the period that ends now, and start the next one."""
        now = time.monotonic()
        before_s, before_written, before_failed = self._before
        self._before = (now, written, failed)
        period_s = now - before_s
        if gave_up:
            return 2, f'gave up writing: {failed} writes failed'
        if failed > before_failed:
            return 2, f'{failed - before_failed} writes failed in the last {period_s:.1f} s'
        message = (f'{written - before_written} messages written in the last {period_s:.1f} s '
                   f'({written} in all)')
        if malformed:
            return 1, f'{message}; {malformed} unreadable diagnostics or clock messages'
        return 0, message
