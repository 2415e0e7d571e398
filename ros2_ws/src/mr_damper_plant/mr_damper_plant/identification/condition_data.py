# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Constant-current bench conditions stacked for the fit, the compiled z loops, the linear solve.

The data side of :mod:`~mr_damper_plant.identification.condition_fit`: every
condition end to end in the paper's units with its residual weight
1 / (range_c sqrt(N_c)), the numba loops that run the plant's z update over
them, and the bounded projection of the parameters the force is linear in.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from pathlib import Path
from typing import Sequence

from numba import njit
import numpy as np
from numpy.typing import NDArray

from .bench import BenchDataError, BenchRecord, read_bench_csv
from .numerics import bounded_gram_solve
from ..damper import M_PER_MM
from ..kernels import z_step

__all__ = ['MIN_CURRENT_LEVELS', 'SIGNAL_V', 'SIGNAL_Z', 'SIGNAL_X', 'SIGNAL_ONE', 'Stacked',
           'load_bench_dir', 'current_levels', 'check_levels', 'stack_conditions',
           'hysteresis_z', 'hysteresis_stats', 'project_linear']

#: A and alpha are quadratic in the current: three levels at least.
MIN_CURRENT_LEVELS = 3
#: Currents closer than this (A) are one level.
_LEVEL_TOLERANCE_A = 1e-3


# --------------------------------------------------------------------------------------------
# Data
# --------------------------------------------------------------------------------------------

def load_bench_dir(data_dir: str | Path) -> list[BenchRecord]:
    """
    Read and validate every ``*.csv`` in ``data_dir`` (sorted by name).

    Raises
    ------
    BenchDataError
        The directory is missing or holds no CSV file, or a file is invalid
        (see :func:`~mr_damper_plant.identification.bench.read_bench_csv`).

    """
    data_dir = Path(data_dir)
    if not data_dir.exists():
        raise BenchDataError(f'{data_dir}: directory not found; pass the folder of bench CSVs')
    if not data_dir.is_dir():
        raise BenchDataError(f'{data_dir}: not a directory; pass the folder of bench CSVs')
    paths = sorted(data_dir.glob('*.csv'))
    if not paths:
        raise BenchDataError(f'{data_dir}: empty, no *.csv bench files found')
    return [read_bench_csv(p) for p in paths]


def current_levels(records: Sequence[BenchRecord]) -> NDArray[np.float64]:
    """Distinct current levels (A), sorted; currents within 1 mA are one level."""
    currents = np.sort([r.current_level_A for r in records])
    levels = [currents[0]]
    for value in currents[1:]:
        if value - levels[-1] > _LEVEL_TOLERANCE_A:
            levels.append(value)
    return np.asarray(levels)


def check_levels(records: Sequence[BenchRecord], what: str) -> NDArray[np.float64]:
    levels = current_levels(records)
    if levels.size < MIN_CURRENT_LEVELS:
        raise BenchDataError(
            f'{what}: {levels.size} current level(s) ({", ".join(f"{v:g} A" for v in levels)}); '
            f'the quadratic current laws of A and alpha need at least {MIN_CURRENT_LEVELS} '
            f'distinct current levels')
    return levels


#: Signals the force is linear in, per condition, in this order: x' (mm/s), z, x (mm), 1.
SIGNAL_V, SIGNAL_Z, SIGNAL_X, SIGNAL_ONE = range(4)


