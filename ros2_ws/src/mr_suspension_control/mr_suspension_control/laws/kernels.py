# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Compiled scalar forms of the control laws.

They are shared by the ROS controller node and the optimiser's closed loop
(:mod:`.fast_loop`).

Each function is the one-sample twin of a law in :mod:`.controllers`, with
the same operations in the same order; a test holds the two equal. A node
calling the NumPy law on arrays of one element pays about 40 µs per sample
in overhead; these take about a microsecond.

Band vector (7,): viscous (N s/m), stiffness (N/m) and saturated hysteretic
force (N) at 0 A, the same at I_max, then the rate scale (m/s) of the tanh
that smooths the hysteretic force's sign (see
:func:`~mr_suspension_control.laws.controllers.passive_force_estimate`).
"""
from __future__ import annotations

import math

from mr_damper_plant.damper import BoucWenDamper, HYSTERESIS_RATE_SCALE_M_PER_S
from numba import njit
import numpy as np

__all__ = ['band_vector', 'surface_value', 'quasi_static_force', 'fuzzy_request',
           'band_request', 'law_output', 'PASSIVE', 'SKYHOOK', 'FUZZY', 'BAND_SKYHOOK']

#: Kernel codes of :func:`law_output` (the registry assigns them).
PASSIVE, SKYHOOK, FUZZY, BAND_SKYHOOK = 0, 1, 2, 3


def band_vector(damper: BoucWenDamper) -> np.ndarray:
    """Return the (7,) band vector of a damper (see the module docstring)."""
    return np.append(damper.quasi_static_band(), HYSTERESIS_RATE_SCALE_M_PER_S)


@njit(cache=True, inline='always')
def surface_value(values, x, y):
    """Bilinear read of a fuzzy surface on [-1, 1]^2 (twin of ``FuzzySurface.__call__``)."""
    n = values.shape[0] - 1
    u = (min(max(x, -1.0), 1.0) + 1.0) * 0.5 * n
    v = (min(max(y, -1.0), 1.0) + 1.0) * 0.5 * n
    i = min(int(u), n - 1)
    j = min(int(v), n - 1)
    fu = u - i
    fv = v - j
    return ((1 - fu) * (1 - fv) * values[i, j] + fu * (1 - fv) * values[i + 1, j]
            + (1 - fu) * fv * values[i, j + 1] + fu * fv * values[i + 1, j + 1])


@njit(cache=True, inline='always')
def quasi_static_force(band, offset, stroke, rate):
    """c0 v + k0 x + alpha z_sat tanh(v / v0), coefficients at ``band[offset:offset+3]``."""
    return (band[offset] * rate + band[offset + 1] * stroke
            + band[offset + 2] * math.tanh(rate / band[6]))


@njit(cache=True)
def fuzzy_request(values, band, k_a, k_v, k_u, c_sky, v_s, stroke, rate):
    """Fuzzy skyhook force request (N): F_0A + K_u u c_sky V_rel."""
    u = surface_value(values, k_a * v_s, k_v * rate)
    return quasi_static_force(band, 0, stroke, rate) + k_u * u * c_sky * rate


@njit(cache=True)
def band_request(band, c_sky, c_gnd, k_neg, ratio, v_s, stroke, rate):
    """
    Request of the band skyhook (N): a sky/groundhook force less a stroke term, in the band.

    Parameters
    ----------
    band : ndarray, shape (7,)
        :func:`band_vector` of the damper.
    c_sky, c_gnd : float
        Skyhook and groundhook dampings (N s/m, on the body and the wheel).
    k_neg : float
        Negative stiffness (N/m, at the damper): ``k_neg * stroke`` is taken off the
        request, cancelling part of the spring's force on the body; 0 leaves the
        sky/groundhook request exactly as it was.
    ratio : float
        Installation ratio r (stroke = r x wheel travel).
    v_s, stroke, rate : float
        Body velocity (m/s), stroke (m) and stroke rate (m/s).

    Returns
    -------
    float
        (c_sky v_s - c_gnd v_w) / r - k_neg x, held between the quasi-static forces at
        0 A and at I_max (N).

    """
    v_w = v_s - rate / ratio
    target = (c_sky * v_s - c_gnd * v_w) / ratio - k_neg * stroke
    low = quasi_static_force(band, 0, stroke, rate)
    high = quasi_static_force(band, 3, stroke, rate)
    return min(max(target, min(low, high)), max(low, high))


@njit(cache=True)
def law_output(code, p, surface, band, ratio, v_s, stroke, rate):
    """Output of law ``code`` with gains ``p``: a current (A) or a force request (N)."""
    if code == SKYHOOK:
        return p[0] if v_s * rate >= 0.0 else 0.0
    if code == FUZZY:
        return fuzzy_request(surface, band, p[0], p[1], p[2], p[3], v_s, stroke, rate)
    if code == BAND_SKYHOOK:
        return band_request(band, p[0], p[1], p[2], ratio, v_s, stroke, rate)
    return 0.0
