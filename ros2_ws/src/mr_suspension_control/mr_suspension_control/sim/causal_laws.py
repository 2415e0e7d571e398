# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Causal reference designs besides the held-road MPC: a road model, a clipped LQR, a policy class.

Pure NumPy / numba / SciPy, no ROS. Three pieces, each used by
:mod:`..study.causal_references`:

* :func:`road_predictor` -- what the ISO 8608 spectrum of a road class says about the
  road's next ``horizon`` samples given its last ``memory`` increments: the Gaussian
  conditional mean (a linear predictor, (horizon, memory)) and ``n_scenarios`` seeded
  draws of the conditional deviation. The covariances are those of the road generator
  (:func:`mr_damper_plant.roads.iso8608_road`: the same spectrum on the same frequency
  bins), so the model is the road class itself, not a fit to a road. The causal MPC
  (:func:`.references.mpc_batch`) takes both: expected cost over the sampled
  continuations instead of the held road. Causal: the predictor reads past samples only.
* :func:`lqr_gain` -- the discrete LQR of the quarter car linearised with the damper force
  as the input, on the states (deflection x_b - x_w, body velocity, tyre deflection
  x_w - x_r, wheel velocity). The road shaping filter of an ISO 8608 road (waviness 2)
  is an integrator of white noise: the road velocity is white, so with the tyre
  deflection as a state the filter's state drops out of the gain exactly and the law
  reads only measured quantities (the tyre deflection is the dynamic tyre load over the
  tyre stiffness; all four are in the plant's measurement). The generator's low cut
  (0.011 cycles/m, 0.2 Hz at 16 m/s) is left out of the model.
* :func:`feedback_batch` -- the closed loop of a clipped piecewise-linear state feedback
  on those four states, F = -K_q x with K_q one of two gain rows chosen by the skyhook
  quadrant (q = 0 where v_b (v_b - v_w) >= 0, else 1), held inside the damper's
  quasi-static band as the band skyhook is (:func:`..laws.kernels.band_request`) and
  realised by the exact inverse (:func:`.references.root_current`). Equal rows give the
  clipped LQR; the band skyhook itself is the member with rows
  (k_neg r, -c_sky / r, 0, c_gnd / r).
"""
from __future__ import annotations

from mr_damper_plant import kernels
from mr_damper_plant.params import QuarterCarParams
from mr_damper_plant.roads import ISO8608_BAND, ISO8608_N0, ISO8608_WAVINESS
from numba import njit, prange
import numpy as np
from scipy import linalg

from .references import root_current
from ..laws.kernels import quasi_static_force

__all__ = ['road_predictor', 'increment_covariance', 'lqr_gain', 'riccati_residual',
           'feedback_batch', 'feedback_state', 'N_FEEDBACK_STATES']

#: (deflection m, body velocity m/s, tyre deflection m, wheel velocity m/s).
N_FEEDBACK_STATES = 4


# --------------------------------------------------------------------------- road model
def increment_covariance(gd_n0_m3: float, speed_m_per_s: float, duration_s: float,
                         dt_s: float, lags: int) -> np.ndarray:
    """
    Autocovariance (m^2) of the road's one-sample increments at lags 0..``lags``-1.

    The road is :func:`mr_damper_plant.roads.iso8608_road`'s: cosines on the FFT bins of
    an ``duration_s`` road at ``dt_s``, of power G_d(n0) (n / n0)^-w / v in the ISO band,
    so cov(d_i, d_j) = sum_f G(f) df 2 cos(2 pi f l dt) (1 - cos(2 pi f dt)), l = i - j.
    """
    n_fft = int(round(duration_s / dt_s)) + 1
    freqs = np.fft.rfftfreq(n_fft, dt_s)
    df = 1.0 / (n_fft * dt_s)
    spatial = freqs / speed_m_per_s
    lo, hi = ISO8608_BAND
    keep = (spatial >= lo) & (spatial <= hi) & (freqs > 0) & (freqs < 0.5 / dt_s)
    power = gd_n0_m3 * (spatial[keep] / ISO8608_N0) ** (-ISO8608_WAVINESS) / speed_m_per_s * df
    omega = 2.0 * np.pi * freqs[keep] * dt_s
    lag = np.arange(lags)[:, None]
    return (power * 2.0 * np.cos(omega * lag) * (1.0 - np.cos(omega))).sum(axis=1)


def road_predictor(gd_n0_m3: float, speed_m_per_s: float, duration_s: float, dt_s: float,
                   horizon: int, memory: int, n_scenarios: int, seed: int
                   ) -> tuple[np.ndarray, np.ndarray]:
    """
    Return the road's conditional mean predictor and sampled deviations, from its spectrum.

    Parameters
    ----------
    gd_n0_m3 : float
        G_d(n0) of the road's class (m^3; class C 256e-6, times base_scale^2 on the pothole
        road's base).
    speed_m_per_s, duration_s, dt_s : float
        Speed (m/s), road length (s) and sample time (s) of the roads it will predict.
    horizon, memory : int
        Samples predicted; past increments read.
    n_scenarios : int
        Continuations drawn.
    seed : int
        Seed of the draws.

    Returns
    -------
    predictor : ndarray, shape (horizon, memory)
        r(k + h + 1) - r(k) ~ predictor[h] @ (d_{k-memory+1}, ..., d_k), d_j = r(j) - r(j-1).
    scenarios : ndarray, shape (n_scenarios, horizon)
        Draws of the conditional deviation of r(k + h + 1) - r(k) (m).

    """
    gamma = increment_covariance(gd_n0_m3, speed_m_per_s, duration_s, dt_s, memory + horizon)
    n = memory + horizon
    full = gamma[np.abs(np.subtract.outer(np.arange(n), np.arange(n)))]
    past, fut = slice(0, memory), slice(memory, n)
    cum = np.tril(np.ones((horizon, horizon)))  # future offsets: sums of future increments
    c_pp = full[past, past] + 1e-9 * gamma[0] * np.eye(memory)
    c_fp = cum @ full[fut, past]
    c_ff = cum @ full[fut, fut] @ cum.T
    predictor = np.linalg.solve(c_pp, c_fp.T).T
    cond = c_ff - predictor @ c_fp.T
    cond = 0.5 * (cond + cond.T) + 1e-12 * np.trace(cond) / horizon * np.eye(horizon)
    try:
        chol = np.linalg.cholesky(cond)
    except np.linalg.LinAlgError:  # short roads: few bins, a nearly singular conditional
        values, vectors = np.linalg.eigh(cond)
        chol = vectors * np.sqrt(np.maximum(values, 0.0))
    draws = np.random.default_rng(seed).standard_normal((n_scenarios, horizon))
    return np.ascontiguousarray(predictor), np.ascontiguousarray(draws @ chol.T)


# --------------------------------------------------------------------------- LQR
def _linear_model(car: QuarterCarParams) -> tuple[np.ndarray, np.ndarray]:
    """Continuous (A, B) on (x_b - x_w, v_b, x_w - x_r, v_w), input the damper force (N)."""
    m_b, m_w = car.sprung_mass_kg, car.unsprung_mass_kg
    k_s, k_t, r = car.spring_stiffness_N_per_m, car.tire_stiffness_N_per_m, car.installation_ratio
    a = np.array([[0.0, 1.0, 0.0, -1.0],
                  [-k_s / m_b, 0.0, 0.0, 0.0],
                  [0.0, 0.0, 0.0, 1.0],
                  [k_s / m_w, 0.0, -k_t / m_w, 0.0]])
    b = np.array([[0.0], [-r / m_b], [0.0], [r / m_w]])
    return a, b


def _lqr_problem(car: QuarterCarParams, dt_s: float, q_deflection: float, q_tire: float,
                 rho: float) -> tuple[np.ndarray, ...]:
    a, b = _linear_model(car)
    block = np.zeros((5, 5))
    block[:4, :4], block[:4, 4:] = a, b
    phi = linalg.expm(block * dt_s)  # zero-order hold
    ad, bd = phi[:4, :4], phi[:4, 4:]
    c = np.array([[-car.spring_stiffness_N_per_m / car.sprung_mass_kg, 0.0, 0.0, 0.0]])
    d = -car.installation_ratio / car.sprung_mass_kg
    q = c.T @ c + np.diag([q_deflection, 0.0, q_tire * car.tire_stiffness_N_per_m ** 2, 0.0])
    return ad, bd, q, np.array([[d * d + rho]]), c.T * d


def lqr_gain(car: QuarterCarParams, dt_s: float, q_deflection: float, q_tire: float,
             rho: float) -> np.ndarray:
    """
    Return the discrete LQR gain K (4,) of F = -K x on the linearised quarter car.

    Per-sample cost: a_b^2 + q_deflection (x_b - x_w)^2 + q_tire F_t^2 + rho F^2, with
    a_b = (-k_s (x_b - x_w) - r F) / m_b (m/s^2), F_t = k_t (x_w - x_r) (N) and the damper
    force F (N); ``q_deflection`` in s^-4, ``q_tire`` in (m/s^2 / N)^2, ``rho`` likewise.
    """
    ad, bd, q, r, n = _lqr_problem(car, dt_s, q_deflection, q_tire, rho)
    p = linalg.solve_discrete_are(ad, bd, q, r, s=n)
    return np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad + n.T).ravel()


def riccati_residual(car: QuarterCarParams, dt_s: float, q_deflection: float, q_tire: float,
                     rho: float) -> float:
    """Relative residual of the discrete Riccati equation at :func:`lqr_gain`'s solution."""
    ad, bd, q, r, n = _lqr_problem(car, dt_s, q_deflection, q_tire, rho)
    p = linalg.solve_discrete_are(ad, bd, q, r, s=n)
    k = np.linalg.solve(r + bd.T @ p @ bd, bd.T @ p @ ad + n.T)
    rhs = ad.T @ p @ ad - (ad.T @ p @ bd + n) @ k + q
    return float(np.abs(rhs - p).max() / np.abs(p).max())


# --------------------------------------------------------------------------- closed loop
@njit(cache=True, inline='always')
def feedback_state(state, tire_load, k_t):
    """Return the four feedback states of a quarter-car state (6, 1) and its tyre load."""
    return state[0, 0] - state[2, 0], state[1, 0], tire_load / k_t, state[3, 0]


@njit(cache=True, parallel=True)
def feedback_batch(gains, roads, car, table, current_max, dt, band):
    """
    Run the clipped piecewise-linear feedback on each road: (accel, deflection, tyre, current).

    ``gains`` (batch, 2, 4): run b's rows K_0 (skyhook quadrant, v_b v_rel >= 0) and K_1.
    """
    batch, n = roads.shape
    acc = np.zeros((batch, n))
    dfl = np.zeros((batch, n))
    tire = np.zeros((batch, n))
    cur = np.zeros((batch, n))
    for b in prange(batch):
        state = np.zeros((6, 1))
        state[0, 0] = roads[b, 0]
        state[2, 0] = roads[b, 0]
        for k in range(n):
            stroke, rate, _, a_b, f_t = kernels.measure_one(state, 0, roads[b, k], car, table)
            acc[b, k] = a_b
            dfl[b, k] = state[0, 0] - state[2, 0]
            tire[b, k] = f_t
            x0, x1, x2, x3 = feedback_state(state, f_t, car[3])
            q = 0 if x1 * rate >= 0.0 else 1
            target = -(gains[b, q, 0] * x0 + gains[b, q, 1] * x1 + gains[b, q, 2] * x2
                       + gains[b, q, 3] * x3)
            low = quasi_static_force(band, 0, stroke, rate)
            high = quasi_static_force(band, 3, stroke, rate)
            request = min(max(target, min(low, high)), max(low, high))
            current = root_current(table, request, stroke, rate, state[4, 0], dt, current_max)
            cur[b, k] = current
            if k + 1 < n:
                kernels.step_one(state, 0, current, roads[b, k], roads[b, k + 1], car, table,
                                 current_max, dt)
    return acc, dfl, tire, cur
