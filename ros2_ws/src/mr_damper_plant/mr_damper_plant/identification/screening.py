# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Segments of a record that no damper model should be fitted or judged on, found by rule.

A real record can hold what the damper model does not describe: a stroke to
the actuator's end stop, a load cell at its rail, an excursion far beyond
what the rest of the record exercised. :func:`screen` marks them by two
rules on the data, :func:`residual_outliers` by one on the model's error,
and both say which samples and why; nothing is dropped silently (the report
carries the figures with these samples in as well):

* **outside the operating envelope of the fitting data**: stroke beyond the
  fitting parts' range widened by :data:`STROKE_MARGIN` of it on each side,
  or speed above :data:`SPEED_MARGIN` times the fitting parts' largest;
* **force at a rail**: at least :data:`RAIL_RUN` consecutive samples at
  exactly the record's largest (or smallest) force, a saturated load cell;
* **residual outlier** (scoring only, after the fit): the model error's RMS
  over :data:`RESIDUAL_WINDOW_S` above :data:`RESIDUAL_FACTOR` times its
  median over the scored samples. On a record scored whole
  (``validate_damper``) there are no fitting parts to give an envelope, and
  this is what finds an end-stop event whose speed is not extreme.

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
           'RESIDUAL_WINDOW_S', 'RESIDUAL_FACTOR', 'screen', 'residual_outliers']

STROKE_MARGIN = 0.10
SPEED_MARGIN = 1.25
RAIL_RUN = 5
GUARD_BEFORE_S = 0.05
GUARD_AFTER_S = 0.1
RESIDUAL_WINDOW_S = 0.05
RESIDUAL_FACTOR = 4.0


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


def _widen(flags: NDArray[np.bool_], dt_s: float) -> NDArray[np.bool_]:
    before = int(round(GUARD_BEFORE_S / dt_s))
    after = int(round(GUARD_AFTER_S / dt_s))
    widened = np.zeros_like(flags)
    for start, stop in _runs(flags):
        widened[max(0, start - before):min(flags.size, stop + after)] = True
    return widened


def _segment(rec: Record, start: int, stop: int, why: list[str]) -> dict[str, Any]:
    return {'record': rec.name, 'start_s': float(rec.time_s[start]),
            'stop_s': float(rec.time_s[stop - 1]), 'samples': stop - start, 'reasons': why}


def screen(records: Sequence[Record], fit_parts: Sequence[tuple[int, int, int]],
           envelope: bool = True) -> tuple[list[NDArray[np.bool_]], list[dict[str, Any]]]:
    """
    Mark the samples outside the fitting envelope or at a force rail.

    Parameters
    ----------
    records : sequence of Record
        The records, on their grids.
    fit_parts : sequence of (record, first, stop)
        The parts fitted on: their stroke and speed are the envelope.
    envelope : bool
        Apply the envelope rule (False for a held-out check that extrapolates by design,
        such as the paper's larger amplitude).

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
        if not envelope:
            reasons = {k: v for k, v in reasons.items() if 'rail' in k}
        flags = np.zeros(rec.time_s.size, dtype=bool)
        for mask in reasons.values():
            flags |= mask
        widened = _widen(flags, rec.dt_s)
        for start, stop in _runs(widened):
            why = [text for text, mask in reasons.items() if mask[start:stop].any()]
            segments.append(_segment(rec, start, stop, why))
        usable.append(~widened)
    return usable, segments


def residual_outliers(records: Sequence[Record], traces: Sequence[Any],
                      usable: Sequence[NDArray[np.bool_]]
                      ) -> tuple[list[NDArray[np.bool_]], list[dict[str, Any]]]:
    """
    Mark where the model's error is an outlier, on scored parts (see the module docstring).

    Parameters
    ----------
    records : sequence of Record
        The records.
    traces : sequence of (record, first, stop, model_N, scored)
        The scored parts (:func:`~mr_damper_plant.identification.record_fit.score`'s
        ``_traces``): the model force over the part and the samples scored.
    usable : sequence of ndarray of bool
        The masks so far (one per record); not changed.

    Returns
    -------
    usable : list of ndarray of bool
        The masks with the outliers out as well.
    segments : list of dict
        The runs marked, as :func:`screen`'s.

    """
    out = [np.array(mask, copy=True) for mask in usable]
    segments = []
    for r, first, stop, model, scored in traces:
        rec = records[r]
        error = model - rec.force_N[first:stop]
        window = max(1, int(round(RESIDUAL_WINDOW_S / rec.dt_s)))
        rms = np.sqrt(np.convolve(error ** 2, np.ones(window) / window, mode='same'))
        if not scored.any():
            continue
        typical = float(np.median(rms[scored]))
        flags = np.zeros(rec.time_s.size, dtype=bool)
        flags[first:stop] = scored & (rms > RESIDUAL_FACTOR * typical)
        widened = _widen(flags, rec.dt_s)
        widened[:first] = False
        widened[stop:] = False
        for start, end in _runs(widened):
            segments.append(_segment(rec, start, end, [
                f'model residual an outlier: its {1e3 * RESIDUAL_WINDOW_S:g}-ms RMS above '
                f'{RESIDUAL_FACTOR:g} x its median ({typical:.3g} N)']))
        out[r] &= ~widened
    return out, segments
