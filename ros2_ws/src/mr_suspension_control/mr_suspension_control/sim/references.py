# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Reference closed loops for the study: a causal MPC, a clairvoyant trajectory, exact inverse.

Pure NumPy / numba / CasADi, no ROS. Three things live here:

* :func:`mpc_batch` -- the **causal reference**: model-predictive control
  without preview. At every sample it rolls the plant model (the simulator's
  own kernels, with the true state including the hysteretic z, which only a
  simulation knows) over a short horizon for each of a grid of constant
  currents, the road held at its present height (no preview: only past and
  present road samples are used), and applies the current of the cheapest
  rollout (sum of squared body accelerations). It is causal: it uses nothing
  a full-state observer would not have at sample k.
* :func:`clairvoyant_currents` -- the **clairvoyant reference**: the damper
  current trajectory optimised with the whole road known, by direct multiple
  shooting in CasADi with IPOPT over windows with overlap, starting from the
  causal MPC's trajectory. The optimiser's model is the plant's step with n = 1
  and the z update's branch rate taken as gamma (beta is 5000 times smaller),
  smoothed at zero stroke increment; the trajectory it returns is then run
  through the exact plant, so the reported figures are exact for that
  trajectory. IPOPT finds a local optimum of a windowed problem, so this is
  the best trajectory found, an estimate of what any causal law could hope
  for on that road and damper, not a proven bound; the study checks, seed by
  seed, that it is not worse than the causal MPC. Longer windows find more
  (``python -m mr_suspension_control.study.convergence`` measures how much), so
  the study's windowed figure is a conservative one.
* :func:`force_law_batch` and :class:`ExactLoopModel` -- the fused loop of
  :mod:`.fast_loop` for the force laws with an exact inverse of the forward
  model (root of the one-step-ahead force, :func:`root_current`) in place of
  the Elman network, for damper variants the network was not trained on (the
  c0-scaled calibration); the study's tables then use
  :meth:`~mr_damper_plant.damper.BoucWenDamper.invert` (41-point grid).
