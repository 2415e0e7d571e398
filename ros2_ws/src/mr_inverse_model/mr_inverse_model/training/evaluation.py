# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Test-set figures of an inverse model: current error, force tracking, clamping (NumPy only).

* **RMS current error** (A): the run-time model (:mod:`.runtime`) is run over
  every test run from a reset, sample by sample as in the loop, and its
  current is compared with the current that produced the force (the paper's
  0.0236 A Elman / 0.0301 A BP figure).
* **Force tracking** (N): the predicted currents drive the forward Bouc-Wen
  model along the test trajectory (same strokes and stroke rates, the
  hysteretic variable z evolving under the *predicted* current from the
  same rest state); the produced force is compared with the requested one,
  the force in the data. With the true current this reproduces the data's
  force exactly, which :func:`produced_force` callers can check.
* **Clamped fraction**: how often the raw network output left [0, I_max].

Figures are given for the network alone (``enforce_force_band=False``, the
paper's measure) and with the quasi-static force band rules on.
"""
from __future__ import annotations

import math

from mr_damper_plant import BoucWenDamper, DamperParams, load_damper
from mr_damper_plant.kernels import z_step
from numba import njit
import numpy as np
from numpy.typing import NDArray

from .dataset import InverseDataset
from ..runtime import (BPInverse, DECISION_BAND_MAX, DECISION_BAND_ZERO, DECISION_CLAMPED,
                       ElmanInverse, NetworkInverse)
from ..weight_files import InverseWeights

__all__ = ['predict_split', 'produced_force', 'rms', 'error_by_stroke_rate', 'evaluate_weights',
           'RATE_BANDS_M_PER_S']


def rms(x: NDArray[np.float64]) -> float:
    """Root mean square over all elements."""
    x = np.asarray(x, dtype=float)
    return float(np.sqrt(np.mean(x * x)))


def predict_split(model: NetworkInverse, split: InverseDataset
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.int8]]:
    """
    Run a run-time model over every run of a split, from a reset, one sample per call.

    Parameters
    ----------
    model : NetworkInverse
        Built with ``batch == split.n_runs``.
    split : InverseDataset
        The runs to predict (stroke, stroke rate and force of every sample).

    Returns
    -------
    current, raw_output : ndarray, shape (n_runs, n_steps)
        Returned current (A) and network output before clamping (A).
    decision : ndarray of int8, shape (n_runs, n_steps)
        ``DECISION_*`` code of every sample.

    """
    if model.batch != split.n_runs:
        raise ValueError(f'model batch {model.batch} != number of runs {split.n_runs}')
    model.reset()
    shape = (split.n_runs, split.n_steps)
    current, raw = np.empty(shape), np.empty(shape)
    decision = np.empty(shape, dtype=np.int8)
    x = np.ascontiguousarray(split.stroke_m.T)
    v = np.ascontiguousarray(split.stroke_rate_m_per_s.T)
    f = np.ascontiguousarray(split.force_N.T)
    for k in range(split.n_steps):
        current[:, k] = model.predict(x[k], v[k], f[k])
        raw[:, k] = model.last_raw_output
        decision[:, k] = model.last_decision
    return current, raw, decision


@njit(cache=True)
def _z_history(stroke, amp, beta, gamma, n):
    """Return z along (n_runs, n_steps) strokes from rest (z = 0 at stroke 0 before sample 0)."""
    runs, steps = stroke.shape
    z = np.empty((runs, steps))
    for r in range(runs):
        z_now = 0.0
        previous = 0.0
        for k in range(steps):
            z_now = z_step(z_now, stroke[r, k] - previous, gamma[r, k], beta[r, k], amp[r, k],
                           n[r, k])
            z[r, k] = z_now
            previous = stroke[r, k]
    return z


def produced_force(split: InverseDataset, current_A: NDArray[np.float64],
                   damper_params: DamperParams | None = None) -> NDArray[np.float64]:
    """
    Force (N) the damper gives along the split's trajectory under ``current_A``.

    The trajectory starts from rest (stroke 0, z = 0), as the data does; at
    sample k the current of sample k is in effect over the step that ends at
    k (the plant's convention).

    Parameters
    ----------
    split : InverseDataset
        The runs whose stroke trajectory the damper follows.
    current_A : ndarray, shape (n_runs, n_steps)
        Coil current (A) of every sample.
    damper_params : DamperParams, optional
        Default: the paper's Table 2.

    Returns
    -------
    ndarray, shape (n_runs, n_steps)

    """
    damper = BoucWenDamper(load_damper() if damper_params is None else damper_params)
    coeffs = damper.coefficients(current_A)
    shape = np.shape(current_A)
    z = _z_history(np.ascontiguousarray(split.stroke_m),
                   *(np.ascontiguousarray(np.broadcast_to(a, shape)) for a in (
                       coeffs.A_per_mm, coeffs.beta_per_mm, coeffs.gamma_per_mm, coeffs.n)))
    return BoucWenDamper.force(split.stroke_m, split.stroke_rate_m_per_s, z, coeffs)


#: Stroke-rate bands (m/s) of the error breakdown: near reversals the current hardly shows
#: in the force (z has not settled), above ~0.05 m/s the inverse is well posed.
RATE_BANDS_M_PER_S = ((0.0, 0.01), (0.01, 0.05), (0.05, math.inf))


def error_by_stroke_rate(error_A: NDArray[np.float64], stroke_rate_m_per_s: NDArray[np.float64]
                         ) -> list[dict]:
    """RMS current error (A) and sample fraction in each band of |stroke rate|."""
    speed = np.abs(stroke_rate_m_per_s)
    out = []
    for low, high in RATE_BANDS_M_PER_S:
        mask = (speed >= low) & (speed < high)
        out.append({'abs_stroke_rate_m_per_s': [low, high if math.isfinite(high) else None],
                    'fraction': float(np.mean(mask)),
                    'rms_current_error_A': rms(error_A[mask]) if np.any(mask) else None})
    return out


def evaluate_weights(weights: InverseWeights, split: InverseDataset,
                     damper_params: DamperParams | None = None) -> dict:
    """
    All test-set figures of one model, without and with the force band.

    Returns
    -------
    dict
        ``rms_current_error_A``, ``max_abs_current_error_A``,
        ``force_tracking_rms_N``, ``force_tracking_relative`` (RMS error / RMS
        requested force), ``clamped_fraction`` (raw output outside [0, I_max]),
        ``clamped_low_fraction``, ``clamped_high_fraction``,
        ``rms_current_error_by_run_A`` (one per run, in scenario order),
        ``rms_current_error_by_stroke_rate`` (see :func:`error_by_stroke_rate`), and
        ``with_force_band``: the same current and force figures with the band
        rules on, plus ``band_zero_fraction`` and ``band_max_fraction``.
        Also ``arrays``: the predicted currents (not JSON; for plots).

    """
    cls = ElmanInverse if weights.architecture == 'elman' else BPInverse
    out: dict = {}
    arrays: dict = {}
    for band in (False, True):
        model = cls(weights, batch=split.n_runs, enforce_force_band=band)
        current, raw, decision = predict_split(model, split)
        force = produced_force(split, current, damper_params)
        figures = {
            'rms_current_error_A': rms(current - split.current_A),
            'max_abs_current_error_A': float(np.max(np.abs(current - split.current_A))),
            'force_tracking_rms_N': rms(force - split.force_N),
            'force_tracking_relative': rms(force - split.force_N) / rms(split.force_N),
        }
        figures['rms_current_error_by_run_A'] = [rms(row) for row in current - split.current_A]
        figures['rms_current_error_by_stroke_rate'] = error_by_stroke_rate(
            current - split.current_A, split.stroke_rate_m_per_s)
        if band:
            figures['band_zero_fraction'] = float(np.mean(decision == DECISION_BAND_ZERO))
            figures['band_max_fraction'] = float(np.mean(decision == DECISION_BAND_MAX))
            out['with_force_band'] = figures
            arrays['current_band'] = current
        else:
            figures['clamped_fraction'] = float(np.mean(decision == DECISION_CLAMPED))
            figures['clamped_low_fraction'] = float(np.mean(raw < 0.0))
            figures['clamped_high_fraction'] = float(np.mean(raw > weights.current_max_A))
            out.update(figures)
            arrays['current'] = current
            arrays['raw_output'] = raw
            arrays['force'] = force
    out['arrays'] = arrays
    return out
