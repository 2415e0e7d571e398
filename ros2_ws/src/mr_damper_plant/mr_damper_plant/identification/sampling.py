# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Sample rate of a record's time column as exported: rounded, jittered, with missing samples.

A bench export prints time with a few digits (the shared record of Spencer's
damper prints 5 significant digits, so its 3004.8 Hz steps read 0.3 or
0.4 ms), a logger adds jitter, a sample goes missing. :func:`estimate_rate`
takes the time column as it is and returns the constant rate it is
consistent with, the grid index of every sample, and one line saying how it
knows:

1. Every sample's printed precision q_k (the last digit its value carries,
   down to 1e-12 s) is read from the value.
2. A first step from the mean of the ordinary steps (below 1.5 medians), each sample's grid index
   k_i = round((t_i - t_0) / step), then t = t_0 + k dt fitted by least
   squares (or dt = 1 / ``rate_hz`` when given).
3. If every |t_i - (t_0 + k_i dt)| <= q_i / 2 (+ a float margin), the
   column *is* that rate, printed with its precision. Otherwise, if every
   deviation is below :data:`JITTER_LIMIT` of a step, it is that rate with
   jitter (the largest deviation is reported). Otherwise the record is
   irregular and is refused, naming the first file line that does not fit.

Missing grid indices (a gap in the time column) are returned; the caller
fills at most :data:`MAX_GAP_SAMPLES` consecutive missing samples by linear
interpolation and says so, and refuses longer gaps (the record must be split
there).
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import NDArray

__all__ = ['JITTER_LIMIT', 'MAX_GAP_SAMPLES', 'RateEstimate', 'SamplingError', 'estimate_rate',
           'printed_precision']

#: Largest deviation from the constant-rate grid accepted as jitter, as a fraction of a step.
JITTER_LIMIT = 0.25
#: Longest run of missing samples filled by interpolation.
MAX_GAP_SAMPLES = 3


class SamplingError(ValueError):
    """The time column is not a constant rate (the message says where)."""


@dataclass(frozen=True)
class RateEstimate:
    """A time column's constant rate and how each sample sits on its grid."""

    rate_hz: float
    t0_s: float
    grid_index: NDArray[np.int64]     #: grid index of each sample (0 for the first)
    max_deviation_s: float            #: largest |t - grid time|
    kind: str                         #: 'exact', 'rounded', 'jitter' or 'given'
    missing: NDArray[np.int64]        #: grid indices with no sample
    message: str                      #: one line for the console and the report

    @property
    def dt_s(self) -> float:
        """Return the sample period (s)."""
        return 1.0 / self.rate_hz


def printed_precision(values: NDArray[np.float64]) -> NDArray[np.float64]:
    """
    Return the last decimal place each value carries (s), from 1 down to 1e-12.

    0.0003328 gives 1e-7, 1.0001 gives 1e-4, 12.0 gives 1: the rounding step
    of a value printed with as few digits as it needs.
    """
    values = np.abs(np.asarray(values, dtype=float))
    quantum = np.full(values.shape, 1e-12)
    pending = np.ones(values.shape, dtype=bool)
    for digits in range(0, 13):
        scaled = values * 10.0 ** digits
        exact = np.abs(scaled - np.round(scaled)) <= 1e-6 * np.maximum(1.0, scaled * 1e-9)
        hit = pending & exact
        quantum[hit] = 10.0 ** -digits
        pending &= ~hit
    return quantum


def _fit_grid(time: NDArray[np.float64], step: float) -> tuple[NDArray[np.int64], float, float]:
    index = np.round((time - time[0]) / step).astype(np.int64)
    design = np.column_stack([np.ones(index.size), index.astype(float)])
    (t0, dt), *_ = np.linalg.lstsq(design, time, rcond=None)
    return index, float(t0), float(dt)