@dataclass
class Stacked:
    """
    All records end to end, in the paper's units, weighted, for the numba loop.

    Every (N,) array is the records concatenated; ``w`` is the residual weight
    1 / (range_c sqrt(N_c)) of each sample, and the ``w_*`` arrays are the
    signals times it. ``fixed_gram`` (n_cond, 4, 4) and ``fixed_rhs``
    (n_cond, 4) hold the per-condition sums of w^2 u_a u_b and w^2 u_a F
    over the signals u = (x', z, x, 1) that do not involve z; the z entries
    are filled for each trial by :func:`hysteresis_stats`.
    """

    disp_m: NDArray[np.float64]
    disp_mm: NDArray[np.float64]
    vel_mm_s: NDArray[np.float64]
    force_N: NDArray[np.float64]
    w: NDArray[np.float64]
    w_vel: NDArray[np.float64]
    w_disp: NDArray[np.float64]
    w_force: NDArray[np.float64]
    offsets: NDArray[np.int64]         # (n_cond + 1,) start of each condition
    counts: NDArray[np.int64]          # (n_cond,)
    current_A: NDArray[np.float64]     # (n_cond,)
    level_index: NDArray[np.int64]     # (n_cond,) index into levels_A
    levels_A: NDArray[np.float64]      # (n_levels,)
    fixed_gram: NDArray[np.float64]
    fixed_rhs: NDArray[np.float64]

    @property
    def n_conditions(self) -> int:
        return self.current_A.size