"""
from __future__ import annotations

from dataclasses import dataclass, replace
import time
from typing import Any

from mr_damper_plant import kernels
from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import QuarterCarParams
from numba import njit, prange
import numpy as np

from .fast_loop import accumulate_sample, gain_rows, N_SUMS, write_figures
from ..laws.fuzzy import default_surface, FuzzySurface
from ..laws.kernels import band_vector, law_output
from ..laws.registry import get_law

__all__ = ['mpc_batch', 'MpcSettings', 'run_mpc', 'road_arrays', 'clairvoyant_currents',
           'run_currents', 'force_law_batch', 'ExactLoopModel']
_MM = 1e-3


# --------------------------------------------------------------------------- causal MPC
@njit(cache=True, inline='always')
def _base_current(state, car, table, current_max, c_sky):
    """
    Return the base policy of the rollouts: the clipped skyhook force c_sky V_s / r.

    It is made by the current interpolated linearly between the present forces at 0 A
    and at I_max.
    """
    r = car[4]
    rate = r * (state[1, 0] - state[3, 0])
    stroke = r * (state[0, 0] - state[2, 0])
    z = state[4, 0]
    mm = 1.0 / _MM
    f0 = (kernels._poly(table, 0, 0.0) * mm * rate + kernels._poly(table, 6, 0.0) * mm * stroke
          + kernels._poly(table, 2, 0.0) * z)
    f1 = (kernels._poly(table, 0, current_max) * mm * rate
          + kernels._poly(table, 6, current_max) * mm * stroke
          + kernels._poly(table, 2, current_max) * z)
    target = c_sky * state[1, 0] / r
    if f1 == f0:
        return 0.0
    frac = (target - f0) / (f1 - f0)
    return current_max * min(max(frac, 0.0), 1.0)


@njit(cache=True, parallel=True)
def mpc_batch(roads, car, table, current_max, dt, horizon, n_levels, hold, c_sky, predictor,
              scenarios, w_defl, w_tire, w_terminal):
    """
    Causal rollout MPC on each road; returns (accel, deflection, tyre load, current) histories.

    Each candidate holds one of ``n_levels`` currents for ``hold`` samples, then
    follows the base policy (:func:`_base_current`, or the same current if
    ``c_sky`` is 0) to the end of the ``horizon``. The road ahead is
    r(k) + predictor[h] @ (last m increments) + scenarios[s, h] for each of the
    scenarios s, (horizon, m) and (S, horizon) (:func:`road_arrays`: one zero
    scenario and a zero predictor hold the road at its present height; causal,
    as only past samples are read). Cost: sum(a_b^2 + w_defl (x_b - x_w)^2 +
    w_tire F_t^2) over the horizon plus ``w_terminal`` v_b^2 at its end (what the
    body still carries), summed over the scenarios.
    """
    memory = predictor.shape[1]
    n_scen = scenarios.shape[0]
    batch, n = roads.shape
    acc = np.zeros((batch, n))
    dfl = np.zeros((batch, n))
    tire = np.zeros((batch, n))
    cur = np.zeros((batch, n))
    for b in prange(batch):
        state = np.zeros((6, 1))
        scratch = np.zeros((6, 1))
        mean = np.zeros(horizon + 1)
        ahead = np.zeros(horizon + 1)
        state[0, 0] = roads[b, 0]
        state[2, 0] = roads[b, 0]
        for k in range(n):
            _, _, _, a_b, f_t = kernels.measure_one(state, 0, roads[b, k], car, table)
            acc[b, k] = a_b
            dfl[b, k] = state[0, 0] - state[2, 0]
            tire[b, k] = f_t
            for h in range(horizon):
                offset = 0.0
                for j in range(memory):
                    i = k - memory + 1 + j
                    if i > 0 and predictor[h, j] != 0.0:
                        offset += predictor[h, j] * (roads[b, i] - roads[b, i - 1])
                mean[h + 1] = offset
            best = 0.0
            best_cost = np.inf
            if hold == 0:  # no search: the base policy itself
                best = _base_current(state, car, table, current_max, c_sky)
                best_cost = -1.0
            for j in range(n_levels if hold > 0 else 0):
                level = current_max * j / (n_levels - 1)
                cost = 0.0
                for s in range(n_scen):
                    for i in range(6):
                        scratch[i, 0] = state[i, 0]
                    ahead[0] = roads[b, k]
                    for h in range(horizon):
                        ahead[h + 1] = roads[b, k] + (mean[h + 1] + scenarios[s, h])
                    for h in range(horizon):
                        u = level
                        if h >= hold and c_sky > 0.0:
                            u = _base_current(scratch, car, table, current_max, c_sky)
                        kernels.step_one(scratch, 0, u, ahead[h], ahead[h + 1], car, table,
                                         current_max, dt)
                        _, _, _, a_h, f_h = kernels.measure_one(scratch, 0, ahead[h + 1], car,
                                                                table)
                        d_h = scratch[0, 0] - scratch[2, 0]
                        cost += a_h * a_h + w_defl * d_h * d_h + w_tire * f_h * f_h
                        if cost >= best_cost:
                            break
                    if cost >= best_cost:
                        break
                    cost += w_terminal * scratch[1, 0] * scratch[1, 0]
                if cost < best_cost:
                    best_cost = cost
                    best = level
            cur[b, k] = best
            if k + 1 < n:
                kernels.step_one(state, 0, best, roads[b, k], roads[b, k + 1], car, table,
                                 current_max, dt)
    return acc, dfl, tire, cur


@dataclass(frozen=True)
class MpcSettings:
    """The causal MPC's knobs: horizon (samples), current levels, road model, weights."""

    horizon: int = 40
    n_levels: int = 11
    hold: int = 1
    base_skyhook_N_s_per_m: float = 6000.0
    road_model: int = 0
    w_deflection: float = 0.0
    w_tire_load: float = 0.0
    w_terminal: float = 0.0


