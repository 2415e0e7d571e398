# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Compiled (numba) kernels of the damper and the quarter car.

The same physics as :mod:`~mr_damper_plant.damper` and
:mod:`~mr_damper_plant.quarter_car`, written as scalar loops that numba
compiles, so one plant steps in about a microsecond (the ROS plant node, the
lockstep graph) and a population of plants runs a 10 s road in a fraction of
a second (the grey wolf optimiser). The NumPy modules stay the reference; a
test holds the two equal to rounding.

Array layouts
-------------
damper table : (8, degree + 1)
    Rows c0 (N s/mm), A, alpha (N), beta, gamma, n, k0 (N/mm), x0 (mm), each
    a polynomial in current, highest power first, left-padded with zeros.
car : (6,)
    m_b, m_w, k_s, k_t, installation ratio, coil lag factor exp(-dt / tau) (0 = none).
state : (6, batch)
    x_b, v_b, x_w, v_w, z, current in effect.
"""
from __future__ import annotations

import math

from numba import njit
import numpy as np

from .damper import M_PER_MM
from .params import DAMPER_POLYNOMIAL_FIELDS, DamperParams, QuarterCarParams

__all__ = ['damper_table', 'car_vector', 'STATE_ROWS', 'qc_step', 'qc_measure', 'z_step',
           'MEASURE_ROWS', 'step_one', 'measure_one']

STATE_ROWS = ('x_b', 'v_b', 'x_w', 'v_w', 'z', 'current')
#: Rows of :func:`qc_measure`'s output, the fields of
#: :class:`~mr_damper_plant.quarter_car.Measurement` in order.
MEASURE_ROWS = ('body_velocity', 'wheel_velocity', 'stroke', 'stroke_rate', 'damper_force',
                'body_acceleration', 'deflection', 'tire_load', 'current', 'z')
_Z_FLOOR = 1e-12
_MM_PER_M = 1.0 / M_PER_MM


def damper_table(params: DamperParams) -> np.ndarray:
    """Pack a damper's current laws into the (8, degree + 1) table of the kernels."""
    polys = [getattr(params, name) for name in DAMPER_POLYNOMIAL_FIELDS]
    width = max(len(p) for p in polys)
    table = np.zeros((len(polys), width))
    for row, poly in enumerate(polys):
        table[row, width - len(poly):] = poly
    return table


def car_vector(params: QuarterCarParams, dt_s: float) -> np.ndarray:
    """Pack the quarter-car constants into the (6,) vector of the kernels."""
    lag = (0.0 if params.coil_time_constant_s == 0
           else math.exp(-dt_s / params.coil_time_constant_s))
    return np.array([params.sprung_mass_kg, params.unsprung_mass_kg,
                     params.spring_stiffness_N_per_m, params.tire_stiffness_N_per_m,
                     params.installation_ratio, lag])


@njit(cache=True, inline='always')
def _poly(table, row, x):
    value = 0.0
    for j in range(table.shape[1]):
        value = value * x + table[row, j]
    return value


@njit(cache=True)
def coefficients_one(table, current):
    """
    Bouc-Wen coefficients at ``current`` (A, already in [0, I_max]) from a :func:`damper_table`.

    Scalar twin of :meth:`mr_damper_plant.damper.BoucWenDamper.coefficients`:
    (c0 N s/m, k0 N/m, alpha N, A, beta, gamma (1/mm), n).
    """
    return (_poly(table, 0, current) * _MM_PER_M, _poly(table, 6, current) * _MM_PER_M,
            _poly(table, 2, current), _poly(table, 1, current), _poly(table, 3, current),
            _poly(table, 4, current), _poly(table, 5, current))


