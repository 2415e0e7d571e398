# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Compiled (numba) quarter car with the modified (Spencer) Bouc-Wen damper.

The scalar twin of :class:`~mr_damper_plant.spencer_car.SpencerQuarterCar`'s
NumPy step (the same RK4, the same (z, w) update per stage from the start of
the step, :func:`~mr_damper_plant.spencer.spencer_step`; the same held command
through the driver lag with its own falling rate), as
:mod:`~mr_damper_plant.kernels` is for the paper's damper. A test holds the
two equal to rounding.

Array layouts
-------------
table : (11, degree + 1)
    Rows c0, c1 (N s/mm), k0, k1 (N/mm), x0 (mm), alpha (N), A, beta, gamma,
    n, tanh force (N), each a polynomial in the command, highest power first,
    left-padded with zeros (:func:`spencer_table`).
car : (6,)
    :func:`~mr_damper_plant.kernels.car_vector` (its lag entry is not used:
    the lag factors are arguments).
state : (6, batch) and w : (batch,)
    x_b, v_b, x_w, v_w, z, command in effect; w the element stretch (mm).
"""
from __future__ import annotations

import math

from numba import njit
import numpy as np

from .damper import M_PER_MM
from .params import DamperParams
from .spencer import spencer_step

__all__ = ['SPENCER_TABLE_ROWS', 'spencer_table', 'spencer_step_one', 'spencer_qc_step',
           'spencer_force_one', 'spencer_force_after', 'spencer_qc_measure', 'spencer_measure_one',
           'spencer_sample_one', 'spencer_step_sample_one']

SPENCER_TABLE_ROWS = ('c0_N_s_per_mm', 'c1_N_s_per_mm', 'k0_N_per_mm', 'k1_N_per_mm', 'x0_mm',
                      'alpha_N', 'A', 'beta', 'gamma', 'n', 'tanh_force_N')
_MM_PER_M = 1.0 / M_PER_MM


def spencer_table(params: DamperParams) -> np.ndarray:
    """Pack a Spencer damper's laws into the (11, degree + 1) table of the kernels."""
    polys = [getattr(params, name) for name in SPENCER_TABLE_ROWS]
    width = max(len(p) for p in polys)
    table = np.zeros((len(polys), width))
    for row, poly in enumerate(polys):
        table[row, width - len(poly):] = poly
    return table


@njit(cache=True, inline='always')
def _poly(table, row, x):
    value = 0.0
    for j in range(table.shape[1]):
        value = value * x + table[row, j]
    return value


@njit(cache=True)
def spencer_force_one(table, tanh_velocity, u, stroke_m, rate_m_per_s, z, w):
    """Scalar twin of :meth:`SpencerDamper.force` (no preload) at command ``u``."""
    c0 = _poly(table, 0, u)
    c1 = _poly(table, 1, u)
    x_mm = stroke_m * _MM_PER_M
    rate = rate_m_per_s * _MM_PER_M
    y_rate = (_poly(table, 5, u) * z + c0 * rate + _poly(table, 2, u) * w) / (c0 + c1)
    force = c1 * y_rate + _poly(table, 3, u) * x_mm
    if tanh_velocity > 0.0:
        force += _poly(table, 10, u) * math.tanh(rate_m_per_s / tanh_velocity)
    return force


@njit(cache=True)
def spencer_force_after(table, tanh_velocity, u, z, w, dx_mm, dt, stroke_m, rate_m_per_s):
    """
    Force (N) after one step of (z, w) over ``dx_mm`` at command ``u``: (force, z, w).

    Scalar twin of :func:`~mr_damper_plant.spencer.spencer_update` followed by
    :meth:`~mr_damper_plant.spencer.SpencerDamper.force` at (``stroke_m``,
    ``rate_m_per_s``), the end of the step (no preload).
    """
    z_new, w_new = spencer_step(z, w, dx_mm, dt, _poly(table, 0, u), _poly(table, 1, u),
                                _poly(table, 2, u), _poly(table, 5, u), _poly(table, 6, u),
                                _poly(table, 7, u), _poly(table, 8, u), _poly(table, 9, u))
    return (spencer_force_one(table, tanh_velocity, u, stroke_m, rate_m_per_s, z_new, w_new),
            z_new, w_new)


@njit(cache=True, inline='always')
def _stage(table, tanh_velocity, car, u, x_b, v_b, x_w, v_w, z0, w0, stroke0, elapsed, road):
    r = car[4]
    stroke = r * (x_b - x_w)
    z, w = spencer_step(z0, w0, (stroke - stroke0) * _MM_PER_M, elapsed, _poly(table, 0, u),
                        _poly(table, 1, u), _poly(table, 2, u), _poly(table, 5, u),
                        _poly(table, 6, u), _poly(table, 7, u), _poly(table, 8, u),
                        _poly(table, 9, u))
    force = spencer_force_one(table, tanh_velocity, u, stroke, r * (v_b - v_w), z, w)
    spring = car[2] * (x_b - x_w)
    a_b = (-spring - r * force) / car[0]
    a_w = (spring + r * force - car[3] * (x_w - road)) / car[1]
    return a_b, a_w


