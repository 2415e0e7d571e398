# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Compiled twin of :meth:`.estimator.CornerEstimator.update_reference` (one sample).

The bridge estimates every sensor frame; the NumPy update costs about 45 µs
per sample in small-matrix overhead, this about 3 µs. The arithmetic is the
reference's, in the same order, with the matrix products written out and the
innovation covariance inverted by Cholesky (it is symmetric positive
definite); ``test_estimator.py`` holds the two equal to rounding.

Memory (``mem``, float64, length 5): z (Bouc-Wen hysteretic variable, 1),
stroke (m), stroke rate (m/s), damper force (N) and, for a Spencer damper
(:func:`update_step_spencer`), the internal stretch w = x - y (mm) of the
latest estimate; the estimator keeps its own states there. Both families share
the Kalman prediction and correction (:func:`_predict`, :func:`_correct`).
"""
from __future__ import annotations

import math

from mr_damper_plant.damper import M_PER_MM
from mr_damper_plant.kernels import coefficients_one, z_step
from mr_damper_plant.spencer_kernels import spencer_force_after, spencer_force_one
from numba import njit
import numpy as np

__all__ = ['update_step', 'update_step_spencer']

_MM_PER_M = 1.0 / M_PER_MM


@njit(cache=True)
def _cholesky_inverse(s, out):
    """Inverse of the symmetric positive definite ``s`` (m, m) into ``out``."""
    m = s.shape[0]
    low = np.zeros((m, m))
    for i in range(m):
        for j in range(i + 1):
            acc = s[i, j]
            for k in range(j):
                acc -= low[i, k] * low[j, k]
            if i == j:
                low[i, i] = math.sqrt(acc)
            else:
                low[i, j] = acc / low[j, j]
    inv_low = np.zeros((m, m))
    for i in range(m):
        inv_low[i, i] = 1.0 / low[i, i]
        for j in range(i):
            acc = 0.0
            for k in range(j, i):
                acc -= low[i, k] * inv_low[k, j]
            inv_low[i, j] = acc / low[i, i]
    for i in range(m):
        for j in range(m):
            acc = 0.0
            for k in range(max(i, j), m):
                acc += inv_low[k, i] * inv_low[k, j]
            out[i, j] = acc


@njit(cache=True, inline='always')
def _mul(a, b, out):
    """Write a b into ``out``, each element summed over k in order."""
    for i in range(a.shape[0]):
        for j in range(b.shape[1]):
            acc = 0.0
            for k in range(a.shape[1]):
                acc += a[i, k] * b[k, j]
            out[i, j] = acc


@njit(cache=True, inline='always')
def _mul_t(a, b, out):
    """Write a b^T into ``out``."""
    for i in range(a.shape[0]):
        for j in range(b.shape[0]):
            acc = 0.0
            for k in range(a.shape[1]):
                acc += a[i, k] * b[j, k]
            out[i, j] = acc


@njit(cache=True, inline='always')
def _mul_vec(a, v, out):
    """Write the product a v into ``out``."""
    for i in range(a.shape[0]):
        acc = 0.0
        for k in range(a.shape[1]):
            acc += a[i, k] * v[k]
        out[i] = acc


@njit(cache=True)
def _predict(x, started, force_in, phi, gamma, r, y, prior):
    """Write the prior of the step into ``prior``: phi x + gamma force_in (first: the stroke)."""
    n = x.shape[0]
    if started:
        _mul_vec(phi, x, prior)
        for i in range(n):
            prior[i] += gamma[i] * force_in
    else:
        for i in range(n):
            prior[i] = x[i]
        prior[0] = y[2] / r


@njit(cache=True)
def _correct(x, p, prior, force_p, started, phi, qd, h, d, rm, y):
    """Update ``x`` and ``p`` in place from ``prior`` and the modelled force there."""
    n = x.shape[0]
    m = y.shape[0]
    innovation = np.empty(m)
    _mul_vec(h, prior, innovation)
    for i in range(m):
        innovation[i] = y[i] - (innovation[i] + d[i] * force_p)
    pp = np.empty((n, n))
    tmp = np.empty((n, n))
    if started:  # pp = phi p phi^T + qd
        _mul(phi, p, tmp)
        _mul_t(tmp, phi, pp)
        for i in range(n):
            for j in range(n):
                pp[i, j] += qd[i, j]
    else:
        for i in range(n):
            for j in range(n):
                pp[i, j] = p[i, j]
    pht = np.empty((n, m))
    _mul_t(pp, h, pht)
    s = np.empty((m, m))  # innovation covariance h pp h^T + rm
    _mul(h, pht, s)
    for i in range(m):
        for j in range(m):
            s[i, j] += rm[i, j]
    s_inv = np.empty((m, m))
    _cholesky_inverse(s, s_inv)
    gain = np.empty((n, m))
    _mul(pht, s_inv, gain)
    hp = np.empty((m, n))
    _mul(h, pp, hp)
    _mul(gain, hp, tmp)
    for i in range(n):  # p = pp - gain h pp, then symmetrised
        for j in range(n):
            p[i, j] = pp[i, j] - tmp[i, j]
    for i in range(n):
        for j in range(i + 1, n):
            v = 0.5 * (p[i, j] + p[j, i])
            p[i, j] = v
            p[j, i] = v
    correction = np.empty(n)
    _mul_vec(gain, innovation, correction)
    for i in range(n):
        x[i] = prior[i] + correction[i]


@njit(cache=True)
def update_step(x, p, mem, started, table, current, phi, qd, gamma, h, d, rm, r, y):
    """
    One Kalman update of the corner filter plus its Bouc-Wen force (in place).

    Parameters
    ----------
    x : ndarray, shape (n,)
        State estimate (see :mod:`.estimator`); replaced by the new one.
    p : ndarray, shape (n, n)
        Its covariance; replaced.
    mem : ndarray, shape (5,)
        z, stroke (m), stroke rate (m/s), force (N) of the previous sample (w unused); replaced.
    started : bool
        False on the first sample (the prior starts on the stroke reading).
    table : ndarray
        The damper's :func:`mr_damper_plant.kernels.damper_table`.
    current : float
        Coil current applied over the step (A, in [0, I_max]).
    phi, qd : ndarray, shape (n, n)
        Transition and process-noise covariance of one sample.
    gamma : ndarray, shape (n,)
        Input vector of the damper force.
    h : ndarray, shape (m, n)
        Measurement matrix.
    d : ndarray, shape (m,)
        The modelled damper force's direct feed-through into the measurements.
    rm : ndarray, shape (m, m)
        Measurement-noise covariance.
    r : float
        Installation ratio.
    y : ndarray, shape (m,)
        Measurements: body and wheel acceleration (m/s^2), stroke (m)[, 0 anchor].

    """
    n = x.shape[0]
    coeffs = coefficients_one(table, current)
    c0, k0, alpha = coeffs[0], coeffs[1], coeffs[2]
    z, stroke, rate = mem[0], mem[1], mem[2]
    prior = np.empty(n)
    _predict(x, started, c0 * rate + k0 * stroke + alpha * z, phi, gamma, r, y, prior)
    stroke_p = r * prior[0]
    rate_p = r * (prior[2] - prior[3])
    z_p = z_step(z, stroke_p - (stroke if started else stroke_p), coeffs[5], coeffs[4],
                 coeffs[3], coeffs[6])
    force_p = c0 * rate_p + k0 * stroke_p + alpha * z_p
    _correct(x, p, prior, force_p, started, phi, qd, h, d, rm, y)
    new_stroke = r * x[0]
    new_rate = r * (x[2] - x[3])
    mem[0] = z_step(z, new_stroke - (stroke if started else new_stroke), coeffs[5], coeffs[4],
                    coeffs[3], coeffs[6])
    mem[1] = new_stroke
    mem[2] = new_rate
    mem[3] = c0 * new_rate + k0 * new_stroke + alpha * mem[0]


@njit(cache=True)
def update_step_spencer(x, p, mem, started, table, tanh_velocity, current, dt, phi, qd, gamma,
                        h, d, rm, r, y):
    """
    One Kalman update of the corner filter plus its Spencer force (in place).

    As :func:`update_step`, with the modified Bouc-Wen damper of
    :mod:`mr_damper_plant.spencer`: ``mem`` (5,) holds z, stroke (m), stroke
    rate (m/s), force (N) and the internal stretch w = x - y (mm); (z, w) advance
    over each stroke increment by :func:`~mr_damper_plant.spencer.spencer_step`
    over ``dt`` (s; none on the first sample), the force is
    :func:`~mr_damper_plant.spencer_kernels.spencer_force_one` (no preload);
    ``table`` is :func:`~mr_damper_plant.spencer_kernels.spencer_table`,
    ``tanh_velocity`` (m/s) its tanh element's, ``current`` the effective command.
    """
    n = x.shape[0]
    z, stroke, rate, w = mem[0], mem[1], mem[2], mem[4]
    prior = np.empty(n)
    _predict(x, started, spencer_force_one(table, tanh_velocity, current, stroke, rate, z, w),
             phi, gamma, r, y, prior)
    stroke_p = r * prior[0]
    rate_p = r * (prior[2] - prior[3])
    elapsed = dt if started else 0.0
    force_p = spencer_force_after(table, tanh_velocity, current, z, w,
                                  (stroke_p - (stroke if started else stroke_p)) * _MM_PER_M,
                                  elapsed, stroke_p, rate_p)[0]
    _correct(x, p, prior, force_p, started, phi, qd, h, d, rm, y)
    new_stroke = r * x[0]
    new_rate = r * (x[2] - x[3])
    force, z_new, w_new = spencer_force_after(
        table, tanh_velocity, current, z, w,
        (new_stroke - (stroke if started else new_stroke)) * _MM_PER_M, elapsed, new_stroke,
        new_rate)
    mem[0] = z_new
    mem[1] = new_stroke
    mem[2] = new_rate
    mem[3] = force
    mem[4] = w_new
