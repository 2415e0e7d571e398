"""Compiled closed loop for the optimiser and the study (numba).

:func:`run_batch` runs many (law parameters, road) pairs through the same
loop as :func:`~mr_suspension_control.simulate.simulate_closed_loop` -- the
plant kernels of :mod:`mr_damper_plant.kernels`, the control laws of
:mod:`.controllers` and the Elman inverse of :mod:`mr_inverse_model.runtime`
written out as scalar code -- and returns RMS figures instead of time
histories. The NumPy path stays the reference; a test holds the two equal.

Skipping scikit-fuzzy per step is what makes the grey wolf search possible:
the fuzzy law reads the compiled surface of :mod:`.fuzzy` here too.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from mr_damper_plant import kernels
from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import QuarterCarParams

from .fuzzy import FuzzySurface, default_surface
from .law_kernels import band_request, band_vector, fuzzy_request

__all__ = ['LAW_CODES', 'LoopModel', 'run_batch', 'evaluate']

#: Law codes of the kernel and the parameters each takes, in order.
LAW_CODES = {
    'passive': (0, ()),
    'skyhook': (1, ('on_current_A',)),
    'fuzzy': (2, ('K_a', 'K_v', 'K_u', 'skyhook_damping_N_s_per_m')),
    'ours': (3, ('skyhook_damping_N_s_per_m', 'groundhook_damping_N_s_per_m')),
}
#: Figures returned per run: RMS body acceleration, deflection, tyre load; mean current.
FIGURES = ('rms_body_accel', 'rms_deflection', 'rms_tire_load', 'mean_current_A')


@njit(cache=True, parallel=True)
def run_batch(code, params, roads, settle, car, table, current_max, dt, band, surface,
              inv_w_in, inv_w_ctx, inv_b_h, inv_w_out, inv_b_out, inv_in_offset, inv_in_scale,
              inv_out_offset, inv_out_scale, inv_gate, inv_band):
    """Closed-loop runs of one law; run b uses ``params[b]`` on ``roads[b]``.

    Parameters
    ----------
    code : int
        Law code (:data:`LAW_CODES`).
    params : ndarray, shape (batch, n_params)
    roads : ndarray, shape (batch, n_samples)
    settle : int
        Samples dropped at the start of every figure.
    car, table, current_max, dt : the plant (see :mod:`mr_damper_plant.kernels`).
    band : ndarray, shape (7,)
        c0, k0, alpha z_sat at 0 A, the same at I_max, then the rate scale (m/s).
    surface : ndarray, shape (G, G)
        Fuzzy surface values.
    inv_* : the Elman inverse (see :func:`_elman_current`).

    Returns
    -------
    ndarray, shape (batch, 4)
        The :data:`FIGURES` of each run.
    """
    batch, n_samples = roads.shape
    out = np.zeros((batch, 4))
    hidden = inv_w_in.shape[0]
    ratio = car[4]
    for b in prange(batch):
        state = np.zeros((6, 1))
        state[0, 0] = roads[b, 0]
        state[2, 0] = roads[b, 0]
        h = np.zeros(hidden)
        h_new = np.zeros(hidden)
        acc2 = 0.0
        dfl2 = 0.0
        tire2 = 0.0
        cur = 0.0
        count = 0
        for k in range(n_samples):
            stroke, rate, force, body_acc, tire = kernels.measure_one(state, 0, roads[b, k],
                                                                      car, table)
            v_s = state[1, 0]
            if k >= settle:
                deflection = state[0, 0] - state[2, 0]
                acc2 += body_acc * body_acc
                dfl2 += deflection * deflection
                tire2 += tire * tire
                count += 1
            if code == 0:
                current = 0.0
            elif code == 1:
                current = params[b, 0] if v_s * rate >= 0.0 else 0.0
            else:
                if code == 2:
                    request = fuzzy_request(surface, band, params[b, 0], params[b, 1],
                                            params[b, 2], params[b, 3], v_s, stroke, rate)
                else:
                    request = band_request(band, params[b, 0], params[b, 1], ratio, v_s,
                                           stroke, rate)
                current = _elman_current(h, h_new, stroke, rate, request, inv_w_in, inv_w_ctx,
                                         inv_b_h, inv_w_out, inv_b_out, inv_in_offset,
                                         inv_in_scale, inv_out_offset, inv_out_scale,
                                         inv_gate, inv_band, current_max)
            if k >= settle:
                cur += current
            if k + 1 < n_samples:
                kernels.step_one(state, 0, current, roads[b, k], roads[b, k + 1], car, table,
                                 current_max, dt)
        out[b, 0] = math.sqrt(acc2 / count)
        out[b, 1] = math.sqrt(dfl2 / count)
        out[b, 2] = math.sqrt(tire2 / count)
        out[b, 3] = cur / count
    return out


@njit(cache=True)
def _elman_current(h, h_new, stroke, rate, request, w_in, w_ctx, b_h, w_out, b_out, in_offset,
                   in_scale, out_offset, out_scale, gate, inv_band, current_max):
    """One Elman step: h <- sigmoid(W_in u + W_ctx h + b), I = W_out h + b_out, clamped.

    Inputs are normalised as (u - offset) / scale and the output denormalised
    as y scale + offset, then clamped. With ``gate`` set, a request that does
    not dissipate or lies below the 0 A force gives 0 A and one at or beyond
    the I_max force gives I_max; ``inv_band`` holds viscous, stiffness and
    friction coefficients at 0 A then at I_max.
    """
    u0 = (stroke - in_offset[0]) / in_scale[0]
    u1 = (rate - in_offset[1]) / in_scale[1]
    u2 = (request - in_offset[2]) / in_scale[2]
    hidden = w_in.shape[0]
    for i in range(hidden):
        acc = b_h[i] + w_in[i, 0] * u0 + w_in[i, 1] * u1 + w_in[i, 2] * u2
        for j in range(hidden):
            acc += w_ctx[i, j] * h[j]
        h_new[i] = 1.0 / (1.0 + math.exp(-acc))
    y = b_out
    for i in range(hidden):
        h[i] = h_new[i]
        y += w_out[i] * h[i]
    current = y * out_scale + out_offset
    if not (current >= 0.0):  # also catches NaN
        current = 0.0
    elif current > current_max:
        current = current_max
    if gate:
        # The runtime's quasi-static band rules (mr_inverse_model.runtime), in the frame
        # where the stroke rate is positive and the force grows with the current.
        s = 1.0 if rate > 0.0 else (-1.0 if rate < 0.0 else 0.0)
        work = s * request
        speed = s * rate
        spring = s * stroke
        if work <= 0.0 or work <= inv_band[0] * speed + inv_band[1] * spring + inv_band[2]:
            current = 0.0
        elif work >= inv_band[3] * speed + inv_band[4] * spring + inv_band[5]:
            current = current_max
    return current


@dataclass
class LoopModel:
    """Everything :func:`run_batch` needs but the law: plant, surface and inverse arrays."""

    car_params: QuarterCarParams
    damper: BoucWenDamper
    inverse_arrays: tuple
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
        """Figures (batch, 4) of ``law`` with ``params[b]`` on ``roads[b]``."""
        code, names = LAW_CODES[law]
        roads = np.ascontiguousarray(np.atleast_2d(roads), dtype=float)
        params = np.ascontiguousarray(np.atleast_2d(params), dtype=float)
        if params.shape[1] == 0:
            params = np.zeros((roads.shape[0], 1))
        if params.shape[0] != roads.shape[0]:
            raise ValueError(f'params has {params.shape[0]} rows for {roads.shape[0]} roads')
        settle = int(round(settle_s / self.dt_s))
        return run_batch(code, params, roads, settle, self._car, self._table,
                         float(self.damper.current_max_A), self.dt_s, self._band,
                         np.ascontiguousarray(self.surface.values), *self.inverse_arrays)


def evaluate(model: LoopModel, law: str, candidates: np.ndarray, roads: np.ndarray,
             settle_s: float = 0.0) -> np.ndarray:
    """Figures averaged over roads for each candidate: shape (n_candidates, 4).

    Every candidate runs on every road (the same roads for all), all in one batch.
    """
    candidates = np.atleast_2d(np.asarray(candidates, dtype=float))
    roads = np.atleast_2d(roads)
    n_c, n_r = candidates.shape[0], roads.shape[0]
    params = np.repeat(candidates, n_r, axis=0)
    tiled = np.tile(roads, (n_c, 1))
    figures = model.run(law, params, tiled, settle_s)
    return figures.reshape(n_c, n_r, -1).mean(axis=1)



def inverse_arrays(inverse) -> tuple:
    """The arrays of an Elman runtime in the order :func:`run_batch` takes them."""
    return (np.ascontiguousarray(inverse.w_in, dtype=float),
            np.ascontiguousarray(inverse.w_ctx, dtype=float),
            np.ascontiguousarray(inverse.b_h, dtype=float),
            np.ascontiguousarray(np.ravel(inverse.w_out), dtype=float),
            float(np.ravel(inverse.b_out)[0]),
            np.ascontiguousarray(inverse.in_offset, dtype=float),
            np.ascontiguousarray(inverse.in_scale, dtype=float),
            float(inverse.out_offset), float(inverse.out_scale), bool(inverse.gate),
            _inverse_band(inverse))


def _inverse_band(inverse) -> np.ndarray:
    band = getattr(inverse, 'force_band', None)
    if band is None:
        return np.zeros(6)
    c = band.coefficients
    return np.array([c.viscous_N_s_per_m[0], c.stiffness_N_per_m[0], c.friction_N[0],
                     c.viscous_N_s_per_m[1], c.stiffness_N_per_m[1], c.friction_N[1]])