@njit(cache=True, inline='always')
def _z_exact(z, du, s, gamma, beta, amplitude):
    # z = 0 takes the sign of the motion (twin of damper._z_exact).
    sign_z = 1.0 if z > 0.0 else (-1.0 if z < 0.0 else s)
    lam = gamma + s * beta * sign_z
    z_inf = s * amplitude / lam
    if sign_z != s and z != 0.0:
        ratio = z_inf / (z_inf - z)
        u_zero = -math.log(max(min(ratio, 1.0), 1e-300)) / lam
        if du > u_zero:
            lam_after = gamma + beta
            z_inf_after = s * amplitude / lam_after
            return -z_inf_after * math.expm1(-lam_after * (du - u_zero))
    # z + (z_inf - z)(1 - e^-x) keeps precision when lambda du is tiny (n > 1 near z = 0).
    return z - (z_inf - z) * math.expm1(-lam * du)


@njit(cache=True)
def z_step(z, increment_m, gamma, beta, amplitude, n):
    """Scalar twin of :func:`mr_damper_plant.damper.z_update`."""
    du = abs(increment_m) * _MM_PER_M
    s = 1.0 if increment_m >= 0.0 else -1.0
    exponent = n - 1.0
    if exponent == 0.0:
        return _z_exact(z, du, s, gamma, beta, amplitude)
    factor = max(abs(z), _Z_FLOOR) ** exponent
    predicted = _z_exact(z, du, s, gamma * factor, beta * factor, amplitude)
    factor = max(0.5 * (abs(z) + abs(predicted)), _Z_FLOOR) ** exponent
    return _z_exact(z, du, s, gamma * factor, beta * factor, amplitude)


@njit(cache=True, inline='always')
def _accelerations(car, x_b, v_b, x_w, v_w, z0, stroke0, c0, k0, alpha, amp, beta, gamma, n,
                   road):
    r = car[4]
    stroke = r * (x_b - x_w)
    z = z_step(z0, stroke - stroke0, gamma, beta, amp, n)
    force = c0 * r * (v_b - v_w) + k0 * stroke + alpha * z
    spring = car[2] * (x_b - x_w)
    a_b = (-spring - r * force) / car[0]
    a_w = (spring + r * force - car[3] * (x_w - road)) / car[1]
    return a_b, a_w


@njit(cache=True)
def step_one(state, b, command, road0, road1, car, table, current_max, dt):
    """Advance plant ``b`` of ``state`` (6, batch) by ``dt`` in place (see :func:`qc_step`)."""
    h = dt
    cmd = command
    if not (cmd >= 0.0):  # also catches NaN
        cmd = 0.0
    elif cmd > current_max:
        cmd = current_max
    lag = car[5]
    current = cmd + (state[5, b] - cmd) * lag if lag > 0.0 else cmd
    c0 = _poly(table, 0, current) * _MM_PER_M
    amp = _poly(table, 1, current)
    alpha = _poly(table, 2, current)
    beta = _poly(table, 3, current)
    gamma = _poly(table, 4, current)
    n = _poly(table, 5, current)
    k0 = _poly(table, 6, current) * _MM_PER_M
    x_b = state[0, b]
    v_b = state[1, b]
    x_w = state[2, b]
    v_w = state[3, b]
    z0 = state[4, b]
    rm = 0.5 * (road0 + road1)
    stroke0 = car[4] * (x_b - x_w)
    a1b, a1w = _accelerations(car, x_b, v_b, x_w, v_w, z0, stroke0,
                              c0, k0, alpha, amp, beta, gamma, n, road0)
    xb2 = x_b + 0.5 * h * v_b
    vb2 = v_b + 0.5 * h * a1b
    xw2 = x_w + 0.5 * h * v_w
    vw2 = v_w + 0.5 * h * a1w
    a2b, a2w = _accelerations(car, xb2, vb2, xw2, vw2, z0, stroke0,
                              c0, k0, alpha, amp, beta, gamma, n, rm)
    xb3 = x_b + 0.5 * h * vb2
    vb3 = v_b + 0.5 * h * a2b
    xw3 = x_w + 0.5 * h * vw2
    vw3 = v_w + 0.5 * h * a2w
    a3b, a3w = _accelerations(car, xb3, vb3, xw3, vw3, z0, stroke0,
                              c0, k0, alpha, amp, beta, gamma, n, rm)
    xb4 = x_b + h * vb3
    vb4 = v_b + h * a3b
    xw4 = x_w + h * vw3
    vw4 = v_w + h * a3w
    a4b, a4w = _accelerations(car, xb4, vb4, xw4, vw4, z0, stroke0,
                              c0, k0, alpha, amp, beta, gamma, n, road1)
    x_b_new = x_b + h / 6.0 * (v_b + 2.0 * vb2 + 2.0 * vb3 + vb4)
    v_b_new = v_b + h / 6.0 * (a1b + 2.0 * a2b + 2.0 * a3b + a4b)
    x_w_new = x_w + h / 6.0 * (v_w + 2.0 * vw2 + 2.0 * vw3 + vw4)
    v_w_new = v_w + h / 6.0 * (a1w + 2.0 * a2w + 2.0 * a3w + a4w)
    state[0, b] = x_b_new
    state[1, b] = v_b_new
    state[2, b] = x_w_new
    state[3, b] = v_w_new
    state[4, b] = z_step(z0, car[4] * (x_b_new - x_w_new) - stroke0, gamma, beta, amp, n)
    state[5, b] = current


