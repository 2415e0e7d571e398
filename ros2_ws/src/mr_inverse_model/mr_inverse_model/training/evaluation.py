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
* **Sensitivity** |dF/dI| (N/A): how much the force of a sample moves per
  ampere of the current in effect over its step, from the true hysteretic
  state before the step (:func:`current_sensitivity`). Where it is small the
  current hardly shows in the force and no inverse can recover it; the
  **sensitivity-weighted current error** (A) weights each sample's squared
  error by |dF/dI| and is reported beside the paper's plain RMS, with the RMS
  error per band of |dF/dI| (:data:`SENSITIVITY_BANDS_N_PER_A`).
* **Per road class** (:func:`evaluate_by_road_class`): the same figures on
  the runs of :func:`~.dataset.road_class_scenarios` (ISO 8608 classes A-E,
  10-30 m/s, both installation ratios), one split per class.

Figures are given for the network alone (``enforce_force_band=False``, the
paper's measure) and with the quasi-static force band rules on.
"""
from __future__ import annotations

import math

from mr_damper_plant import BoucWenDamper, DamperParams, load_damper
from mr_damper_plant.damper import M_PER_MM, z_update
from mr_damper_plant.kernels import z_step
from mr_damper_plant.spencer import damper_for, spencer_run, spencer_update, SpencerDamper
from numba import njit
import numpy as np
from numpy.typing import NDArray

from .dataset import generate_split, InverseDataset, road_class_scenarios
from ..runtime import (BPInverse, DECISION_BAND_MAX, DECISION_BAND_ZERO, DECISION_CLAMPED,
                       ElmanInverse, NetworkInverse)
from ..weight_files import ForceBandCoefficients, InverseWeights

__all__ = ['predict_split', 'produced_force', 'rms', 'error_by_stroke_rate', 'evaluate_weights',
           'RATE_BANDS_M_PER_S', 'SENSITIVITY_BANDS_N_PER_A', 'current_sensitivity',
           'weighted_rms', 'error_by_sensitivity', 'evaluate_by_road_class', 'class_splits',
           'CLASS_FIGURES', 'constant_weights']


def constant_weights(current_A: float, damper_params: DamperParams | None = None
                     ) -> InverseWeights:
    """
    Return a 3-2-1 BP network whose raw output is ``current_A`` whatever the input.

    A reference for evaluations (an inverse that always answers 0 A turns any force
    law into passive); the force band is the damper's (default the paper's Table 2).
    """
    arrays = {'W1': np.zeros((2, 3)), 'b_h': np.zeros(2), 'W3': np.zeros((1, 2)),
              'b_o': np.array([current_A]), 'input_mean': np.zeros(3),
              'input_std': np.ones(3), 'output_mean': np.asarray(0.0),
              'output_std': np.asarray(1.0)}
    damper = BoucWenDamper(load_damper() if damper_params is None else damper_params)
    band = ForceBandCoefficients.from_band(damper.quasi_static_band())
    return InverseWeights.from_arrays('bp', arrays, current_max_A=damper.params.current_max_A,
                                      force_band=band)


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


def _spencer_states(split: InverseDataset, current: NDArray[np.float64], damper: SpencerDamper):
    """(z, w (mm), coefficients) of a Spencer damper along the split's runs from rest."""
    shape = (split.n_runs, split.n_steps + 1)
    coeffs = damper.coefficients(np.broadcast_to(current, (split.n_runs, split.n_steps)))
    runs = (split.n_runs, split.n_steps)
    padded = [np.ascontiguousarray(np.concatenate(
        [np.zeros((split.n_runs, 1)), np.broadcast_to(getattr(coeffs, f), runs)],
        axis=1).reshape(-1)) for f in ('c0_N_s_per_mm', 'c1_N_s_per_mm', 'k0_N_per_mm',
                                       'alpha_N', 'A_per_mm', 'beta_per_mm', 'gamma_per_mm',
                                       'n')]
    x_mm = np.concatenate([np.zeros((split.n_runs, 1)), split.stroke_m / M_PER_MM], axis=1)
    starts = np.arange(0, x_mm.size + 1, shape[1], dtype=np.int64)
    z = np.empty(x_mm.size)
    w = np.empty(x_mm.size)
    spencer_run(np.ascontiguousarray(x_mm.reshape(-1)), float(split.dt_s), starts, *padded,
                0.0, 0.0, z, w)
    return z.reshape(shape)[:, 1:], w.reshape(shape)[:, 1:], coeffs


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
    damper = damper_for(load_damper() if damper_params is None else damper_params)
    if isinstance(damper, SpencerDamper):
        z, w, coeffs = _spencer_states(split, current_A, damper)
        return SpencerDamper.force(split.stroke_m, split.stroke_rate_m_per_s, z, w, coeffs)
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


