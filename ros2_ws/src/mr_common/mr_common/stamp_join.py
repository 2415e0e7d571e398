# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Pairing the messages of one plant sample by their stamp (restart and repeat detection)."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

__all__ = ['Joined', 'StampJoin']


@dataclass
class Joined:
    """What :meth:`StampJoin.offer` completed: a new sample, or a repeat of the last one."""

    stamp_ns: int
    values: dict[str, Any]
    repeat: bool = False
    restarted: bool = False


@dataclass
class StampJoin:
    """
    Pair messages of several topics that carry the same stamp (one per slot).

    :meth:`offer` returns a :class:`Joined` when every slot holds a value for
    the stamp just offered. A *whole sample* (every slot) older than the last
    completed one means the source restarted (``restarted``; what was pending
    is dropped); in realtime a jump forward of more than ``reset_gap_ns`` is a
    restart too. A lone message with a stamp from the past or the far future
    (more than ``reset_gap_ns`` ahead) pairs with nothing: it waits in
    ``pending`` until the next sample completes, is then dropped and counted
    in ``unmatched``, and never resets the node. (A source that sends whole
    samples with older stamps is, by the contract, a restarted plant.)
    A stamp equal to the last completed one, offered again on every slot, is a
    ``repeat`` (a lockstep plant resends a state it got no answer for): the
    node republishes its cached answer instead of stepping its model twice.
    """

    slots: tuple[str, ...]
    reset_gap_ns: int | None = None
    keep: int = 32
    last_ns: int | None = None
    pending: dict[int, dict[str, Any]] = field(default_factory=dict)
    repeats: dict[str, Any] = field(default_factory=dict)
    restarts: int = 0
    #: Messages dropped because they paired with nothing (stamps from the past or future).
    unmatched: int = 0

    def clear(self) -> None:
        self.pending.clear()
        self.repeats.clear()
        self.last_ns = None

    def _discard(self, stamps: list[int]) -> None:
        pending = self.pending
        for s in stamps:
            self.unmatched += len(pending.pop(s))

    def offer(self, slot: str, ns: int, value: Any) -> Joined | None:
        last = self.last_ns
        if last is not None and ns == last:
            self.repeats[slot] = value
            if len(self.repeats) == len(self.slots):
                values = dict(self.repeats)
                self.repeats.clear()
                return Joined(ns, values, repeat=True)
            return None
        pending = self.pending
        entry = pending.get(ns)
        if entry is None:
            entry = pending[ns] = {}
            if len(pending) > self.keep:
                self._discard([min(pending)])
                if ns not in pending:
                    return None
        entry[slot] = value
        if len(entry) < len(self.slots):
            return None
        del pending[ns]
        restarted = False
        if last is not None and (ns < last or (self.reset_gap_ns is not None
                                               and ns - last > self.reset_gap_ns)):
            # A whole sample older than the last one (or after a long gap): the source
            # started again; what is pending belongs to the old run.
            restarted = True
            self.restarts += 1
            self._discard(list(pending))
        elif pending:
            horizon = None if self.reset_gap_ns is None else ns + self.reset_gap_ns
            self._discard([s for s in pending
                           if s < ns or (horizon is not None and s > horizon)])
        self.last_ns = ns
        self.repeats.clear()
        return Joined(ns, entry, restarted=restarted)
