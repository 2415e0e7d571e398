# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Compiled (numba) twin of :class:`~mr_damper_plant.full_vehicle.FullVehicle`.

The same arithmetic as the NumPy reference, as scalar loops, so one vehicle steps in a
few microseconds (the full-vehicle plant node, lockstep at several kHz) and a population
runs a road quickly (the optimiser). A test holds the two equal to rounding.

Array layouts
-------------
consts : (11, 4)
    Rows per corner: lever x (m), lever y (m), m_w (kg), k_s (N/m), k_t (N/m), ratio,
    anti-roll k (N/m), coil lag factor exp(-dt/tau) (0 = none), I_max (A); row 9:
    m_body (kg), I_pitch, I_roll (kg m^2), 0; row 10: seat x, seat y (m), 0, 0.
tables : (4, 8, width)
    Each corner's damper table (:func:`mr_damper_plant.kernels.damper_table`).
state : (22, batch)
    :attr:`FullVehicle.state`.
measure : (47, batch)
    Per corner (4 rows each): body velocity, wheel velocity, stroke, stroke rate, damper
    force, body acceleration, deflection, tyre load, current, z; then modal velocity (3),
    modal acceleration (3), seat acceleration (1).
"""
from __future__ import annotations

from numba import njit
import numpy as np

from .kernels import _MM_PER_M, _poly, damper_table, z_step

__all__ = ['vehicle_vector', 'damper_tables', 'fv_step', 'fv_step_one', 'fv_measure',
           'fv_measure_one', 'unpack_measure', 'N_MEASURE', 'MEASURE_LAYOUT']

N_MEASURE = 47
#: name -> (first row, rows) of the measure array.
MEASURE_LAYOUT = {
    'body_velocity': (0, 4), 'wheel_velocity': (4, 4), 'stroke': (8, 4),
    'stroke_rate': (12, 4), 'damper_force': (16, 4), 'body_acceleration': (20, 4),
    'deflection': (24, 4), 'tire_load': (28, 4), 'current': (32, 4), 'z': (36, 4),
    'modal_velocity': (40, 3), 'modal_acceleration': (43, 3), 'seat_acceleration': (46, 1),
}


def vehicle_vector(car) -> np.ndarray:
    """Pack a :class:`FullVehicle`'s constants into the (11, 4) array of the kernels."""
    p = car.params
    out = np.zeros((11, 4))
    out[0], out[1], out[2], out[3] = car.lx, car.ly, car.m_w, car.k_s
    out[4], out[5], out[6], out[7], out[8] = car.k_t, car.ratio, car.k_arb, car.lag, \
        car.current_max
    out[9, :3] = (p.body_mass_kg, p.pitch_inertia_kg_m2, p.roll_inertia_kg_m2)
    out[10, :2] = (p.seat_x_m, p.seat_y_m)
    return out


def damper_tables(dampers) -> np.ndarray:
    """Stack four damper tables, left-padded with zeros to one width: (4, 8, width)."""
    tables = [damper_table(d.params) for d in dampers]
    width = max(t.shape[1] for t in tables)
    out = np.zeros((len(tables), tables[0].shape[0], width))
    for i, t in enumerate(tables):
        out[i, :, width - t.shape[1]:] = t
    return out


def unpack_measure(out: np.ndarray) -> dict:
    """Return the measure array as the dict of :meth:`FullVehicle.measure` (copies)."""
    result = {name: out[row:row + n].copy() for name, (row, n) in MEASURE_LAYOUT.items()}
    result['seat_acceleration'] = result['seat_acceleration'][0]
    return result


@njit(cache=True, inline='always')
def _forces(consts, y, zeta0, stroke0, cf, f, force):
    """Corner forces on the body f (4,) and damper forces (4,) at mechanical state y (14,)."""
    d = np.empty(4)
    for i in range(4):
        x_b = y[0] + consts[0, i] * y[1] + consts[1, i] * y[2]
        v_b = y[3] + consts[0, i] * y[4] + consts[1, i] * y[5]
        d[i] = x_b - y[6 + i]
        r = consts[5, i]
        stroke = r * d[i]
        z = z_step(zeta0[i], stroke - stroke0[i], cf[4, i], cf[3, i], cf[1, i], cf[5, i])
        force[i] = cf[0, i] * r * (v_b - y[10 + i]) + cf[6, i] * stroke + cf[2, i] * z
    for i in range(4):
        other = i + 1 if i % 2 == 0 else i - 1
        f[i] = (-consts[3, i] * d[i] - consts[5, i] * force[i]
                - consts[6, i] * (d[i] - d[other]))


@njit(cache=True, inline='always')
def _rates(consts, y, zeta0, stroke0, cf, road, out, f, force):
    _forces(consts, y, zeta0, stroke0, cf, f, force)
    heave = 0.0
    pitch = 0.0
    roll = 0.0
    for i in range(4):
        heave += f[i]
        pitch += consts[0, i] * f[i]
        roll += consts[1, i] * f[i]
    out[0] = y[3]
    out[1] = y[4]
    out[2] = y[5]
    out[3] = heave / consts[9, 0]
    out[4] = pitch / consts[9, 1]
    out[5] = roll / consts[9, 2]
    for i in range(4):
        out[6 + i] = y[10 + i]
        out[10 + i] = (-f[i] - consts[4, i] * (y[6 + i] - road[i])) / consts[2, i]