@njit(cache=True)
def qc_step(state, command, road0, road1, car, table, current_max, dt):
    """
    Advance every plant of ``state`` (6, batch) by ``dt`` in place.

    ``command`` (A), ``road0`` and ``road1`` (m) have shape (batch,). A NaN
    command becomes the fail-safe 0 A; others are clamped to [0, current_max].
    """
    for b in range(state.shape[1]):
        step_one(state, b, command[b], road0[b], road1[b], car, table, current_max, dt)


@njit(cache=True)
def measure_one(state, b, road, car, table):
    """Stroke, stroke rate, damper force, body acceleration, tyre load of plant ``b``."""
    r = car[4]
    current = state[5, b]
    c0 = _poly(table, 0, current) * _MM_PER_M
    alpha = _poly(table, 2, current)
    k0 = _poly(table, 6, current) * _MM_PER_M
    deflection = state[0, b] - state[2, b]
    stroke = r * deflection
    rate = r * (state[1, b] - state[3, b])
    force = c0 * rate + k0 * stroke + alpha * state[4, b]
    body_acceleration = (-car[2] * deflection - r * force) / car[0]
    tire_load = car[3] * (state[2, b] - road)
    return stroke, rate, force, body_acceleration, tire_load


@njit(cache=True)
def sample_one(state, b, road, car, table):
    """Return the rows of :data:`MEASURE_ROWS` (and z) of plant ``b`` as one tuple of floats."""
    stroke, rate, force, body_acceleration, tire_load = measure_one(state, b, road, car, table)
    return (state[1, b], state[3, b], stroke, rate, force, body_acceleration,
            state[0, b] - state[2, b], tire_load, state[5, b], state[4, b])


@njit(cache=True)
def step_sample_one(state, b, command, road0, road1, car, table, current_max, dt):
    """:func:`step_one` then :func:`sample_one` at ``road1``: one call a node sample."""
    step_one(state, b, command, road0, road1, car, table, current_max, dt)
    return sample_one(state, b, road1, car, table)


@njit(cache=True)
def qc_measure(state, road, car, table, out):
    """Fill ``out`` (10, batch) with the rows of :data:`MEASURE_ROWS` at the present sample."""
    for b in range(state.shape[1]):
        stroke, rate, force, body_acceleration, tire_load = measure_one(state, b, road[b], car,
                                                                        table)
        out[0, b] = state[1, b]
        out[1, b] = state[3, b]
        out[2, b] = stroke
        out[3, b] = rate
        out[4, b] = force
        out[5, b] = body_acceleration
        out[6, b] = state[0, b] - state[2, b]
        out[7, b] = tire_load
        out[8, b] = state[5, b]
        out[9, b] = state[4, b]
