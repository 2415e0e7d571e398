# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Segments of a record that no damper model should be fitted or judged on, found by rule.

A real record can hold what the damper model does not describe: a stroke to
the actuator's end stop, a load cell at its rail, an excursion far beyond
what the rest of the record exercised. :func:`screen` marks them, by two
rules, and says which samples and why; nothing is dropped silently (the
report carries the figures with these samples in as well):

* **outside the operating envelope of the fitting data**: stroke beyond the
  fitting parts' range widened by :data:`STROKE_MARGIN` of it on each side,
  or speed above :data:`SPEED_MARGIN` times the fitting parts' largest;
* **force at a rail**: at least :data:`RAIL_RUN` consecutive samples at
  exactly the record's largest (or smallest) force, a saturated load cell.

Each marked run is widened by :data:`GUARD_BEFORE_S` before it and
:data:`GUARD_AFTER_S` after it (the states the model carries need that long
to forget it). Marked samples are still simulated, so the model's states go
on; they are left out of the residual and of the score.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from numpy.typing import NDArray

from .records import Record

__all__ = ['STROKE_MARGIN', 'SPEED_MARGIN', 'RAIL_RUN', 'GUARD_BEFORE_S', 'GUARD_AFTER_S',
           'screen']

STROKE_MARGIN = 0.10
SPEED_MARGIN = 1.25
RAIL_RUN = 5
GUARD_BEFORE_S = 0.05
GUARD_AFTER_S = 0.1


def _rail(force: NDArray[np.float64]) -> NDArray[np.bool_]:
    flags = np.zeros(force.size, dtype=bool)
    for level in (force.max(), force.min()):
        at = force == level
        if np.count_nonzero(at) < RAIL_RUN:
            continue
        edges = np.flatnonzero(np.diff(np.r_[0, at.astype(np.int8), 0]))
        for start, stop in zip(edges[::2], edges[1::2]):
            if stop - start >= RAIL_RUN:
                flags[start:stop] = True
    return flags


def _runs(flags: NDArray[np.bool_]) -> list[tuple[int, int]]:
    edges = np.flatnonzero(np.diff(np.r_[0, flags.astype(np.int8), 0]))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist()))


def screen(records: Sequence[Record], fit_parts: Sequence[tuple[int, int, int]]
           ) -> tuple[list[NDArray[np.bool_]], list[dict[str, Any]]]:
    """
    Mark the samples outside the fitting envelope or at a force rail.

    Parameters
    ----------
    records : sequence of Record
        The records, on their grids.
    fit_parts : sequence of (record, first, stop)
        The parts fitted on: their stroke and speed are the envelope.

    Returns
    -------
    usable : list of ndarray of bool
        One per record, True where the sample is fitted and scored.
    segments : list of dict
        One per marked run: ``record``, ``start_s``, ``stop_s``, ``samples`` and
        ``reasons`` (why), in record and time order.

    """
    stroke = np.concatenate([records[r].displacement_m[a:b] for r, a, b in fit_parts])
    speed = np.concatenate([np.abs(records[r].velocity_m_per_s[a:b]) for r, a, b in fit_parts])
    lo, hi = float(stroke.min()), float(stroke.max())
    margin = STROKE_MARGIN * (hi - lo)
    speed_max = SPEED_MARGIN * float(speed.max())
    usable, segments = [], []
    for index, rec in enumerate(records):
        reasons = {
            f"stroke outside the fitting data's {1e3 * lo:.3g}..{1e3 * hi:.3g} mm widened by "
            f'{100 * STROKE_MARGIN:g} %': ((rec.displacement_m < lo - margin)
                                           | (rec.displacement_m > hi + margin)),
            f"speed above {SPEED_MARGIN:g} x the fitting data's {speed.max():.3g} m/s":
                np.abs(rec.velocity_m_per_s) > speed_max,
            f"force at the load cell's rail ({RAIL_RUN}+ equal samples at the record's "
            f'extreme)': _rail(rec.force_N),
        }
        flags = np.zeros(rec.time_s.size, dtype=bool)
        for mask in reasons.values():
            flags |= mask
        before = int(round(GUARD_BEFORE_S / rec.dt_s))
        after = int(round(GUARD_AFTER_S / rec.dt_s))
        widened = np.zeros_like(flags)
        for start, stop in _runs(flags):
            widened[max(0, start - before):min(flags.size, stop + after)] = True
        for start, stop in _runs(widened):
            why = [text for text, mask in reasons.items() if mask[start:stop].any()]
            segments.append({'record': rec.name, 'start_s': float(rec.time_s[start]),
                             'stop_s': float(rec.time_s[stop - 1]), 'samples': stop - start,
                             'reasons': why})
        usable.append(~widened)
    return usable, segments
