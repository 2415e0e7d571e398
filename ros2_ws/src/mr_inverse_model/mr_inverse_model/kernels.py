# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Compiled one-sample twin of the inverse run time: the Elman step and the band decision.

This is the one place where the inverse's per-sample arithmetic is written
as scalar code. The ROS inverse node (through :class:`~.runtime.NetworkInverse`)
and the fused closed loop of ``mr_suspension_control.sim.fast_loop`` both call
:func:`network_current`; the vectorised NumPy reference is
:func:`~.runtime.elman_step` with :meth:`~.runtime.QuasiStaticForceBand.decide`,
and a test holds the two equal.

Arrays (:class:`NetworkArrays`, the paper's form, Eqs 2-5)::

    u   = clip((input - in_offset) / in_scale)      input = (stroke m, rate m/s, request N)
    h'  = sigmoid(w_in u + w_ctx h + b_h)           w_ctx = 0 for the BP network
    raw = (w_out h' + b_out) out_scale + out_offset
    I   = clip(raw, 0, current_max), then the band rules if ``gate``

Band vector (7,): c0 (N s/m), k0 (N/m) and hysteretic force (N) at 0 A, the
same at I_max (the damper's
:meth:`~mr_damper_plant.damper.BoucWenDamper.quasi_static_band`, stored with
the weights), then the rate scale (m/s) of the hysteretic sign (0: sharp).
"""
from __future__ import annotations

import math
from typing import NamedTuple

from numba import njit
import numpy as np

__all__ = ['NetworkArrays', 'band_decision', 'network_current', 'pack', 'network_current_packed',
           'BAND_NETWORK', 'BAND_ZERO', 'BAND_MAX', 'NOT_FINITE', 'BAND_EDGE_TOLERANCE_N']

#: :func:`band_decision` results (and :func:`network_current`'s decision codes).
BAND_NETWORK, BAND_ZERO, BAND_MAX = 0, 1, 2
#: :func:`network_current`: a non-finite input, answered with 0 A (context kept).
NOT_FINITE = 3
#: Requests within this much (N) of a band edge count as on the edge (rounding of a law that
#: clips its request to the band must not decide between 0 A and the network's answer).
BAND_EDGE_TOLERANCE_N = 1e-6


class NetworkArrays(NamedTuple):
    """What :func:`network_current` reads (see the module docstring)."""

    w_in: np.ndarray        #: (H, 3)
    w_ctx: np.ndarray       #: (H, H), zeros for BP
    b_h: np.ndarray         #: (H,)
    w_out: np.ndarray       #: (H,)
    b_out: float
    in_offset: np.ndarray   #: (3,)
    in_scale: np.ndarray    #: (3,)
    in_low: np.ndarray      #: (3,) clip bounds of the raw inputs (overflow guard)
    in_high: np.ndarray     #: (3,)
    out_offset: float       #: A
    out_scale: float        #: A
    current_max: float      #: A
    gate: bool              #: apply the band rules
    band: np.ndarray        #: (7,)


@njit(cache=True)
def band_decision(band, stroke, rate, request):
    """
    Band rule for one request: 1 -> 0 A, 2 -> I_max, 0 -> the network decides.

    In the frame where the stroke rate is positive the force grows with the
    current: a request that does not dissipate (including rate 0) or lies at
    or below the 0 A force gets 0 A; one at or beyond the I_max force gets I_max
    ("at": within :data:`BAND_EDGE_TOLERANCE_N`).
    """
    s = 1.0 if rate > 0.0 else (-1.0 if rate < 0.0 else 0.0)
    work = s * request
    if work <= 0.0:
        return BAND_ZERO
    speed = s * rate
    spring = s * stroke
    shape = 1.0 if band[6] == 0.0 else math.tanh(speed / band[6])
    if work <= band[0] * speed + band[1] * spring + band[2] * shape + BAND_EDGE_TOLERANCE_N:
        return BAND_ZERO
    if work >= band[3] * speed + band[4] * spring + band[5] * shape - BAND_EDGE_TOLERANCE_N:
        return BAND_MAX
    return BAND_NETWORK


@njit(cache=True)
def network_current(a, h, h_new, stroke, rate, request):
    """
    One step of the network for one damper: (current A, raw output A, decision).

    ``h`` (H,) is the context, updated in place (left alone for a non-finite
    input, which gets 0 A); ``h_new`` (H,) is scratch. Decision: 0 network,
    1 band -> 0 A, 2 band -> I_max, 3 not finite.
    """
    if not (math.isfinite(stroke) and math.isfinite(rate) and math.isfinite(request)):
        return 0.0, 0.0, NOT_FINITE
    x = min(max(stroke, a.in_low[0]), a.in_high[0])
    v = min(max(rate, a.in_low[1]), a.in_high[1])
    f = min(max(request, a.in_low[2]), a.in_high[2])
    u0 = (x - a.in_offset[0]) / a.in_scale[0]
    u1 = (v - a.in_offset[1]) / a.in_scale[1]
    u2 = (f - a.in_offset[2]) / a.in_scale[2]
    hidden = a.w_in.shape[0]
    for i in range(hidden):
        acc = a.b_h[i] + a.w_in[i, 0] * u0 + a.w_in[i, 1] * u1 + a.w_in[i, 2] * u2
        for j in range(hidden):
            acc += a.w_ctx[i, j] * h[j]
        # sigmoid via tanh: no overflow for large |acc|
        h_new[i] = 0.5 * (1.0 + math.tanh(0.5 * acc))
    y = a.b_out
    for i in range(hidden):
        h[i] = h_new[i]
        y += a.w_out[i] * h[i]
    raw = y * a.out_scale + a.out_offset
    if not (raw >= 0.0):  # also catches NaN
        current = 0.0
    elif raw > a.current_max:
        current = a.current_max
    else:
        current = raw
    decision = BAND_NETWORK
    if a.gate:
        decision = band_decision(a.band, x, v, f)
        if decision == BAND_ZERO:
            current = 0.0
        elif decision == BAND_MAX:
            current = a.current_max
    return current, raw, decision


def pack(a: NetworkArrays) -> np.ndarray:
    """
    Lay ``a`` out in one float64 vector, for :func:`network_current_packed`.

    Layout: H, then w_in (H x 3, row-major), w_ctx (H x H), b_h, w_out, b_out, in_offset,
    in_scale, in_low, in_high, out_offset, out_scale, current_max, gate (1.0 or 0.0), band
    (7). Why: numba checks the type of each argument at every call, and for a tuple of
    nine arrays that check costs about 3 us; for one vector it costs a tenth of that.
    """
    hidden = a.w_in.shape[0]
    parts = [[float(hidden)], a.w_in.ravel(), a.w_ctx.ravel(), a.b_h, a.w_out, [a.b_out],
             a.in_offset, a.in_scale, a.in_low, a.in_high,
             [a.out_offset, a.out_scale, a.current_max, 1.0 if a.gate else 0.0], a.band]
    return np.ascontiguousarray(np.concatenate([np.asarray(x, dtype=np.float64).ravel()
                                                for x in parts]))


@njit(cache=True)
def _unpack(p):
    hidden = int(p[0])
    o = 1
    w_in = p[o:o + 3 * hidden].reshape((hidden, 3))
    o += 3 * hidden
    w_ctx = p[o:o + hidden * hidden].reshape((hidden, hidden))
    o += hidden * hidden
    b_h = p[o:o + hidden]
    o += hidden
    w_out = p[o:o + hidden]
    o += hidden
    b_out = p[o]
    o += 1
    in_offset, in_scale = p[o:o + 3], p[o + 3:o + 6]
    in_low, in_high = p[o + 6:o + 9], p[o + 9:o + 12]
    o += 12
    return NetworkArrays(w_in, w_ctx, b_h, w_out, b_out, in_offset, in_scale, in_low, in_high,
                         p[o], p[o + 1], p[o + 2], p[o + 3] != 0.0, p[o + 4:o + 11])


@njit(cache=True)
def network_current_packed(p, h, h_new, stroke, rate, request):
    """:func:`network_current` on the vector of :func:`pack` (the same arithmetic)."""
    return network_current(_unpack(p), h, h_new, stroke, rate, request)
