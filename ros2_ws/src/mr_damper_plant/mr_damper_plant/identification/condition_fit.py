# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Bouc-Wen identification from constant-current bench conditions, as in the paper's section 2.3.

The fit itself; :mod:`~mr_damper_plant.identification.condition_report`
writes the YAML, the report and the plots, and
:mod:`~mr_damper_plant.identification.identify` is the command line.

It fits the model of the paper's Eq. (1) with the current laws of its Table 2 to a set of
constant-current bench conditions (at least three current levels); the command, its inputs
and outputs, and where records with a varying drive go are described in
:mod:`~mr_damper_plant.identification.identify`.

Model and the one thing the data cannot tell
--------------------------------------------
In the paper's units (x in mm, x' in mm/s)::

    F  = c0 x' + k0 x - k0 x0 + alpha z
    z' = -gamma |x'| z |z|^(n-1) - beta x' |z|^n + A x'

Scaling z by lam > 0 while A -> lam A, alpha -> alpha / lam and
(gamma, beta) -> lam^(1-n) (gamma, beta) leaves the force unchanged at every
instant (so does the plant's z update: exactly for n = 1, to rounding near
z = 0 otherwise). So only the
product "alpha times the saturated |z|" -- the hysteretic force -- is fixed by
data, not A and alpha apart. The fit therefore chooses the gauge
``A(0 A) = gamma + beta``, i.e. z saturates at |z| = 1 at 0 A, so ``alpha``
at 0 A is the hysteretic force in N. ``--A0`` re-expresses the result with
another A(0) (force unchanged), e.g. ``--A0 41.96`` for the paper's gauge.
For n = 1 the split of the current dependence between A(I) and alpha(I) is
equally free; the fit starts from the balanced split (both laws proportional
to one quadratic q(I), with q^2 the hysteretic force) and keeps it unless
the data (n != 1) say otherwise.

Stages (each a bounded ``scipy.optimize.least_squares``)
--------------------------------------------------------
The force is linear in c0, alpha, k0 and the preload ``-k0 x0`` once z is
known, so every stage is a variable projection: the optimiser moves only the
parameters that shape z (gamma, beta/gamma, n and the A law); for each trial
the linear parameters are solved exactly by bounded linear least squares
(c0, alpha, k0 >= 0). z is simulated for all conditions at once by a numba
loop over the plant's own update (:func:`mr_damper_plant.kernels.z_step`).