def road_arrays(settings: MpcSettings) -> tuple[np.ndarray, np.ndarray]:
    """
    Return :func:`mpc_batch`'s (predictor, scenarios) of ``road_model`` 0 or 1.

    0 holds the road at its present height; 1 extrapolates it with the last road
    velocity. Road models from a spectrum: :func:`.causal_laws.road_predictor`.
    """
    if settings.road_model not in (0, 1):
        raise ValueError(f'road_model must be 0 or 1 (or pass road=), got {settings.road_model}')
    steps = np.arange(1, settings.horizon + 1, dtype=float)[:, None]
    predictor = steps if settings.road_model == 1 else np.zeros((settings.horizon, 1))
    return np.ascontiguousarray(predictor), np.zeros((1, settings.horizon))


def run_mpc(roads: np.ndarray, car_params: QuarterCarParams, damper: BoucWenDamper,
            settings: MpcSettings, dt_s: float = 1e-3,
            road: tuple[np.ndarray, np.ndarray] | None = None) -> dict[str, np.ndarray]:
    """
    Run the causal MPC on a batch of roads: time histories (batch, n) of its figures.

    ``road``: (predictor, scenarios) of the road ahead (:func:`mpc_batch`); default
    :func:`road_arrays` of ``settings.road_model``.
    """
    roads = np.ascontiguousarray(np.atleast_2d(roads), dtype=float)
    predictor, scenarios = road_arrays(settings) if road is None else road
    if predictor.shape[0] != settings.horizon or scenarios.shape[1] != settings.horizon:
        raise ValueError(f'the road model predicts {predictor.shape[0]} / {scenarios.shape[1]} '
                         f'samples, the horizon is {settings.horizon}')
    acc, dfl, tire, cur = mpc_batch(roads, kernels.car_vector(car_params, dt_s),
                                    kernels.damper_table(damper.params),
                                    float(damper.current_max_A), dt_s, int(settings.horizon),
                                    int(settings.n_levels), int(settings.hold),
                                    float(settings.base_skyhook_N_s_per_m),
                                    np.ascontiguousarray(predictor, dtype=float),
                                    np.ascontiguousarray(scenarios, dtype=float),
                                    float(settings.w_deflection), float(settings.w_tire_load),
                                    float(settings.w_terminal))
    return {'body_acceleration': acc, 'deflection': dfl, 'tire_load': tire, 'current': cur}


# --------------------------------------------------------------------------- open-loop run
@njit(cache=True)
def _currents_batch(roads, currents, car, table, current_max, dt):
    batch, n = roads.shape
    acc = np.zeros((batch, n))
    dfl = np.zeros((batch, n))
    tire = np.zeros((batch, n))
    states = np.zeros((batch, n, 6))
    for b in range(batch):
        state = np.zeros((6, 1))
        state[0, 0] = roads[b, 0]
        state[2, 0] = roads[b, 0]
        for k in range(n):
            _, _, _, a_b, f_t = kernels.measure_one(state, 0, roads[b, k], car, table)
            acc[b, k] = a_b
            dfl[b, k] = state[0, 0] - state[2, 0]
            tire[b, k] = f_t
            for i in range(6):
                states[b, k, i] = state[i, 0]
            if k + 1 < n:
                kernels.step_one(state, 0, currents[b, k], roads[b, k], roads[b, k + 1], car,
                                 table, current_max, dt)
    return acc, dfl, tire, states


def run_currents(roads: np.ndarray, currents: np.ndarray, car_params: QuarterCarParams,
                 damper: BoucWenDamper, dt_s: float = 1e-3) -> dict[str, np.ndarray]:
    """Drive the exact plant by a given current trajectory (batch, n): its time histories."""
    roads = np.ascontiguousarray(np.atleast_2d(roads), dtype=float)
    currents = np.ascontiguousarray(np.atleast_2d(currents), dtype=float)
    acc, dfl, tire, states = _currents_batch(roads, currents, kernels.car_vector(car_params, dt_s),
                                             kernels.damper_table(damper.params),
                                             float(damper.current_max_A), dt_s)
    return {'body_acceleration': acc, 'deflection': dfl, 'tire_load': tire,
            'current': np.clip(currents, 0.0, damper.current_max_A), 'state': states}