#: Bands of |dF/dI| (N/A) of the sensitivity breakdown: below 30 N/A the current hardly
#: shows in the force (just after a stroke reversal), above 100 N/A it is well posed.
SENSITIVITY_BANDS_N_PER_A = ((0.0, 30.0), (30.0, 100.0), (100.0, math.inf))
#: Half-width (A) of the central difference of :func:`current_sensitivity`.
SENSITIVITY_STEP_A = 0.01


def current_sensitivity(split: InverseDataset, damper_params: DamperParams | None = None,
                        step_A: float = SENSITIVITY_STEP_A) -> NDArray[np.float64]:
    """
    |dF/dI| (N/A) of every sample: the force's change per ampere of the current in effect.

    The force of sample k is the forward model's after the step that ends at
    k, from the true hysteretic state before it (the data's z of sample k - 1,
    0 before the first) over the recorded stroke increment; the derivative is
    a central difference of ``step_A`` around the recorded current, one-sided
    at 0 A and I_max.

    Parameters
    ----------
    split : InverseDataset
        Recorded runs (stroke m, stroke rate m/s, current A, z).
    damper_params : DamperParams, optional
        Default: the paper's Table 2.
    step_A : float
        Half-width of the difference (A).

    Returns
    -------
    ndarray, shape (n_runs, n_steps)
        |dF/dI| in N/A.

    """
    damper = damper_for(load_damper() if damper_params is None else damper_params)
    z_before = np.concatenate([np.zeros((split.n_runs, 1)), split.z[:, :-1]], axis=1)
    increment = np.diff(split.stroke_m, axis=1, prepend=0.0)
    low = np.clip(split.current_A - step_A, 0.0, damper.current_max_A)
    high = np.clip(split.current_A + step_A, 0.0, damper.current_max_A)
    if isinstance(damper, SpencerDamper):
        # The element stretch w is not recorded: it is replayed under the recorded command.
        _, w, _ = _spencer_states(split, split.current_A, damper)
        w_before = np.concatenate([np.zeros((split.n_runs, 1)), w[:, :-1]], axis=1)

        def spencer_force_at(current):
            coeffs = damper.coefficients(current)
            z, w_new = spencer_update(z_before, w_before, increment / M_PER_MM, split.dt_s,
                                      coeffs)
            return SpencerDamper.force(split.stroke_m, split.stroke_rate_m_per_s, z, w_new,
                                       coeffs)

        return np.abs(spencer_force_at(high) - spencer_force_at(low)) / np.maximum(
            high - low, 1e-12)

    def force_at(current):
        coeffs = damper.coefficients(current)
        z = z_update(z_before, increment, coeffs)
        return BoucWenDamper.force(split.stroke_m, split.stroke_rate_m_per_s, z, coeffs)

    return np.abs(force_at(high) - force_at(low)) / np.maximum(high - low, 1e-12)


def weighted_rms(error: NDArray[np.float64], weight: NDArray[np.float64]) -> float:
    """sqrt(sum(w e^2) / sum(w)): the RMS of ``error`` with non-negative weights ``weight``."""
    error, weight = np.asarray(error, dtype=float), np.asarray(weight, dtype=float)
    return float(np.sqrt(np.sum(weight * error * error) / np.sum(weight)))