def stack_conditions(records: Sequence[BenchRecord], levels_A: NDArray[np.float64],
                     samples_per_cycle: int | None = None) -> Stacked:
    """Concatenate records, optionally decimated to about ``samples_per_cycle``."""
    parts: list[tuple[NDArray[np.float64], ...]] = []
    offsets = [0]
    for record in records:
        step = 1
        if samples_per_cycle and record.frequency_hz > 0:  # NaN (not a sine): keep all
            per_cycle = 1.0 / (record.frequency_hz * np.median(np.diff(record.time_s)))
            step = max(1, int(per_cycle // samples_per_cycle))
        index = np.arange(0, record.time_s.size, step)
        span = max(float(np.ptp(record.force_N)), 1e-9)
        parts.append((record.displacement_m[index], record.velocity_m_per_s[index],
                      record.force_N[index], np.full(index.size, 1.0 / (span * math.sqrt(
                          index.size)))))
        offsets.append(offsets[-1] + index.size)
    disp, vel, force, w = (np.concatenate(col) for col in zip(*parts))
    currents = np.array([r.current_level_A for r in records])
    level_index = np.array([int(np.argmin(np.abs(levels_A - c))) for c in currents])
    offsets_arr = np.asarray(offsets, dtype=np.int64)
    disp_mm, vel_mm_s = disp / M_PER_MM, vel / M_PER_MM
    w_vel, w_disp, w_force = w * vel_mm_s, w * disp_mm, w * force
    fixed = {SIGNAL_V: w_vel, SIGNAL_X: w_disp, SIGNAL_ONE: w}
    starts = offsets_arr[:-1]
    gram = np.zeros((len(records), 4, 4))
    rhs = np.zeros((len(records), 4))
    for a, ua in fixed.items():
        rhs[:, a] = np.add.reduceat(ua * w_force, starts)
        for b, ub in fixed.items():
            gram[:, a, b] = np.add.reduceat(ua * ub, starts)
    return Stacked(disp_m=disp, disp_mm=disp_mm, vel_mm_s=vel_mm_s, force_N=force, w=w,
                   w_vel=w_vel, w_disp=w_disp, w_force=w_force, offsets=offsets_arr,
                   counts=np.diff(offsets_arr), current_A=currents, level_index=level_index,
                   levels_A=levels_A, fixed_gram=gram, fixed_rhs=rhs)


# No on-disk cache for these two: numba's cache would not notice a change of kernels.z_step
# (another file) and would keep the old update; compiling takes under a second.
@njit(cache=False)
def hysteresis_z(disp_m, offsets, amplitude, beta, gamma, n, z_out):  # pragma: no cover - numba
    """Compute z along every condition from z = 0 (plant's update); coefficients per condition."""
    for c in range(offsets.size - 1):
        start = offsets[c]
        z = 0.0
        z_out[start] = 0.0
        for k in range(start + 1, offsets[c + 1]):
            z = z_step(z, disp_m[k] - disp_m[k - 1], gamma[c], beta[c], amplitude[c], n[c])
            z_out[k] = z


@njit(cache=False)
def hysteresis_stats(disp_m, w, w_vel, w_disp, w_force, offsets, amplitude, beta, gamma, n,
                     wz_out, stats):  # pragma: no cover - numba
    """Weighted z (w z) and, per condition, the sums of w z times (w z, w x', w x, w, w F)."""
    for c in range(offsets.size - 1):
        start = offsets[c]
        z = 0.0
        s_zz = 0.0
        s_zv = 0.0
        s_zx = 0.0
        s_z1 = 0.0
        s_zf = 0.0
        for k in range(start, offsets[c + 1]):
            if k > start:
                z = z_step(z, disp_m[k] - disp_m[k - 1], gamma, beta, amplitude[c], n)
            wz = w[k] * z
            wz_out[k] = wz
            s_zz += wz * wz
            s_zv += wz * w_vel[k]
            s_zx += wz * w_disp[k]
            s_z1 += wz * w[k]
            s_zf += wz * w_force[k]
        stats[c, 0] = s_zz
        stats[c, 1] = s_zv
        stats[c, 2] = s_zx
        stats[c, 3] = s_z1
        stats[c, 4] = s_zf


# --------------------------------------------------------------------------------------------
# Linear part: bounded least squares on the small Gram system
# --------------------------------------------------------------------------------------------

def project_linear(data: Stacked, amplitude: NDArray[np.float64], beta: float, gamma: float,
                   n: float, mapping: NDArray[np.float64], lower: NDArray[np.float64]
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """
    Variable projection: simulate z, solve the linear parameters, return them and the residual.

    Parameters
    ----------
    data : Stacked
        The records end to end, weighted (see :class:`Stacked`).
    amplitude : ndarray, shape (n_cond,)
        A of each condition (1/mm).
    beta, gamma, n : float
        Bouc-Wen shape parameters and exponent, shared by all conditions (paper's units).
    mapping : ndarray, shape (n_cond, 4, p)
        Per-condition coefficients of (x', z, x, 1) as a linear map of the p
        linear parameters.
    lower : ndarray, shape (p,)
        Lower bounds of the linear parameters (upper: none).

    Returns
    -------
    theta : ndarray, shape (p,)
    residual : ndarray, shape (N,)
        Weighted residual (F_model - F_measured) / (range_c sqrt(N_c)).

    """
    count = data.n_conditions
    wz = np.empty_like(data.w)
    stats = np.empty((count, 5))
    hysteresis_stats(data.disp_m, data.w, data.w_vel, data.w_disp, data.w_force, data.offsets,
                     np.ascontiguousarray(amplitude, dtype=float), float(beta), float(gamma),
                     float(n), wz, stats)
    gram = data.fixed_gram.copy()
    rhs = data.fixed_rhs.copy()
    gram[:, SIGNAL_Z, SIGNAL_Z] = stats[:, 0]
    for column, index in ((SIGNAL_V, 1), (SIGNAL_X, 2), (SIGNAL_ONE, 3)):
        gram[:, SIGNAL_Z, column] = gram[:, column, SIGNAL_Z] = stats[:, index]
    rhs[:, SIGNAL_Z] = stats[:, 4]
    total_gram = np.einsum('cap,cab,cbq->pq', mapping, gram, mapping)
    total_rhs = np.einsum('cap,ca->p', mapping, rhs)
    theta = bounded_gram_solve(total_gram, total_rhs, lower, np.full(lower.size, np.inf))
    coef = np.repeat(np.einsum('cap,p->ca', mapping, theta), data.counts, axis=0)
    residual = (coef[:, SIGNAL_V] * data.w_vel + coef[:, SIGNAL_Z] * wz
                + coef[:, SIGNAL_X] * data.w_disp
                + coef[:, SIGNAL_ONE] * data.w - data.w_force)
    return theta, residual