# --------------------------------------------------------------------------- clairvoyant
def _casadi_step(car_params: QuarterCarParams, damper: BoucWenDamper, dt: float,
                 smooth_mm: float = 1e-4):
    """
    Build the CasADi function (x[5], I, r0, r1) -> (x_next[5], body accel at x_next, r1).

    The plant's step (RK4 on the mechanics, z along each stage's stroke
    increment) with n = 1 and the z branch rate gamma, |du| smoothed.
    """
    import casadi as ca

    p = damper.params
    m_b, m_w = car_params.sprung_mass_kg, car_params.unsprung_mass_kg
    k_s, k_t = car_params.spring_stiffness_N_per_m, car_params.tire_stiffness_N_per_m
    r = car_params.installation_ratio
    x = ca.SX.sym('x', 5)
    cur = ca.SX.sym('I')
    r0 = ca.SX.sym('r0')
    r1 = ca.SX.sym('r1')

    def poly(coeffs):
        value = 0
        for c in coeffs:
            value = value * cur + float(c)
        return value

    c0 = poly(p.c0_N_s_per_mm) / _MM
    k0 = poly(p.k0_N_per_mm) / _MM
    alpha = poly(p.alpha_N)
    amp = poly(p.A)
    gamma = float(np.polyval(p.gamma, 0.0))

    def z_after(z0, increment_m):
        du = increment_m / _MM
        mag = ca.sqrt(du * du + smooth_mm * smooth_mm) - smooth_mm
        decay = ca.exp(-gamma * mag)
        # z -> s A / gamma + (z - s A / gamma) e^{-gamma |du|}, written without sign(du).
        step = amp / gamma * du / (mag + smooth_mm) * (1 - decay)
        return z0 * decay + step

    x_b0, v_b0, x_w0, v_w0, z0 = x[0], x[1], x[2], x[3], x[4]
    stroke0 = r * (x_b0 - x_w0)

    def accel(x_b, v_b, x_w, v_w, road):
        stroke = r * (x_b - x_w)
        z = z_after(z0, stroke - stroke0)
        force = c0 * r * (v_b - v_w) + k0 * stroke + alpha * z
        spring = k_s * (x_b - x_w)
        return (-spring - r * force) / m_b, (spring + r * force - k_t * (x_w - road)) / m_w

    rm = 0.5 * (r0 + r1)
    h = dt
    a1b, a1w = accel(x_b0, v_b0, x_w0, v_w0, r0)
    xb2, vb2, xw2, vw2 = x_b0 + 0.5 * h * v_b0, v_b0 + 0.5 * h * a1b, x_w0 + 0.5 * h * v_w0, \
        v_w0 + 0.5 * h * a1w
    a2b, a2w = accel(xb2, vb2, xw2, vw2, rm)
    xb3, vb3, xw3, vw3 = x_b0 + 0.5 * h * vb2, v_b0 + 0.5 * h * a2b, x_w0 + 0.5 * h * vw2, \
        v_w0 + 0.5 * h * a2w
    a3b, a3w = accel(xb3, vb3, xw3, vw3, rm)
    xb4, vb4, xw4, vw4 = x_b0 + h * vb3, v_b0 + h * a3b, x_w0 + h * vw3, v_w0 + h * a3w
    a4b, a4w = accel(xb4, vb4, xw4, vw4, r1)
    xb = x_b0 + h / 6 * (v_b0 + 2 * vb2 + 2 * vb3 + vb4)
    vb = v_b0 + h / 6 * (a1b + 2 * a2b + 2 * a3b + a4b)
    xw = x_w0 + h / 6 * (v_w0 + 2 * vw2 + 2 * vw3 + vw4)
    vw = v_w0 + h / 6 * (a1w + 2 * a2w + 2 * a3w + a4w)
    z_new = z_after(z0, r * (xb - xw) - stroke0)
    # Body acceleration measured at the new sample, with the current held (as measure_one).
    defl = xb - xw
    force_new = c0 * r * (vb - vw) + k0 * r * defl + alpha * z_new
    a_new = (-k_s * defl - r * force_new) / m_b
    return ca.Function('step', [x, cur, r0, r1],
                       [ca.vertcat(xb, vb, xw, vw, z_new), a_new]).expand()