def error_by_sensitivity(error_A: NDArray[np.float64], sensitivity_N_per_A: NDArray[np.float64]
                         ) -> list[dict]:
    """RMS current error (A) and sample fraction in each band of |dF/dI| (N/A)."""
    out = []
    for low, high in SENSITIVITY_BANDS_N_PER_A:
        mask = (sensitivity_N_per_A >= low) & (sensitivity_N_per_A < high)
        out.append({'abs_dF_dI_N_per_A': [low, high if math.isfinite(high) else None],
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
        ``rms_current_error_by_stroke_rate`` (see :func:`error_by_stroke_rate`),
        ``sensitivity_weighted_current_error_A`` (:func:`weighted_rms` with
        |dF/dI| as the weight), ``rms_current_error_by_sensitivity`` (see
        :func:`error_by_sensitivity`), ``force_rms_N`` (RMS requested force), and
        ``with_force_band``: the same current and force figures with the band
        rules on, plus ``band_zero_fraction`` and ``band_max_fraction``.
        Also ``arrays``: the predicted currents (not JSON; for plots).

    """
    cls = ElmanInverse if weights.architecture == 'elman' else BPInverse
    sensitivity = current_sensitivity(split, damper_params)
    out: dict = {'force_rms_N': rms(split.force_N)}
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
        figures['sensitivity_weighted_current_error_A'] = weighted_rms(
            current - split.current_A, sensitivity)
        figures['rms_current_error_by_sensitivity'] = error_by_sensitivity(
            current - split.current_A, sensitivity)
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


#: Figures of :func:`evaluate_weights` kept per road class (network alone and with the band).
CLASS_FIGURES = ('force_tracking_rms_N', 'force_tracking_relative', 'force_rms_N',
                 'rms_current_error_A', 'sensitivity_weighted_current_error_A')


def evaluate_by_road_class(weights: InverseWeights, duration_s: float,
                           damper_params: DamperParams | None = None,
                           classes: str = 'ABCDE', splits: dict | None = None) -> dict:
    """
    Force tracking and current error of one model on every road class (A-E, 10-30 m/s).

    Parameters
    ----------
    weights : InverseWeights
        The model.
    duration_s : float
        Length of every run (s).
    damper_params : DamperParams, optional
        Default: the paper's Table 2.
    classes : str
        ISO 8608 classes to run, one letter each.
    splits : dict, optional
        Already generated splits by class (from an earlier call's ``'splits'``
        or :func:`class_splits`), so several models share one data set.

    Returns
    -------
    dict
        ``{class: {figure: value, ..., 'with_force_band': {...}}}`` for the
        :data:`CLASS_FIGURES`, plus ``force_tracking_relative_by_class``
        (``{class: RMS force error / RMS requested force}``, network alone) and
        ``scenarios`` (per class, the runs).

    """
    splits = class_splits(duration_s, damper_params, classes) if splits is None else splits
    by_class = {}
    for road_class, split in splits.items():
        figures = evaluate_weights(weights, split, damper_params)
        entry = {name: figures[name] for name in CLASS_FIGURES}
        entry['with_force_band'] = {name: figures['with_force_band'][name]
                                    for name in CLASS_FIGURES if name != 'force_rms_N'}
        by_class[road_class] = entry
    return {'by_road_class': by_class,
            'force_tracking_relative_by_class': {c: by_class[c]['force_tracking_relative']
                                                 for c in by_class},
            'scenarios': {c: [vars(s) for s in split.scenarios] for c, split in splits.items()}}


def class_splits(duration_s: float, damper_params: DamperParams | None = None,
                 classes: str = 'ABCDE') -> dict[str, InverseDataset]:
    """One split per road class from :func:`~.dataset.road_class_scenarios`."""
    return {c: generate_split(road_class_scenarios(c), duration_s, damper_params=damper_params)
            for c in classes}