@njit(cache=True)
def spencer_step_one(state, w, b, command, road0, road1, car, table, tanh_velocity, lag,
                     fall_lag, current_max, dt):
    """Advance plant ``b`` by ``dt`` holding ``command`` (NaN: 0; clamped to [0, max])."""
    if command != command:
        command = 0.0
    command = min(max(command, 0.0), current_max)
    u = state[5, b]
    if lag > 0.0:
        u = command + (u - command) * (fall_lag if command < u else lag)
    else:
        u = command
    state[5, b] = u
    x_b, v_b, x_w, v_w, z0 = state[0, b], state[1, b], state[2, b], state[3, b], state[4, b]
    w0 = w[b]
    r = car[4]
    stroke0 = r * (x_b - x_w)
    road_mid = 0.5 * (road0 + road1)
    h = dt
    a1, c1 = _stage(table, tanh_velocity, car, u, x_b, v_b, x_w, v_w, z0, w0, stroke0, 0.0,
                    road0)
    a2, c2 = _stage(table, tanh_velocity, car, u, x_b + 0.5 * h * v_b, v_b + 0.5 * h * a1,
                    x_w + 0.5 * h * v_w, v_w + 0.5 * h * c1, z0, w0, stroke0, 0.5 * h, road_mid)
    v_b2, v_w2 = v_b + 0.5 * h * a1, v_w + 0.5 * h * c1
    a3, c3 = _stage(table, tanh_velocity, car, u, x_b + 0.5 * h * v_b2, v_b + 0.5 * h * a2,
                    x_w + 0.5 * h * v_w2, v_w + 0.5 * h * c2, z0, w0, stroke0, 0.5 * h, road_mid)
    v_b3, v_w3 = v_b + 0.5 * h * a2, v_w + 0.5 * h * c2
    a4, c4 = _stage(table, tanh_velocity, car, u, x_b + h * v_b3, v_b + h * a3, x_w + h * v_w3,
                    v_w + h * c3, z0, w0, stroke0, h, road1)
    v_b4, v_w4 = v_b + h * a3, v_w + h * c3
    x_b_new = x_b + h / 6.0 * (v_b + 2.0 * v_b2 + 2.0 * v_b3 + v_b4)
    v_b_new = v_b + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    x_w_new = x_w + h / 6.0 * (v_w + 2.0 * v_w2 + 2.0 * v_w3 + v_w4)
    v_w_new = v_w + h / 6.0 * (c1 + 2.0 * c2 + 2.0 * c3 + c4)
    z, w_new = spencer_step(z0, w0, (r * (x_b_new - x_w_new) - stroke0) * _MM_PER_M, h,
                            _poly(table, 0, u), _poly(table, 1, u), _poly(table, 2, u),
                            _poly(table, 5, u), _poly(table, 6, u), _poly(table, 7, u),
                            _poly(table, 8, u), _poly(table, 9, u))
    state[0, b] = x_b_new
    state[1, b] = v_b_new
    state[2, b] = x_w_new
    state[3, b] = v_w_new
    state[4, b] = z
    w[b] = w_new


@njit(cache=True)
def spencer_qc_step(state, w, command, road0, road1, car, table, tanh_velocity, lag, fall_lag,
                    current_max, dt):
    """Advance every plant of ``state`` (6, batch) and ``w`` (batch,) by ``dt`` in place."""
    for b in range(state.shape[1]):
        spencer_step_one(state, w, b, command[b], road0[b], road1[b], car, table, tanh_velocity,
                         lag, fall_lag, current_max, dt)


@njit(cache=True)
def spencer_measure_one(state, w, b, road, car, table, tanh_velocity):
    """Stroke, stroke rate, damper force, body acceleration, tyre load of plant ``b``."""
    r = car[4]
    deflection = state[0, b] - state[2, b]
    stroke = r * deflection
    rate = r * (state[1, b] - state[3, b])
    force = spencer_force_one(table, tanh_velocity, state[5, b], stroke, rate, state[4, b], w[b])
    body_acceleration = (-car[2] * deflection - r * force) / car[0]
    return stroke, rate, force, body_acceleration, car[3] * (state[2, b] - road)


@njit(cache=True)
def spencer_sample_one(state, w, b, road, car, table, tanh_velocity):
    """Return the rows of :data:`~mr_damper_plant.kernels.MEASURE_ROWS` of plant ``b``."""
    stroke, rate, force, body_acceleration, tire_load = spencer_measure_one(
        state, w, b, road, car, table, tanh_velocity)
    return (state[1, b], state[3, b], stroke, rate, force, body_acceleration,
            state[0, b] - state[2, b], tire_load, state[5, b], state[4, b])


@njit(cache=True)
def spencer_step_sample_one(state, w, b, command, road0, road1, car, table, tanh_velocity,
                            lag, fall_lag, current_max, dt):
    """:func:`spencer_step_one` then :func:`spencer_sample_one` at ``road1`` (a node sample)."""
    spencer_step_one(state, w, b, command, road0, road1, car, table, tanh_velocity, lag,
                     fall_lag, current_max, dt)
    return spencer_sample_one(state, w, b, road1, car, table, tanh_velocity)


@njit(cache=True)
def spencer_qc_measure(state, w, road, car, table, tanh_velocity, out):
    """Fill ``out`` (10, batch) with :data:`~mr_damper_plant.kernels.MEASURE_ROWS`."""
    for b in range(state.shape[1]):
        row = spencer_sample_one(state, w, b, road[b], car, table, tanh_velocity)
        for i in range(10):
            out[i, b] = row[i]