def _window_solver(step, n: int, current_max: float, tol: float, max_iter: int,
                   terminal_weight: float):
    """IPOPT over one window of n steps: min sum a_b^2 + w v_b(n)^2, I in [0, I_max], x_0 fixed."""
    import casadi as ca

    X = ca.SX.sym('X', 5, n + 1)
    U = ca.SX.sym('U', n)
    P = ca.SX.sym('P', 5 + n + 1)  # initial state, road samples
    x0 = P[:5]
    road = P[5:]
    mapped = step.map(n)
    x_next, a_next = mapped(X[:, :n], U.T, road[:n].T, road[1:].T)
    cost = ca.sumsqr(a_next) + terminal_weight * X[1, n] ** 2
    g = [X[:, 0] - x0, ca.vec(X[:, 1:] - x_next)]
    w = ca.vertcat(ca.vec(X), U)
    nlp = {'x': w, 'f': cost, 'g': ca.vertcat(*g), 'p': P}
    opts = {'ipopt.print_level': 0, 'print_time': False, 'ipopt.tol': tol,
            'ipopt.max_iter': max_iter, 'ipopt.sb': 'yes', 'ipopt.acceptable_tol': 10 * tol}
    solver = ca.nlpsol('clairvoyant', 'ipopt', nlp, opts)
    n_x = 5 * (n + 1)
    lbx = np.concatenate([np.full(n_x, -np.inf), np.zeros(n)])
    ubx = np.concatenate([np.full(n_x, np.inf), np.full(n, current_max)])
    return solver, lbx, ubx, n_x


def clairvoyant_currents(road: np.ndarray, car_params: QuarterCarParams, damper: BoucWenDamper,
                         initial_currents: np.ndarray, dt_s: float = 1e-3, window: int = 300,
                         commit: int = 200, tol: float = 1e-6, max_iter: int = 200,
                         terminal_weight: float = 0.0) -> dict[str, Any]:
    """
    Return the current trajectory (n,) minimising the sum of squared body accelerations.

    The road is known.

    Windows of ``window`` steps start every ``commit`` steps from the exact
    plant's state under the currents committed so far; each is solved by IPOPT
    from ``initial_currents`` (e.g. the causal MPC's), and its first ``commit``
    currents are kept. ``terminal_weight`` prices the body velocity left at
    the window's end (what the next windows must absorb). A window's solution
    is kept only if, run through the exact plant, it lowers that window's cost
    below the initial currents'; otherwise the initial currents stand there.
    Returns the currents and solver statistics (``ipopt_failure_statuses``: IPOPT's
    return status of each window it did not solve, counted, where there are any).
    """
    road = np.asarray(road, dtype=float).ravel()
    n_total = road.size
    init = np.clip(np.asarray(initial_currents, dtype=float).ravel(), 0.0, damper.current_max_A)
    step = _casadi_step(car_params, damper, dt_s)
    solvers: dict[int, tuple] = {}
    currents = init.copy()
    t0 = time.perf_counter()
    stats = {'windows': 0, 'kept': 0, 'ipopt_failures': 0, 'model_max_rel_error': 0.0}
    start = 0
    while start < n_total - 1:
        n = min(window, n_total - 1 - start)
        if n not in solvers:
            solvers[n] = _window_solver(step, n, damper.current_max_A, tol, max_iter,
                                        terminal_weight)
        solver, lbx, ubx, n_x = solvers[n]
        # Exact state at `start` under the currents decided so far, and the initial guess.
        sim = run_currents(road[None, :start + n + 1], currents[None, :start + n + 1],
                           car_params, damper, dt_s)
        states = sim['state'][0, start:start + n + 1, :5]
        guess = np.concatenate([states.ravel(order='C').reshape(n + 1, 5).T.ravel(order='F'),
                                currents[start:start + n]])
        params = np.concatenate([states[0], road[start:start + n + 1]])
        sol = solver(x0=guess, lbx=lbx, ubx=ubx, lbg=0.0, ubg=0.0, p=params)
        stats['windows'] += 1
        if not solver.stats()['success']:
            stats['ipopt_failures'] += 1
            status = str(solver.stats().get('return_status', 'unknown'))
            stats.setdefault('ipopt_failure_statuses', {})
            stats['ipopt_failure_statuses'][status] = \
                stats['ipopt_failure_statuses'].get(status, 0) + 1
        u = np.clip(np.asarray(sol['x'][n_x:]).ravel(), 0.0, damper.current_max_A)
        keep = min(commit, n) if start + n < n_total - 1 else n
        trial = currents.copy()
        trial[start:start + n] = u
        end = start + n + 1
        new = run_currents(road[None, :end], trial[None, :end], car_params, damper, dt_s)
        old_cost = float(np.sum(sim['body_acceleration'][0, start + 1:end] ** 2)
                         + terminal_weight * sim['state'][0, end - 1, 1] ** 2)
        new_cost = float(np.sum(new['body_acceleration'][0, start + 1:end] ** 2)
                         + terminal_weight * new['state'][0, end - 1, 1] ** 2)
        predicted = float(sol['f'])
        if new_cost > 0:
            stats['model_max_rel_error'] = max(stats['model_max_rel_error'],
                                               abs(predicted / new_cost - 1.0))
        if new_cost < old_cost:
            currents[start:start + keep] = u[:keep]
            if keep < n:
                currents[start + keep:start + n] = u[keep:]
            stats['kept'] += 1
        start += keep
    stats['wall_s'] = time.perf_counter() - t0
    stats.update({'window': window, 'commit': commit, 'ipopt_tol': tol,
                  'terminal_weight': terminal_weight})
    return {'current': currents, 'stats': stats}


