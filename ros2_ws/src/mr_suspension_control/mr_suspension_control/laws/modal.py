# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The modal law's arithmetic: heave/pitch/roll skyhook on the full vehicle, four requests.

From the four corners' measured sprung-mass velocities v_b (4,) (m/s, up) the rigid body's
modal rates follow by least squares (exact for a rigid body)::

    qdot = (J^T J)^-1 J^T v_b,   J = [[1, l_i, w_i]]  (4, 3),  qdot = (heave, pitch, roll)

The skyhook asks for modal forces ``W = -(c_heave z', c_pitch theta', c_roll phi')``
(N, N m, N m) and spreads them over the corners with the least-norm solution
``f = J (J^T J)^-1 W`` (forces on the body at each corner, N, up). A damper pushes the body
with -r F, so corner i's damper force request is ``-f_i / r_i``, held inside that damper's
quasi-static band at its present stroke and rate (``law_kernels.quasi_static_force`` at
0 A and at I_max), so each request is one the damper can give and its inverse can answer.

:func:`modal_forces` is the NumPy reference, :func:`modal_forces_kernel` its numba twin
(held equal by test_modal.py). No ROS import.
"""
from __future__ import annotations

from numba import njit
import numpy as np
from numpy.typing import NDArray

from . import kernels as lk

__all__ = ['modal_matrices', 'modal_forces', 'modal_forces_kernel', 'MODAL_GAINS']

#: Gains of the modal law (N s/m, N m s/rad, N m s/rad), in kernel order.
MODAL_GAINS = ('heave_damping_N_s_per_m', 'pitch_damping_N_m_s_per_rad',
               'roll_damping_N_m_s_per_rad')


def modal_matrices(lever_x: NDArray[np.float64], lever_y: NDArray[np.float64]
                   ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """
    J (4, 3), the modal estimator (J^T J)^-1 J^T (3, 4) and the spreader J (J^T J)^-1 (4, 3).

    ``lever_x``, ``lever_y``: corner positions from the centre of gravity (m), (4,).
    """
    jac = np.column_stack([np.ones(4), np.asarray(lever_x, float), np.asarray(lever_y, float)])
    gram_inv = np.linalg.inv(jac.T @ jac)
    return jac, gram_inv @ jac.T, jac @ gram_inv


def modal_forces(body_velocity: NDArray[np.float64], stroke: NDArray[np.float64],
                 stroke_rate: NDArray[np.float64], gains: NDArray[np.float64],
                 estimator: NDArray[np.float64], spreader: NDArray[np.float64],
                 ratio: NDArray[np.float64], bands: NDArray[np.float64]
                 ) -> NDArray[np.float64]:
    """
    Damper force requests (4,) N of the modal skyhook (see the module).

    Parameters
    ----------
    body_velocity, stroke, stroke_rate : ndarray, shape (4,)
        Sprung-mass velocity at each corner (m/s), damper stroke (m) and rate (m/s).
    gains : ndarray, shape (3,)
        :data:`MODAL_GAINS`.
    estimator, spreader : ndarray
        From :func:`modal_matrices`, (3, 4) and (4, 3).
    ratio : ndarray, shape (4,)
        Installation ratios.
    bands : ndarray, shape (4, 7)
        Each damper's ``law_kernels.band_vector``.

    """
    qdot = estimator @ np.asarray(body_velocity, float)
    wrench = -np.asarray(gains, float) * qdot
    request = -(spreader @ wrench) / ratio
    out = np.empty(4)
    for i in range(4):
        b = bands[i]
        rate, x = float(stroke_rate[i]), float(stroke[i])
        shape = np.tanh(rate / b[6])
        low = b[0] * rate + b[1] * x + b[2] * shape
        high = b[3] * rate + b[4] * x + b[5] * shape
        out[i] = min(max(request[i], min(low, high)), max(low, high))
    return out


@njit(cache=True)
def modal_forces_kernel(body_velocity, stroke, stroke_rate, gains, estimator, spreader, ratio,
                        bands, out):
    """Twin of :func:`modal_forces`, writing the four requests into ``out`` (4,)."""
    wrench = np.empty(3)
    for m in range(3):
        q = 0.0
        for i in range(4):
            q += estimator[m, i] * body_velocity[i]
        wrench[m] = -gains[m] * q
    for i in range(4):
        f = 0.0
        for m in range(3):
            f += spreader[i, m] * wrench[m]
        request = -f / ratio[i]
        low = lk.quasi_static_force(bands[i], 0, stroke[i], stroke_rate[i])
        high = lk.quasi_static_force(bands[i], 3, stroke[i], stroke_rate[i])
        lo = min(low, high)
        hi = max(low, high)
        out[i] = min(max(request, lo), hi)