@njit(cache=True)
def fv_step_one(state, b, command, road0, road1, consts, tables, dt):
    """
    Advance vehicle ``b`` of ``state`` (22, batch) by ``dt`` in place.

    ``command`` (4,) A (NaN -> 0 A, clamped to [0, I_max]); ``road0``, ``road1`` (4,) m.
    """
    cf = np.empty((7, 4))  # c0 (N s/m), A, alpha, beta, gamma, n, k0 (N/m) per corner
    for i in range(4):
        cmd = command[i]
        if not (cmd >= 0.0):  # also catches NaN
            cmd = 0.0
        elif cmd > consts[8, i]:
            cmd = consts[8, i]
        lag = consts[7, i]
        current = cmd + (state[18 + i, b] - cmd) * lag if lag > 0.0 else cmd
        state[18 + i, b] = current
        cf[0, i] = _poly(tables[i], 0, current) * _MM_PER_M
        cf[1, i] = _poly(tables[i], 1, current)
        cf[2, i] = _poly(tables[i], 2, current)
        cf[3, i] = _poly(tables[i], 3, current)
        cf[4, i] = _poly(tables[i], 4, current)
        cf[5, i] = _poly(tables[i], 5, current)
        cf[6, i] = _poly(tables[i], 6, current) * _MM_PER_M
    y = np.empty(14)
    for j in range(14):
        y[j] = state[j, b]
    zeta0 = np.empty(4)
    stroke0 = np.empty(4)
    mid = np.empty(4)
    for i in range(4):
        zeta0[i] = state[14 + i, b]
        stroke0[i] = consts[5, i] * (y[0] + consts[0, i] * y[1] + consts[1, i] * y[2]
                                     - y[6 + i])
        mid[i] = 0.5 * (road0[i] + road1[i])
    f = np.empty(4)
    force = np.empty(4)
    k1 = np.empty(14)
    k2 = np.empty(14)
    k3 = np.empty(14)
    k4 = np.empty(14)
    ys = np.empty(14)
    h = dt
    _rates(consts, y, zeta0, stroke0, cf, road0, k1, f, force)
    for j in range(14):
        ys[j] = y[j] + 0.5 * h * k1[j]
    _rates(consts, ys, zeta0, stroke0, cf, mid, k2, f, force)
    for j in range(14):
        ys[j] = y[j] + 0.5 * h * k2[j]
    _rates(consts, ys, zeta0, stroke0, cf, mid, k3, f, force)
    for j in range(14):
        ys[j] = y[j] + h * k3[j]
    _rates(consts, ys, zeta0, stroke0, cf, road1, k4, f, force)
    for j in range(14):
        state[j, b] = y[j] + h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    for i in range(4):
        stroke1 = consts[5, i] * (state[0, b] + consts[0, i] * state[1, b]
                                  + consts[1, i] * state[2, b] - state[6 + i, b])
        state[14 + i, b] = z_step(zeta0[i], stroke1 - stroke0[i], cf[4, i], cf[3, i],
                                  cf[1, i], cf[5, i])


@njit(cache=True)
def fv_step(state, command, road0, road1, consts, tables, dt):
    """Advance every vehicle of ``state`` (22, batch); ``command``, roads (4, batch)."""
    for b in range(state.shape[1]):
        fv_step_one(state, b, command[:, b], road0[:, b], road1[:, b], consts, tables, dt)


@njit(cache=True)
def fv_measure_one(state, b, road, consts, tables, out):
    """Fill ``out`` (47,) with vehicle ``b``'s outputs (see the module) on ``road`` (4,)."""
    y = np.empty(14)
    for j in range(14):
        y[j] = state[j, b]
    d = np.empty(4)
    f = np.empty(4)
    for i in range(4):
        current = state[18 + i, b]
        c0 = _poly(tables[i], 0, current) * _MM_PER_M
        alpha = _poly(tables[i], 2, current)
        k0 = _poly(tables[i], 6, current) * _MM_PER_M
        r = consts[5, i]
        v_b = y[3] + consts[0, i] * y[4] + consts[1, i] * y[5]
        d[i] = y[0] + consts[0, i] * y[1] + consts[1, i] * y[2] - y[6 + i]
        stroke = r * d[i]
        rate = r * (v_b - y[10 + i])
        force = c0 * rate + k0 * stroke + alpha * state[14 + i, b]
        out[i] = v_b
        out[4 + i] = y[10 + i]
        out[8 + i] = stroke
        out[12 + i] = rate
        out[16 + i] = force
        out[24 + i] = d[i]
        out[28 + i] = consts[4, i] * (y[6 + i] - road[i])
        out[32 + i] = current
        out[36 + i] = state[14 + i, b]
    heave = 0.0
    pitch = 0.0
    roll = 0.0
    for i in range(4):
        other = i + 1 if i % 2 == 0 else i - 1
        f[i] = (-consts[3, i] * d[i] - consts[5, i] * out[16 + i]
                - consts[6, i] * (d[i] - d[other]))
        heave += f[i]
        pitch += consts[0, i] * f[i]
        roll += consts[1, i] * f[i]
    a_h = heave / consts[9, 0]
    a_p = pitch / consts[9, 1]
    a_r = roll / consts[9, 2]
    for i in range(4):
        out[20 + i] = a_h + consts[0, i] * a_p + consts[1, i] * a_r
    out[40] = y[3]
    out[41] = y[4]
    out[42] = y[5]
    out[43] = a_h
    out[44] = a_p
    out[45] = a_r
    out[46] = a_h + consts[10, 0] * a_p + consts[10, 1] * a_r


@njit(cache=True)
def fv_measure(state, road, consts, tables, out):
    """Fill ``out`` (47, batch) for every vehicle; ``road`` (4, batch)."""
    row = np.empty(out.shape[0])
    for b in range(state.shape[1]):
        fv_measure_one(state, b, road[:, b], consts, tables, row)
        for j in range(out.shape[0]):
            out[j, b] = row[j]