# --------------------------------------------------------------------------- exact-inverse loop
@njit(cache=True, inline='always')
def _force_after_step(table, cur, z, stroke, rate, dt):
    mm = 1.0 / _MM
    c0 = kernels._poly(table, 0, cur) * mm
    amp = kernels._poly(table, 1, cur)
    alpha = kernels._poly(table, 2, cur)
    beta = kernels._poly(table, 3, cur)
    gamma = kernels._poly(table, 4, cur)
    n = kernels._poly(table, 5, cur)
    k0 = kernels._poly(table, 6, cur) * mm
    inc = rate * dt
    z_next = kernels.z_step(z, inc, gamma, beta, amp, n)
    return c0 * rate + k0 * (stroke + inc) + alpha * z_next


@njit(cache=True)
def exact_current(table, forces, request, stroke, rate, z, dt, current_max):
    """Twin of :meth:`BoucWenDamper.invert` (41-point grid, linear interpolation)."""
    n_grid = forces.shape[0]
    for g in range(n_grid):
        forces[g] = _force_after_step(table, current_max * g / (n_grid - 1), z, stroke, rate, dt)
    direction = 1.0 if forces[n_grid - 1] >= forces[0] else -1.0
    target = request * direction
    if target <= forces[0] * direction:
        return 0.0
    for g in range(1, n_grid):
        f_hi = forces[g] * direction
        if f_hi >= target:
            f_lo = forces[g - 1] * direction
            frac = (target - f_lo) / (f_hi - f_lo) if f_hi > f_lo else 0.0
            frac = min(max(frac, 0.0), 1.0)
            lo = current_max * (g - 1) / (n_grid - 1)
            hi = current_max * g / (n_grid - 1)
            return min(max(lo + frac * (hi - lo), 0.0), current_max)
    return current_max


