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

State model (``model``, empty for none): :meth:`~.state_model.StateModel.vector`
of a Spencer damper. :func:`inverse_current` runs the network, then, where
the weights carry a state model, :func:`state_model_current`, the compiled
twin of :func:`~.state_model.state_model_step` (the command at the damper's
reconstructed (z, w), the network's answer the fallback). With an empty
model :func:`inverse_current` is :func:`network_current`, to the bit.
"""
from __future__ import annotations

import math
from typing import NamedTuple

from mr_damper_plant.spencer_kernels import spencer_force_after
from numba import njit
import numpy as np

from .state_model import (MODEL_NEAREST, MODEL_SOLVED, MODEL_TIE, ROOT_ITERATIONS,
                          ROOT_TOLERANCE_N)

__all__ = ['NetworkArrays', 'band_decision', 'network_current', 'pack', 'network_current_packed',
           'BAND_NETWORK', 'BAND_ZERO', 'BAND_MAX', 'NOT_FINITE', 'BAND_EDGE_TOLERANCE_N',
           'MODEL', 'state_model_current', 'inverse_current', 'inverse_current_packed',
           'NO_MODEL', 'state_model_rows']

#: :func:`band_decision` results (and :func:`network_current`'s decision codes).
BAND_NETWORK, BAND_ZERO, BAND_MAX = 0, 1, 2
#: :func:`network_current`: a non-finite input, answered with 0 A (context kept).
NOT_FINITE = 3
#: :func:`inverse_current`: the state model's root (or its nearest grid command inside the range).
MODEL = 4
#: The ``model`` of weights without a state model.
NO_MODEL = np.zeros(0)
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
    model: np.ndarray = NO_MODEL  #: state model vector (empty: none)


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
    (7), then the state model (the rest, empty for none). Why: numba checks the type of each
    argument at every call, and for a tuple of
    nine arrays that check costs about 3 us; for one vector it costs a tenth of that.
    """
    hidden = a.w_in.shape[0]
    parts = [[float(hidden)], a.w_in.ravel(), a.w_ctx.ravel(), a.b_h, a.w_out, [a.b_out],
             a.in_offset, a.in_scale, a.in_low, a.in_high,
             [a.out_offset, a.out_scale, a.current_max, 1.0 if a.gate else 0.0], a.band,
             a.model]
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
                         p[o], p[o + 1], p[o + 2], p[o + 3] != 0.0, p[o + 4:o + 11], p[o + 11:])


@njit(cache=True)
def network_current_packed(p, h, h_new, stroke, rate, request):
    """:func:`network_current` on the vector of :func:`pack` (the same arithmetic)."""
    return network_current(_unpack(p), h, h_new, stroke, rate, request)


@njit(cache=True)
def _model_force(m, table, u, s, dx_mm, stroke, rate):
    return spencer_force_after(table, m[1], u, s[0], s[1], dx_mm, m[0], stroke, rate)


@njit(cache=True)
def state_model_current(m, s, stroke, rate, request, fallback):
    """
    Compiled twin of :func:`~.state_model.state_model_step` for one damper: (command, how).

    ``m`` is :meth:`~.state_model.StateModel.vector`, ``s`` (3,) the state (z, w mm,
    previous stroke m), advanced in place; ``how`` 0 solved, 1 tie (``fallback``), 2 nearest.
    """
    u_max = m[2]
    grid = int(m[3])
    width = int(m[5])
    table = m[6:6 + 11 * width].reshape((11, width))
    dx = (stroke - s[2]) / 1e-3
    g_prev = 0.0
    low = math.inf
    high = -math.inf
    found = -1
    best = 0.0
    best_g = math.inf
    for i in range(grid):
        level = u_max * i / (grid - 1)
        g = _model_force(m, table, level, s, dx, stroke, rate)[0] - request
        f = g + request
        low = min(low, f)
        high = max(high, f)
        if abs(g) < best_g:
            best_g = abs(g)
            best = level
        if i > 0 and found < 0 and g_prev * g <= 0.0:
            found = i - 1
        g_prev = g
    how = MODEL_SOLVED
    if high - low < m[4]:
        how = MODEL_TIE
        command = fallback
    elif found < 0:
        how = MODEL_NEAREST
        command = best
    else:
        a = u_max * found / (grid - 1)
        b = u_max * (found + 1) / (grid - 1)
        ga = _model_force(m, table, a, s, dx, stroke, rate)[0] - request
        gb = _model_force(m, table, b, s, dx, stroke, rate)[0] - request
        sign = 1.0 if gb >= ga else -1.0
        ha = sign * ga
        hb = sign * gb
        command = a if ha == 0.0 else b
        if ha != 0.0 and hb != 0.0:
            side = 0
            for _ in range(ROOT_ITERATIONS):
                c = (a * hb - b * ha) / (hb - ha)
                hc = sign * (_model_force(m, table, c, s, dx, stroke, rate)[0] - request)
                if hc > 0.0:
                    b, hb = c, hc
                    if side == -1:
                        ha *= 0.5
                    side = -1
                else:
                    a, ha = c, hc
                    if side == 1:
                        hb *= 0.5
                    side = 1
                command = c
                if abs(hc) <= ROOT_TOLERANCE_N or b - a <= 0.0:
                    break
    command = min(max(command, 0.0), u_max)
    _, z, w = _model_force(m, table, command, s, dx, stroke, rate)
    s[0] = z
    s[1] = w
    s[2] = stroke
    return command, how


@njit(cache=True)
def inverse_current(a, h, h_new, s, stroke, rate, request):
    """
    Run the network (:func:`network_current`), then the state model if ``a.model`` has one.

    ``s`` (3,) is the state model's state (unused without a model). Returns (current, raw
    network output, decision): the network's where the model has none, a non-finite input
    or a tie; else the model's command with :data:`MODEL`, or :data:`BAND_ZERO` /
    :data:`BAND_MAX` where the request lies beyond the damper's force at 0 / at the maximum.
    """
    current, raw, code = network_current(a, h, h_new, stroke, rate, request)
    if a.model.size == 0 or code == NOT_FINITE:
        return current, raw, code
    command, how = state_model_current(a.model, s, stroke, rate, request, current)
    if how == MODEL_TIE:
        return current, raw, code
    code = MODEL
    if how == MODEL_NEAREST:
        if command == 0.0:
            code = BAND_ZERO
        elif command == a.model[2]:
            code = BAND_MAX
    return command, raw, code


@njit(cache=True)
def inverse_current_packed(p, h, h_new, s, stroke, rate, request):
    """:func:`inverse_current` on the vector of :func:`pack` (the same arithmetic)."""
    return inverse_current(_unpack(p), h, h_new, s, stroke, rate, request)


@njit(cache=True)
def state_model_rows(m, states, stroke, rate, request, fallback, command, how):
    """:func:`state_model_current` on every row of ``states`` (rows, 3), outputs in place."""
    for r in range(states.shape[0]):
        command[r], how[r] = state_model_current(m, states[r], stroke[r], rate[r], request[r],
                                                 fallback[r])