def estimate_rate(time_s: NDArray[np.float64], rate_hz: float | None = None,
                  where: str = 'time_s') -> RateEstimate:
    """
    Return the constant rate of a strictly increasing time column (see the module docstring).

    Parameters
    ----------
    time_s : ndarray, shape (n,)
        The time column as read, strictly increasing.
    rate_hz : float, optional
        The rate the bench ran at; the column is then checked against it.
    where : str
        Prefix of the messages (the file).

    Raises
    ------
    SamplingError
        The column is not one constant rate within jitter, or has a sample off the grid
        (naming the file line), or two samples on one grid point.

    """
    time = np.asarray(time_s, dtype=float)
    steps = np.diff(time)
    if rate_hz is not None:
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise SamplingError(f'{where}: --rate-hz must be a positive number, got {rate_hz}')
        dt = 1.0 / rate_hz
        index = np.round((time - time[0]) / dt).astype(np.int64)
        t0 = float(np.mean(time - index * dt))
        kind = 'given'
    else:
        # The mean of the ordinary steps (a gap's excluded): rounding averages out in it, not
        # in the median (0.3 ms for the 0.333 ms of 3004.8 Hz printed with 4 decimals).
        median = float(np.median(steps))
        ordinary = steps[steps < 1.5 * median]
        index, t0, dt = _fit_grid(time, float(np.mean(ordinary)))
        # Once more from the fitted step: the median of rounded steps is off by up to q / step.
        index, t0, dt = _fit_grid(time, dt)
        kind = ''
    if np.any(np.diff(index) <= 0):
        k = int(np.argmax(np.diff(index) <= 0))
        what = ('does not fit --rate-hz' if kind == 'given'
                else 'is irregular there; resample the record or split it there')
        raise SamplingError(f'{where}: samples at {time[k]:.6g} s and {time[k + 1]:.6g} s (file '
                            f'lines {k + 2}, {k + 3}) fall on one sample of a {1 / dt:.6g} Hz '
                            f'grid; the time column {what}')
    deviation = time - (t0 + index * dt)
    worst = int(np.argmax(np.abs(deviation)))
    max_dev = float(np.abs(deviation[worst]))
    quantum = printed_precision(time)
    margin = 1e-9 * max(1.0, float(np.max(np.abs(time))))
    within_print = bool(np.all(np.abs(deviation) <= 0.5 * quantum + margin))
    if max_dev > JITTER_LIMIT * dt:
        raise SamplingError(
            f'{where}: time_s is not a constant rate: the sample at {time[worst]:.6g} s (file '
            f'line {worst + 2}) is {max_dev / dt:.2f} steps off a {1 / dt:.6g} Hz grid (more '
            f'than {JITTER_LIMIT:g}); resample the record or split it there, or pass --rate-hz '
            f'if the bench ran at a known rate')
    missing = np.setdiff1d(np.arange(index[-1] + 1), index)
    lo, hi = float(steps.min()), float(steps.max())
    if kind == 'given':
        message = (f'{where}: {1 / dt:.6g} Hz as given (--rate-hz); the time column deviates '
                   f'from it by at most {max_dev * 1e6:.3g} us')
    elif max_dev <= margin:
        kind = 'exact'
        message = f'{where}: sampled at {1 / dt:.6g} Hz (constant steps)'
    elif within_print:
        kind = 'rounded'
        message = (f'{where}: time_s is consistent with a constant {1 / dt:.6g} Hz within its '
                   f'printed precision (steps read {lo * 1e3:.4g} to {hi * 1e3:.4g} ms, every '
                   f'sample within half its last digit of the grid)')
    else:
        kind = 'jitter'
        message = (f'{where}: {1 / dt:.6g} Hz with jitter up to {max_dev * 1e6:.3g} us '
                   f'({100 * max_dev / dt:.2g} % of a step)')
    if missing.size:
        message += f'; {missing.size} missing sample(s) on the grid'
    return RateEstimate(rate_hz=1.0 / dt, t0_s=t0, grid_index=index, max_deviation_s=max_dev,
                        kind=kind, missing=missing, message=message)