@njit(cache=True)
def root_current(table, request, stroke, rate, z, dt, current_max):
    """
    Return the current whose one-step-ahead force equals the request, clamped to the band.

    Illinois regula falsi to 1e-5 A: the optimiser's exact inverse, 5-10x cheaper than the
    41-point grid of :func:`exact_current` and within its interpolation error of it.
    """
    f_lo = _force_after_step(table, 0.0, z, stroke, rate, dt)
    f_hi = _force_after_step(table, current_max, z, stroke, rate, dt)
    direction = 1.0 if f_hi >= f_lo else -1.0
    target = request * direction
    g_lo = f_lo * direction - target
    g_hi = f_hi * direction - target
    if g_lo >= 0.0:
        return 0.0
    if g_hi <= 0.0:
        return current_max
    a, b = 0.0, current_max
    side = 0
    for _ in range(30):
        c = (a * g_hi - b * g_lo) / (g_hi - g_lo)
        g_c = _force_after_step(table, c, z, stroke, rate, dt) * direction - target
        if g_c > 0.0:
            b, g_hi = c, g_c
            if side == -1:
                g_lo *= 0.5
            side = -1
        else:
            a, g_lo = c, g_c
            if side == 1:
                g_hi *= 0.5
            side = 1
        if b - a < 1e-5 or g_c == 0.0:
            break
    return min(max(c, 0.0), current_max)


@njit(cache=True, parallel=True)
def force_law_batch(code, force_law, params, roads, settle, car, table, current_max, dt, band,
                    surface):
    """:func:`.fast_loop.run_batch` with the exact inverse; figures (batch, 4)."""
    batch, n_samples = roads.shape
    out = np.zeros((batch, 4))
    ratio = car[4]
    for b in prange(batch):
        state = np.zeros((6, 1))
        state[0, 0] = roads[b, 0]
        state[2, 0] = roads[b, 0]
        sums = np.zeros(N_SUMS)
        for k in range(n_samples):
            stroke, rate, force, body_acc, tire = kernels.measure_one(state, 0, roads[b, k],
                                                                      car, table)
            v_s = state[1, 0]
            value = law_output(code, params[b], surface, band, ratio, v_s, stroke, rate)
            if force_law:  # the exact inverse: the current whose force one step ahead is it
                current = root_current(table, value, stroke, rate, state[4, 0], dt,
                                       current_max)
            else:
                current = value
            if k >= settle:
                accumulate_sample(sums, state, body_acc, tire, current)
            if k + 1 < n_samples:
                kernels.step_one(state, 0, current, roads[b, k], roads[b, k + 1], car, table,
                                 current_max, dt)
        write_figures(sums, out[b])
    return out


@dataclass
class ExactLoopModel:
    """Drop-in for :class:`.fast_loop.LoopModel` whose force laws use the exact inverse."""

    car_params: QuarterCarParams
    damper: BoucWenDamper
    dt_s: float = 1e-3
    surface: FuzzySurface | None = None

    def __post_init__(self) -> None:
        if self.surface is None:
            self.surface = default_surface()
        self._car = kernels.car_vector(self.car_params, self.dt_s)
        self._table = kernels.damper_table(self.damper.params)
        self._band = band_vector(self.damper)

    def run(self, law: str, params: np.ndarray, roads: np.ndarray, settle_s: float = 0.0
            ) -> np.ndarray:
        entry = get_law(law)  # the registry's kernel code and output kind
        code = entry.kernel
        surface = self.surface if entry.surface is None else entry.surface()
        roads = np.ascontiguousarray(np.atleast_2d(roads), dtype=float)
        params = gain_rows(entry, params, roads.shape[0])
        settle = int(round(settle_s / self.dt_s))
        return force_law_batch(code, entry.force, params, roads, settle, self._car, self._table,
                               float(self.damper.current_max_A), self.dt_s, self._band,
                               np.ascontiguousarray(surface.values))


def with_c0_scale(damper: BoucWenDamper, scale: float) -> BoucWenDamper:
    """Return the damper with its viscous coefficient c0(I) times ``scale`` at every current."""
    p = damper.params
    return BoucWenDamper(replace(p, c0_N_s_per_mm=tuple(float(scale) * float(c)
                                                        for c in p.c0_N_s_per_mm)))
