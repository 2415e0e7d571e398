# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Fit a family (:mod:`~mr_damper_plant.identification.record_families`) to record parts; score.

Starts: a seeded Latin-hypercube of candidates scored on the records
decimated to about 1 kHz, least squares from the best few there, the winner
refined on all samples. The residual is ``(F_model - F) / (rms_r sqrt(N_r))``
per scored sample of record r (rms about the mean), so every record counts
the same.

Every simulated part starts from z = 0 (w = 0): its first ``burn_in_s``
seconds are simulated but not scored, long enough for the hysteresis to
forget its start. Samples screened out
(:mod:`~mr_damper_plant.identification.screening`) are simulated but neither
fitted nor scored.

NRMSE: ``nrmse_rms = rms(F_model - F) / rms(F - mean F)`` and
``nrmse_range = rms(F_model - F) / (max F - min F)``, pooled over the scored
samples.
"""
from __future__ import annotations

from dataclasses import replace
import time as _time
from typing import Any, Sequence

from mr_common.progress import Progress
import numpy as np
from numpy.typing import NDArray
from scipy.stats import qmc

from .bench import _sine_fit, BenchDataError, BenchRecord
from .condition_fit import holdout_split
from .numerics import bounded_least_squares
from .record_families import family as _family, segments as _segments
from .records import Record
from ..params import DamperParams, ParameterError
from ..spencer import driver_lag, simulate_record_force

__all__ = ['fit_family', 'fit_steps', 'score', 'holdout_parts', 'Part']

#: (record index, first sample, stop sample) of a part of a record.
Part = tuple[int, int, int]
#: Sample rate the multi-start stage decimates to (Hz).
_COARSE_RATE_HZ = 1000.0
#: (multi-start candidates, starts refined), by ``quick``.
_STARTS = {False: (48, 4), True: (16, 2)}


def fit_steps(quick: bool = False) -> int:
    """Progress steps of one :func:`fit_family`: candidates, refined starts, the final fit."""
    n_candidates, n_refine = _STARTS[bool(quick)]
    return n_candidates + n_refine + 1


def fit_family(name: str, records: Sequence[Record], parts: Sequence[Part],
               burn_in_s: float, u_max: float, quick: bool = False, seed: int = 0,
               usable: Sequence[NDArray[np.bool_]] | None = None,
               progress: Progress | None = None) -> tuple[DamperParams, dict[str, Any]]:
    """
    Fit one family on the given (record, first, stop) parts.

    ``usable`` (one boolean array per record) leaves screened samples unfitted;
    ``progress`` counts :func:`fit_steps` steps: each multi-start candidate, each refined
    start and the final fit (:mod:`mr_common.progress`).

    Returns
    -------
    params : DamperParams
    info : dict
        cost (sum over records of NRMSE_rms^2 on the fitted part), starts, evaluations.

    """
    started = _time.perf_counter()
    family = _family(name, u_max)
    dt = float(np.median([r.dt_s for r in records]))
    step = max(1, int(round(1.0 / (_COARSE_RATE_HZ * dt))))
    full = _segments(records, parts, burn_in_s, u_max, usable=usable)
    coarse = (_segments(records, parts, burn_in_s, u_max, step, usable)
              if step > 1 else full)

    def residual(p, data):
        return np.concatenate([family.solve(p, data)[1], family.prior(p)])

    shown = Progress('', '', enabled=False) if progress is None else progress
    n_candidates, n_refine = _STARTS[bool(quick)]
    sampler = qmc.LatinHypercube(d=family.lower.size, seed=seed)
    candidates = qmc.scale(sampler.random(n_candidates), family.box_lower, family.box_upper)
    costs = []
    shown.stage(f'{name}: {n_candidates} multi-start candidates')
    for c in candidates:
        r = residual(c, coarse)
        costs.append(float(np.dot(r, r)) if np.all(np.isfinite(r)) else np.inf)
        shown.update(1)
    best_idx = np.argsort(costs)[:n_refine]
    shown.stage(f'{name}: refining the best {n_refine} starts')
    fits = []
    for i in best_idx:
        fits.append(bounded_least_squares(lambda p: residual(p, coarse), candidates[i],
                                          family.lower, family.upper, 30 if quick else 80, 1e-8))
        shown.update(1)
    best = min(fits, key=lambda f: f.cost)
    shown.stage(f'{name}: the final fit on every sample')
    final = bounded_least_squares(lambda p: residual(p, full), best.x, family.lower,
                                  family.upper, 15 if quick else 40, 1e-10)
    shown.update(1)
    theta, res = family.solve(final.x, full)
    command = records[0].command_kind
    try:
        params = family.params(final.x, theta, command)
        if all(r.constant_command for r in records):
            # A constant command leaves the lag unseen (each record starts in steady state).
            params = replace(params, lag_rate_per_s=0.0, lag_fall_rate_per_s=0.0)
    except ParameterError as exc:
        raise BenchDataError(f'the identified {name} laws are not physical ({exc}); the data do '
                             f'not determine a valid damper') from None
    return params, {'cost': float(np.dot(res, res)), 'starts': int(n_refine),
                    'candidates': int(n_candidates), 'coarse_step': step,
                    'nfev': int(sum(f.nfev for f in fits) + final.nfev + n_candidates),
                    'wall_time_s': _time.perf_counter() - started}


def score(params: DamperParams, records: Sequence[Record], parts: Sequence[Part],
          burn_in_s: float, usable: Sequence[NDArray[np.bool_]] | None = None
          ) -> dict[str, Any]:
    """
    NRMSE of ``params`` on the parts, each simulated from z = 0 (w = 0), burn-in unscored.

    ``usable`` (one boolean array per record) leaves screened samples unscored.

    The lag runs over each record's whole command (an input, known throughout),
    so the effective command at the start of a part is exact.

    Returns
    -------
    dict
        ``nrmse_rms``, ``nrmse_range`` pooled, ``per_record`` list, ``samples`` scored,
        and ``model_N`` / ``measured_N`` / ``mask`` lists per part (for plots; not JSON).

    """
    errors, measured, rows, traces = [], [], [], []
    for r, first, stop in parts:
        rec = records[r]
        u = driver_lag(rec.command, rec.dt_s, params.lag_rate_per_s,
                       params.lag_fall_rate_per_s)[first:stop]
        sl = slice(first, stop)
        model = simulate_record_force(params, rec.time_s[sl], rec.displacement_m[sl],
                                      rec.velocity_m_per_s[sl], u, apply_lag=False)
        mask = rec.time_s[sl] - rec.time_s[first] >= burn_in_s - 1e-12
        if usable is not None:
            mask &= usable[r][sl]
        err = (model - rec.force_N[sl])[mask]
        meas = rec.force_N[sl][mask]
        errors.append(err)
        measured.append(meas)
        rows.append({'name': rec.name, 'samples': int(mask.sum()),
                     'nrmse_rms': _ratio(err, np.std(meas) if meas.size else 0.0),
                     'nrmse_range': _ratio(err, np.ptp(meas) if meas.size else 0.0)})
        traces.append((r, first, stop, model, mask))
    err_all = np.concatenate(errors)
    meas_all = np.concatenate(measured)
    return {'nrmse_rms': _ratio(err_all, np.std(meas_all) if meas_all.size else 0.0),
            'nrmse_range': _ratio(err_all, np.ptp(meas_all) if meas_all.size else 0.0),
            'samples': int(err_all.size), 'per_record': rows, '_traces': traces}


def _ratio(err: NDArray[np.float64], scale: float) -> float:
    if err.size == 0:
        return float('nan')
    return float(np.sqrt(np.mean(err ** 2)) / max(float(scale), 1e-12))


def holdout_parts(records: Sequence[Record], mode: str, fraction: float
                  ) -> tuple[list[Part], list[Part], str]:
    """Fit and held-out parts of ``mode`` (``tail``, or a condition split), and a description."""
    if mode == 'tail':
        fit, held = [], []
        for i, r in enumerate(records):
            cut = int(round((1.0 - fraction) * r.time_s.size))
            fit.append((i, 0, cut))
            held.append((i, cut, r.time_s.size))
        return fit, held, f'tail:{fraction:g} (fit on the first {1 - fraction:.0%} of each ' \
                          f'record, score on the last {fraction:.0%})'
    # Condition sets: the split by amplitude/frequency, whole records.
    proxies = []
    for r in records:
        frequency, amplitude = _sine_fit(r.time_s, r.displacement_m, r.velocity_m_per_s)
        proxies.append(BenchRecord(r.time_s, r.displacement_m, r.velocity_m_per_s, r.command,
                                   r.force_N, r.name, amplitude, frequency))
    fit_idx, held_idx, text = holdout_split(proxies, mode)
    whole = [(i, 0, r.time_s.size) for i, r in enumerate(records)]
    if not held_idx:
        return whole, [], text
    return [whole[i] for i in fit_idx], [whole[i] for i in held_idx], text