1. **Per current level** (the paper's preliminary identification): c0 and
   alpha free per current level (A per level is fixed by the gauge above,
   which is exact for n = 1), gamma, beta, n, k0 and x0 shared. Several
   starts: a coarse grid over (gamma, beta/gamma, n) on decimated data, then
   ``least_squares`` from the best few, the winner refined on all data.
2. **Current laws** (Table 2): c0 linear in I fitted to the per-level c0;
   A and alpha quadratic by the balanced split of the per-level hysteretic
   force; the rest constants.
3. **Joint refinement** of every law coefficient over all conditions (the
   12 numbers of Table 2 less the gauge): from the stage-2 laws and from a
   constant-A start on decimated data; the second is taken only if its
   cost is lower by more than 0.1 %; the chosen one is refined on all data.

On the paper's 30 conditions at 1 kHz (105 k samples) one identification
takes about 6-8 s on two cores, the command with its held-out fit 11-12 s.

The residual of every stage is ``(F_model - F_measured) / (range_c sqrt(N_c))``
per sample of condition c, so the cost is the sum over conditions of NRMSE^2
and every condition counts the same, whatever its force level or length.
Each record is assumed to start at z = 0 (the bench's protocol).

NRMSE definition
----------------
``NRMSE_c = sqrt(mean((F_model - F_measured)^2)) / (max F_measured - min F_measured)``
over every sample of condition c, the model driven by the measured
displacement and velocity from z = 0. With noisy data it includes the noise:
a perfect model scores ``sigma / range``.

Held-out check (the paper's Figure 8)
-------------------------------------
The parameters written are fitted on all the data. Separately, the same
identification is fitted on one part and scored on the rest: by default
(``--holdout auto``) on every amplitude but the largest, scored on the
largest (e.g. fit on 5 mm, validate on 10 mm); ``frequency`` holds out the
highest frequency; ``none`` skips it.

Bad input (missing directory, no CSV files, a missing column, NaN rows,
time not strictly increasing, fewer than three current levels, ...) raises
:class:`~mr_damper_plant.identification.bench.BenchDataError`; :func:`main` prints it on
stderr and exits with status 2.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
import time as _time
from typing import Any, Sequence

from mr_common.progress import Progress
import numpy as np
from numpy.typing import NDArray

from .bench import BenchDataError, BenchRecord
from .condition_data import (check_levels, current_levels, hysteresis_z, load_bench_dir,
                             MIN_CURRENT_LEVELS, project_linear, SIGNAL_ONE, SIGNAL_V, SIGNAL_X,
                             SIGNAL_Z, stack_conditions, Stacked)
from .numerics import bounded_least_squares, lagrange, quadratic_through
from ..damper import BoucWenDamper, M_PER_MM
from ..params import DamperParams, ParameterError

__all__ = [
    'BenchDataError', 'MIN_CURRENT_LEVELS', 'IdentificationResult', 'load_bench_dir',
    'current_levels', 'identify', 'simulate_force', 'nrmse', 'evaluate', 'holdout_split',
    'rescale_gauge', 'hysteretic_force_N', 'IDENTIFY_STEPS',
]

#: Progress steps of one :func:`identify` (its three stages).
IDENTIFY_STEPS = 3

#: Bounds of the shape parameters: gamma (1/mm), beta / gamma, n.
_GAMMA_BOUNDS = (1e-2, 1e4)
_RATIO_BOUNDS = (-0.9, 1.0)   # gamma >= |beta| and gamma + beta > 0 (DamperParams.validate)
_N_BOUNDS = (1.0, 5.0)
#: Bounds of the A law's values relative to A(0) at I_max / 2 and I_max.
_G_BOUNDS = (0.05, 20.0)
#: Weight of the prior that pins the A law where the data are blind to it (n = 1).
_A_LAW_PRIOR_WEIGHT = 1e-3
#: Samples per cycle kept for the multi-start grid (speed; the winner is refined on all data).
_COARSE_SAMPLES_PER_CYCLE = 200
#: Samples per cycle fitted in quick mode (every sample otherwise).
_QUICK_SAMPLES_PER_CYCLE = 250


def _shape(p: NDArray[np.float64]) -> tuple[float, float, float]:
    """(gamma, beta, n) from the optimiser's (log gamma, beta / gamma, n)."""
    gamma = float(np.exp(p[0]))
    return gamma, float(p[1]) * gamma, float(p[2])


_SHAPE_LOWER = [math.log(_GAMMA_BOUNDS[0]), _RATIO_BOUNDS[0], _N_BOUNDS[0]]
_SHAPE_UPPER = [math.log(_GAMMA_BOUNDS[1]), _RATIO_BOUNDS[1], _N_BOUNDS[1]]


# --------------------------------------------------------------------------------------------
# Stage 1: per current level, shared shape
# --------------------------------------------------------------------------------------------

def _stage1_mapping(data: Stacked) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Linear parameters (c0 of each level, alpha of each level, k0, preload) and their bounds."""
    n_levels = data.levels_A.size
    mapping = np.zeros((data.n_conditions, 4, 2 * n_levels + 2))
    rows = np.arange(data.n_conditions)
    mapping[rows, SIGNAL_V, data.level_index] = 1.0
    mapping[rows, SIGNAL_Z, n_levels + data.level_index] = 1.0
    mapping[:, SIGNAL_X, -2] = 1.0
    mapping[:, SIGNAL_ONE, -1] = 1.0
    lower = np.zeros(2 * n_levels + 2)
    lower[-1] = -np.inf  # the preload has either sign
    return mapping, lower


def _stage1_solve(p: NDArray[np.float64], data: Stacked
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    gamma, beta, n = _shape(p)
    mapping, lower = _stage1_mapping(data)
    # Gauge: A = gamma + beta at every level, so z saturates at 1 (alpha = hysteretic force).
    return project_linear(data, np.full(data.n_conditions, gamma + beta), beta, gamma, n, mapping,
                          lower)


def _stage1(full: Stacked, coarse: Stacked, n_starts: int) -> dict[str, Any]:
    def residual(p: NDArray[np.float64], data: Stacked) -> NDArray[np.float64]:
        return _stage1_solve(p, data)[1]

    # Several starts: a coarse grid of cost on decimated data, least_squares from the best few.
    grid = [np.array([math.log(g), r, n]) for g in np.geomspace(0.1, 1000.0, 9)
            for r in (0.0, 0.5, -0.5) for n in (1.0001, 1.5, 2.0)]
    grid_cost = [float(np.sum(residual(p, coarse) ** 2)) for p in grid]
    starts = [grid[i] for i in np.argsort(grid_cost)[:n_starts]]
    fits = [bounded_least_squares(lambda p: residual(p, coarse), s, _SHAPE_LOWER, _SHAPE_UPPER,
                                  60, 1e-8) for s in starts]
    best = min(fits, key=lambda f: f.cost)
    fit = bounded_least_squares(lambda p: residual(p, full), best.x, _SHAPE_LOWER, _SHAPE_UPPER,
                                40)
    coef, res = _stage1_solve(fit.x, full)
    gamma, beta, n = _shape(fit.x)
    n_levels = full.levels_A.size
    return {
        'current_levels_A': full.levels_A,
        'gamma': gamma, 'beta': beta, 'n': n,
        'c0_N_s_per_mm': coef[:n_levels], 'hysteretic_force_N': coef[n_levels:2 * n_levels],
        'k0_N_per_mm': float(coef[-2]), 'preload_N': float(coef[-1]),
        'cost': float(np.sum(res ** 2)), 'starts': len(starts),
        'nfev': int(sum(f.nfev for f in fits) + fit.nfev + len(grid)),
    }


# --------------------------------------------------------------------------------------------
# Stage 2: current laws (Table 2) from the per-level values
# --------------------------------------------------------------------------------------------

def _stage2(stage1: dict[str, Any], levels: NDArray[np.float64], current_max: float
            ) -> dict[str, Any]:
    c0_law = np.polyfit(levels, stage1['c0_N_s_per_mm'], 1)
    hysteretic = np.maximum(stage1['hysteretic_force_N'], 1e-9)
    # Balanced split: A / A(0) = q / q(0) and alpha = q(0) q, so alpha z_sat = q^2 (n = 1).
    q = np.polyfit(levels, np.sqrt(hysteretic), 2)
    q_grid = np.polyval(q, np.linspace(0.0, current_max, 101))
    if np.all(q_grid > 0):
        g_mid = float(np.polyval(q, current_max / 2) / q_grid[0])
        g_max = float(np.polyval(q, current_max) / q_grid[0])
        alpha_law = q_grid[0] * q
    else:  # no positive split: all the current dependence goes to alpha, A constant
        g_mid = g_max = 1.0
        alpha_law = np.polyfit(levels, hysteretic, 2)
    a0 = stage1['gamma'] + stage1['beta']
    nodes = np.array([0.0, current_max / 2, current_max])
    a_law = quadratic_through(nodes, a0 * np.array([1.0, g_mid, g_max]))
    return {'c0_N_s_per_mm': c0_law, 'A': a_law, 'alpha_N': alpha_law,
            'g_mid': min(max(g_mid, _G_BOUNDS[0]), _G_BOUNDS[1]),
            'g_max': min(max(g_max, _G_BOUNDS[0]), _G_BOUNDS[1])}


# --------------------------------------------------------------------------------------------
# Stage 3: joint refinement of the law coefficients over all conditions
# --------------------------------------------------------------------------------------------

@dataclass
class _JointModel:
    """
    Parametrisation of stage 3 and its conversion to :class:`DamperParams`.

    Nonlinear (optimiser): log gamma, beta / gamma, n, and the A law as
    log(A(I_max / 2) / A(0)), log(A(I_max) / A(0)) with A(0) = gamma + beta.
    Linear (projected out): c0 at 0 and I_max, alpha at 0, I_max / 2 and
    I_max, k0 and the preload; values at nodes, so "c0 >= 0, alpha >= 0"
    are plain bounds.
    """

    current_max: float

    @property
    def c0_nodes(self) -> NDArray[np.float64]:
        return np.array([0.0, self.current_max])

    @property
    def alpha_nodes(self) -> NDArray[np.float64]:
        return np.array([0.0, 0.5 * self.current_max, self.current_max])

    def a_law(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        """A(I) coefficients (highest first) from the nonlinear parameters."""
        gamma, beta, _ = _shape(p)
        values = (gamma + beta) * np.array([1.0, math.exp(p[3]), math.exp(p[4])])
        return quadratic_through(self.alpha_nodes, values)

    def mapping(self, data: Stacked) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        mapping = np.zeros((data.n_conditions, 4, 7))
        mapping[:, SIGNAL_V, 0:2] = lagrange(self.c0_nodes, data.current_A)
        mapping[:, SIGNAL_Z, 2:5] = lagrange(self.alpha_nodes, data.current_A)
        mapping[:, SIGNAL_X, 5] = 1.0
        mapping[:, SIGNAL_ONE, 6] = 1.0
        lower = np.zeros(7)
        lower[-1] = -np.inf
        return mapping, lower

    def solve(self, p: NDArray[np.float64], data: Stacked
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        gamma, beta, n = _shape(p)
        amplitude = np.polyval(self.a_law(p), data.current_A)
        mapping, lower = self.mapping(data)
        return project_linear(data, amplitude, beta, gamma, n, mapping, lower)

    def params(self, p: NDArray[np.float64], theta: NDArray[np.float64]) -> DamperParams:
        gamma, beta, n = _shape(p)
        c0 = np.polyfit(self.c0_nodes, theta[0:2], 1)
        alpha = quadratic_through(self.alpha_nodes, theta[2:5])
        k0, preload = float(theta[5]), float(theta[6])
        # The preload is -k0 x0; with no stiffness there is no preload term to carry it.
        x0 = -preload / k0 if k0 > 1e-9 else 0.0
        return DamperParams(
            c0_N_s_per_mm=tuple(float(c) for c in c0), A=tuple(float(c) for c in self.a_law(p)),
            alpha_N=tuple(float(c) for c in alpha), beta=(beta,), gamma=(gamma,), n=(n,),
            k0_N_per_mm=(k0,), x0_mm=(x0,), current_max_A=self.current_max)


def _stage3(full: Stacked, coarse: Stacked, current_max: float, stage1: dict[str, Any],
            stage2: dict[str, Any], quick: bool) -> tuple[DamperParams, dict[str, Any]]:
    model = _JointModel(current_max)
    lower = _SHAPE_LOWER + [math.log(_G_BOUNDS[0])] * 2
    upper = _SHAPE_UPPER + [math.log(_G_BOUNDS[1])] * 2
    shape0 = [math.log(stage1['gamma']), stage1['beta'] / stage1['gamma'], stage1['n']]
    starts = [np.array(shape0 + [math.log(stage2['g_mid']), math.log(stage2['g_max'])])]
    if not quick:
        starts.append(np.array(shape0 + [0.0, 0.0]))  # A constant, alpha carries the current

    def residual(p: NDArray[np.float64], data: Stacked, anchor: NDArray[np.float64]
                 ) -> NDArray[np.float64]:
        # The prior only pins the A-law direction the force is blind to (n = 1).
        prior = _A_LAW_PRIOR_WEIGHT * (p[3:] - anchor)
        return np.concatenate([model.solve(p, data)[1], prior])

    fits = [(bounded_least_squares(lambda p, s=s: residual(p, coarse, s[3:]), s, lower, upper,
                                   60, 1e-8), s) for s in starts]
    # With n near 1 both starts describe the same force; keep the balanced split (the first)
    # unless another start is clearly better, so noise does not flip the A/alpha split.
    best, anchor = fits[0]
    for fit, start in fits[1:]:
        if fit.cost < best.cost * (1.0 - 1e-3):
            best, anchor = fit, start
    fit = bounded_least_squares(lambda p: residual(p, full, anchor[3:]), best.x, lower, upper,
                                20 if quick else 40)
    theta, res = model.solve(fit.x, full)
    params = model.params(fit.x, theta)
    return params, {'cost': float(np.sum(res ** 2)), 'starts': len(starts),
                    'nfev': int(sum(f.nfev for f, _ in fits) + fit.nfev)}


# --------------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------------

@dataclass
class IdentificationResult:
    """
    Outcome of :func:`identify`.

    Attributes
    ----------
    params : DamperParams
        The identified damper, in the gauge A(0) = gamma + beta.
    levels_A : ndarray, shape (n_levels,)
        Current levels found in the data (A).
    stage1 : dict
        Per-level fit: ``c0_N_s_per_mm`` and ``hysteretic_force_N`` (n_levels,),
        shared ``gamma``, ``beta``, ``n``, ``k0_N_per_mm``, ``preload_N``.
    stage2 : dict
        Current laws fitted to the per-level values (coefficients, highest first).
    stage3 : dict
        Joint refinement: final cost (sum of NRMSE^2), starts, evaluations.
    wall_time_s : float
        Time of the identification (s).

    """

    params: DamperParams
    levels_A: NDArray[np.float64]
    stage1: dict[str, Any]
    stage2: dict[str, Any]
    stage3: dict[str, Any]
    wall_time_s: float


def identify(records: Sequence[BenchRecord], quick: bool = False, n_starts: int | None = None,
             progress: Progress | None = None, label: str = 'all conditions'
             ) -> IdentificationResult:
    """
    Identify the Bouc-Wen damper with the paper's current laws from bench records.

    Parameters
    ----------
    records : sequence of BenchRecord
        One record per working condition (constant current each); at least
        :data:`MIN_CURRENT_LEVELS` distinct current levels.
    quick : bool
        Fewer starts and evaluations, records decimated to about 250 samples
        per cycle (for tests and previews).
    n_starts : int, optional
        Starts of stage 1 taken from the coarse grid (default 3, quick 2).
    progress : Progress, optional
        Counts :data:`IDENTIFY_STEPS` steps, one per stage, each named with ``label``
        (:mod:`mr_common.progress`).
    label : str
        What is fitted, in the progress (``all conditions``, ``the held-out fit``).

    Returns
    -------
    IdentificationResult

    Raises
    ------
    BenchDataError
        Fewer than three current levels, or no record.

    """
    if not records:
        raise BenchDataError('no bench records to identify from')
    started = _time.perf_counter()
    levels = check_levels(records, 'bench data')
    current_max = float(levels[-1]) if levels[-1] > 0 else 1.0
    n_starts = (2 if quick else 3) if n_starts is None else n_starts
    # Quick mode fits decimated records: the z update is exact for any monotone increment,
    # so decimation only blurs the reversal points.
    full = stack_conditions(records, levels, _QUICK_SAMPLES_PER_CYCLE if quick else None)
    coarse = stack_conditions(records, levels, _COARSE_SAMPLES_PER_CYCLE)
    shown = Progress('', '', enabled=False) if progress is None else progress
    shown.stage(f'{label}: stage 1, shape per current ({n_starts} starts)')
    stage1 = _stage1(full, coarse, n_starts)
    shown.update(1)
    shown.stage(f'{label}: stage 2, current laws')
    stage2 = _stage2(stage1, levels, current_max)
    shown.update(1)
    shown.stage(f'{label}: stage 3, joint fit')
    try:
        params, stage3 = _stage3(full, coarse, current_max, stage1, stage2, quick)
        shown.update(1)
    except ParameterError as exc:
        raise BenchDataError(f'the identified laws are not physical ({exc}); the data do not '
                             f'determine a valid damper') from None
    return IdentificationResult(params=params, levels_A=levels, stage1=stage1, stage2=stage2,
                                stage3=stage3, wall_time_s=_time.perf_counter() - started)


def simulate_force(params: DamperParams, records: Sequence[BenchRecord]
                   ) -> list[NDArray[np.float64]]:
    """
    Model force (N, preload included) along each record's measured stroke, from z = 0.

    The same update as :meth:`BoucWenDamper.simulate` (the numba twin of the
    plant's z step), so the numbers match what the plant will do.
    """
    damper = BoucWenDamper(params)
    levels = current_levels(records)
    data = stack_conditions(records, levels)
    coeffs = damper.coefficients(data.current_A)
    z = np.empty_like(data.disp_m)
    hysteresis_z(data.disp_m, data.offsets, np.atleast_1d(coeffs.A_per_mm).astype(float),
                 np.broadcast_to(coeffs.beta_per_mm, data.current_A.shape).astype(float),
                 np.broadcast_to(coeffs.gamma_per_mm, data.current_A.shape).astype(float),
                 np.broadcast_to(coeffs.n, data.current_A.shape).astype(float), z)
    out = []
    for c in range(data.n_conditions):
        part = slice(data.offsets[c], data.offsets[c + 1])
        # coefficients() clamps the current to [0, I_max] as the plant does.
        out.append(coeffs.c0_N_s_per_m[c] * data.vel_mm_s[part] * M_PER_MM
                   + coeffs.k0_N_per_m[c] * data.disp_mm[part] * M_PER_MM
                   + coeffs.alpha_N[c] * z[part] + coeffs.preload_N[c])
    return out


def nrmse(model_N: NDArray[np.float64], measured_N: NDArray[np.float64]) -> float:
    """RMS(model - measured) / (max(measured) - min(measured)), dimensionless."""
    measured_N = np.asarray(measured_N, dtype=float)
    error = np.asarray(model_N, dtype=float) - measured_N
    return float(np.sqrt(np.mean(error ** 2)) / max(float(np.ptp(measured_N)), 1e-12))


def evaluate(params: DamperParams, records: Sequence[BenchRecord]) -> list[dict[str, Any]]:
    """Force NRMSE of ``params`` on each record: a list of dicts (name, set point, nrmse)."""
    forces = simulate_force(params, records)
    return [{'name': r.name, 'current_A': round(r.current_level_A, 6),
             'amplitude_mm': round(r.amplitude_m / M_PER_MM, 4),
             'frequency_hz': round(r.frequency_hz, 4), 'nrmse': nrmse(f, r.force_N)}
            for r, f in zip(records, forces)]


def holdout_split(records: Sequence[BenchRecord], mode: str = 'auto'
                  ) -> tuple[list[int], list[int], str]:
    """
    Return the indices to fit on and to validate on, and a description of the split.

    ``amplitude``: validate on the largest amplitude, fit on the others;
    ``frequency``: validate on the highest frequency; ``auto``: amplitude if
    there are two amplitudes or more, else frequency, else none; ``none``:
    no split (both lists empty).
    """
    amplitudes = np.array([round(r.amplitude_m / M_PER_MM, 3) for r in records])
    frequencies = np.array([float(f'{r.frequency_hz:.3g}') for r in records])
    if mode == 'auto':
        mode = ('amplitude' if np.unique(amplitudes).size > 1
                else 'frequency' if np.unique(frequencies).size > 1 else 'none')
    if mode == 'none':
        return [], [], 'none'
    if mode == 'amplitude':
        key, unit = amplitudes, 'mm'
    elif mode == 'frequency':
        key, unit = frequencies, 'Hz'
    else:
        raise ValueError(f'holdout mode must be auto, amplitude, frequency or none; got {mode!r}')
    if np.unique(key).size < 2:
        return [], [], f'none (only one {mode} in the data)'
    held = float(key.max())
    validate = [i for i in range(len(records)) if key[i] == held]
    fit = [i for i in range(len(records)) if key[i] != held]
    fit_values = ', '.join(f'{v:g}' for v in np.unique(key[fit]))
    return fit, validate, f'fit on {mode} {fit_values} {unit}, validate on {held:g} {unit}'


def rescale_gauge(params: DamperParams, a0: float) -> DamperParams:
    """
    Return the same damper (identical force) expressed with A(0 A) = ``a0``.

    Applies z -> lam z with lam = a0 / A(0): A -> lam A, alpha -> alpha / lam,
    (gamma, beta) -> lam^(1 - n) (gamma, beta). Needs constant n.
    """
    if len(params.n) != 1:
        raise ValueError('rescale_gauge needs a constant n')
    if not a0 > 0:
        raise ValueError(f'A(0) must be > 0, got {a0}')
    lam = a0 / float(np.polyval(params.A, 0.0))
    shrink = lam ** (1.0 - params.n[0])
    return DamperParams(
        c0_N_s_per_mm=params.c0_N_s_per_mm, A=tuple(lam * c for c in params.A),
        alpha_N=tuple(c / lam for c in params.alpha_N),
        beta=tuple(shrink * c for c in params.beta), gamma=tuple(shrink * c for c in params.gamma),
        n=params.n, k0_N_per_mm=params.k0_N_per_mm, x0_mm=params.x0_mm,
        current_max_A=params.current_max_A)


def hysteretic_force_N(params: DamperParams, current_A: NDArray[np.float64] | Sequence[float]
                       ) -> NDArray[np.float64]:
    """Return alpha z_sat (N) at each current: the gauge-free size of the hysteretic force."""
    coeffs = BoucWenDamper(params).coefficients(np.asarray(current_A, dtype=float))
    return coeffs.alpha_N * coeffs.z_saturation
