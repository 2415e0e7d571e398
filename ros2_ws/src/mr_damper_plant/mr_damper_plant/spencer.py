# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Modified ("Spencer") Bouc-Wen MR damper, its numba twin, the driver lag, and dispatch.

Spencer, Dyke, Sain and Carlson (1997), "Phenomenological model of a
magnetorheological damper": a Bouc-Wen element in parallel with a dashpot c0
and a spring k0, all in series with an internal dashpot c1, the whole in
parallel with the accumulator spring k1. In the paper's units (x, y in mm)::

    F  = c1 y' + k1 (x - x0)
    y' = (alpha z + c0 x' + k0 (x - y)) / (c0 + c1)
    z' = -gamma |w'| z |z|^(n-1) - beta w' |z|^n + A w',     w = x - y

c1 gives the roll-off of the force at low velocity that Eq. (1) of the paper
lacks. Every coefficient is a polynomial in the effective command u (the
:class:`~mr_damper_plant.params.DamperParams` fields, ``c1_N_s_per_mm`` and
``k1_N_per_mm`` added); Spencer's own laws are linear in u for alpha, c0
and c1. The command reaches u through the first-order driver/coil lag
``u' = eta (command - u)`` (:func:`driver_lag`), eta = ``lag_rate_per_s``.

Discrete update (one sample, the same in :meth:`SpencerDamper.simulate`
and the compiled :func:`spencer_step`)
-----------------------------------------------------------------------
From sample k-1 to k with the coefficients at u_k and stroke increment dx::

    (c0 + c1 + dt (k0 + alpha D)) dw = c1 dx - dt (alpha z + k0 w)
    z <- z_update(z, dw)  (the plant's exact update),   w <- w + dw

with D = dz/dw at the start of the step (>= 0). This is the linearly
implicit Euler step of the w equation: the coupling alpha D / (c0 + c1) can
reach 1e4 1/s in the pre-yield region, which an explicit step at kHz rates
would not survive. The force at sample k uses the algebraic y' of the model
with the measured (or simulated) rate x'_k.

:func:`damper_for` returns the damper object a parameter set describes
(``model`` field), so the bench and the identification dispatch on the YAML.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

from numba import njit
import numpy as np
from numpy.typing import ArrayLike, NDArray

from .damper import (band_force, BoucWenCoefficients, BoucWenDamper,
                     HYSTERESIS_RATE_SCALE_M_PER_S, M_PER_MM, z_update)
from .kernels import z_step
from .params import DamperParams

__all__ = ['SpencerCoefficients', 'SpencerDamper', 'spencer_update', 'spencer_step', 'spencer_run',
           'driver_lag', 'driver_lag_reference', 'damper_for', 'simulate_record_force',
           'quasi_static_force', 'quasi_static_band', 'bouc_wen_z']


@dataclass(frozen=True)
class SpencerCoefficients:
    """
    Spencer-model coefficients at given commands, in the paper's units (mm, N).

    Every field is an array broadcast to the shape of the command.
    """

    c0_N_s_per_mm: NDArray[np.float64]
    c1_N_s_per_mm: NDArray[np.float64]
    k0_N_per_mm: NDArray[np.float64]
    k1_N_per_mm: NDArray[np.float64]
    x0_mm: NDArray[np.float64]
    alpha_N: NDArray[np.float64]
    A_per_mm: NDArray[np.float64]
    beta_per_mm: NDArray[np.float64]
    gamma_per_mm: NDArray[np.float64]
    n: NDArray[np.float64]
    tanh_force_N: NDArray[np.float64] | float = 0.0
    tanh_velocity_m_per_s: float = 0.0

    @property
    def preload_N(self) -> NDArray[np.float64]:
        """Return the accumulator's preload -k1 x0 (N)."""
        return -self.k1_N_per_mm * self.x0_mm


class SpencerDamper:
    """
    Modified Bouc-Wen damper (Spencer et al. 1997), vectorised over a batch.

    ==========  ============================================  ======
    quantity    meaning                                       unit
    ==========  ============================================  ======
    stroke      extension x (from static position)            m
    command     effective command u, clamped to [0, u_max]    A or V
    z           Bouc-Wen hysteretic variable                  --
    w           x - y, stretch of the Bouc-Wen/k0/c0 element  mm
    force       force resisting extension                     N
    ==========  ============================================  ======
    """

    def __init__(self, params: DamperParams) -> None:
        if params.model != 'spencer':
            raise ValueError(f"SpencerDamper needs model 'spencer', got {params.model!r}")
        self.params = params

    @property
    def current_max_A(self) -> float:
        """Largest command, in the command's unit (the name is the plant's)."""
        return self.params.current_max_A

    def clamp_current(self, command: ArrayLike) -> NDArray[np.float64]:
        """Clamp to [0, u_max]; NaN becomes 0 (the fail-safe, least damping)."""
        command = np.asarray(command, dtype=float)
        return np.clip(np.nan_to_num(command, nan=0.0), 0.0, self.params.current_max_A)

    def coefficients(self, command: ArrayLike) -> SpencerCoefficients:
        """Every law at ``command`` (clamped to [0, u_max])."""
        u = self.clamp_current(command)
        p = self.params
        return SpencerCoefficients(*(np.polyval(getattr(p, name), u) for name in (
            'c0_N_s_per_mm', 'c1_N_s_per_mm', 'k0_N_per_mm', 'k1_N_per_mm', 'x0_mm', 'alpha_N',
            'A', 'beta', 'gamma', 'n', 'tanh_force_N')), p.tanh_velocity_m_per_s)

    def simulate(self, stroke_m: ArrayLike, stroke_rate_m_per_s: ArrayLike, command: ArrayLike,
                 dt_s: float, z0: ArrayLike = 0.0, w0_mm: ArrayLike = 0.0,
                 include_preload: bool = False
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """
        Force, z and w along a prescribed stroke history (a bench test); NumPy reference.

        Parameters
        ----------
        stroke_m, stroke_rate_m_per_s, command : array_like, shape (..., n_samples)
            Stroke (m), its rate (m/s) and the effective command u; time is the last axis.
        dt_s : float
            Sample period (s).
        z0, w0_mm : array_like, shape (...)
            Initial hysteretic variable and element stretch (mm).
        include_preload : bool
            Add the accumulator preload ``-k1 x0`` to the force (default False).

        Returns
        -------
        force_N, z, w_mm : ndarray, shape (..., n_samples)

        """
        x = np.asarray(stroke_m, dtype=float) / M_PER_MM
        rate = np.broadcast_to(np.asarray(stroke_rate_m_per_s, dtype=float), x.shape) / M_PER_MM
        c = self.coefficients(np.broadcast_to(np.asarray(command, dtype=float), x.shape))
        c = SpencerCoefficients(*(np.broadcast_to(getattr(c, f), x.shape)
                                  for f in _ARRAY_FIELDS), c.tanh_velocity_m_per_s)
        z = np.empty_like(x)
        w = np.empty_like(x)
        z_now = np.broadcast_to(np.asarray(z0, dtype=float), x.shape[:-1]).copy()
        w_now = np.broadcast_to(np.asarray(w0_mm, dtype=float), x.shape[:-1]).copy()
        z[..., 0], w[..., 0] = z_now, w_now
        for k in range(1, x.shape[-1]):
            at = (Ellipsis, k)
            z_now, w_now = spencer_update(z_now, w_now, x[at] - x[..., k - 1], dt_s,
                                          _take(c, at))
            z[at], w[at] = z_now, w_now
        force = self.force(x * M_PER_MM, rate * M_PER_MM, z, w, c, include_preload)
        return force, z, w

    @staticmethod
    def force(stroke_m: ArrayLike, stroke_rate_m_per_s: ArrayLike, z: ArrayLike,
              w_mm: ArrayLike, coeffs: SpencerCoefficients, include_preload: bool = False
              ) -> NDArray[np.float64]:
        """
        F = c1 y' + k1 x + F_t tanh(x' / v_t) (+ the preload -k1 x0), y' algebraic.

        The tanh element (``tanh_force_N``, ``tanh_velocity_m_per_s``) is absent when
        v_t = 0. The bench's load-cell offset is not in it (see :func:`simulate_record_force`).
        """
        x = np.asarray(stroke_m, dtype=float) / M_PER_MM
        rate = np.asarray(stroke_rate_m_per_s, dtype=float) / M_PER_MM
        c = coeffs
        y_rate = (c.alpha_N * np.asarray(z) + c.c0_N_s_per_mm * rate
                  + c.k0_N_per_mm * np.asarray(w_mm)) / (c.c0_N_s_per_mm + c.c1_N_s_per_mm)
        force = c.c1_N_s_per_mm * y_rate + c.k1_N_per_mm * x
        if c.tanh_velocity_m_per_s > 0:
            force = force + c.tanh_force_N * np.tanh(rate * M_PER_MM / c.tanh_velocity_m_per_s)
        return force + c.preload_N if include_preload else force

    def quasi_static_band(self) -> NDArray[np.float64]:
        """
        Return the band of the laws (:data:`~mr_damper_plant.damper.BAND_FIELDS`, shape (6,)).

        The post-yield quasi-static force of :func:`quasi_static_force` in the
        Bouc-Wen band's form ``c rate + k stroke + F_h h(rate)``: with the slow k0
        spring neglected, c = c0 c1 / (c0 + c1), k = k1 and F_h = c1 alpha z_sat /
        (c0 + c1) + F_t (the tanh element at its plateau), at command 0 and at
        u_max. Below the yield rate the laws' tanh (5 mm/s) stands in for the
        pre-yield roll-off. SI units (N s/m, N/m, N).
        """
        if getattr(self, '_band', None) is None:
            c = self.coefficients(np.array([0.0, self.current_max_A]))
            z_sat = (c.A_per_mm / (c.gamma_per_mm + c.beta_per_mm)) ** (1.0 / c.n)
            total = c.c0_N_s_per_mm + c.c1_N_s_per_mm
            viscous = c.c0_N_s_per_mm * c.c1_N_s_per_mm / total / M_PER_MM
            hysteretic = (c.c1_N_s_per_mm * c.alpha_N * z_sat / total
                          + np.broadcast_to(c.tanh_force_N, (2,)))
            stiffness = np.broadcast_to(c.k1_N_per_mm, (2,)) / M_PER_MM
            band = np.array([viscous[0], stiffness[0], hysteretic[0],
                             viscous[1], stiffness[1], hysteretic[1]])
            band.setflags(write=False)
            self._band = band
        return self._band

    def quasi_static_force(self, at_max: bool, stroke_m: ArrayLike,
                           stroke_rate_m_per_s: ArrayLike,
                           rate_scale_m_per_s: float = HYSTERESIS_RATE_SCALE_M_PER_S
                           ) -> NDArray[np.float64]:
        """Quasi-static force (N) of the laws' band at 0 or u_max (as ``BoucWenDamper``'s)."""
        return band_force(self.quasi_static_band(), at_max, stroke_m, stroke_rate_m_per_s,
                          rate_scale_m_per_s)

    def invert(self, force_request_N: ArrayLike, stroke_m: ArrayLike,
               stroke_rate_m_per_s: ArrayLike, z: ArrayLike, dt_s: float,
               n_grid: int = 41) -> NDArray[np.float64]:
        """
        Return the command whose quasi-static force is nearest a request (stroke, tanh in).

        Not a one-step-ahead inverse (the element stretch w is not a measured
        state): ``z`` and ``dt_s`` are taken for the Bouc-Wen signature and not
        used. It chooses the commands of law-driven training runs, whose labels
        are the plant's own (command, force) pairs whatever chose them. Linear
        interpolation on ``n_grid`` commands, clamped to [0, u_max].
        """
        request = np.asarray(force_request_N, dtype=float)
        rate = np.asarray(stroke_rate_m_per_s, dtype=float)
        shape = np.broadcast_shapes(request.shape, rate.shape, np.shape(stroke_m))
        grid = np.linspace(0.0, self.current_max_A, n_grid)
        column = grid.reshape((n_grid,) + (1,) * rate.ndim)
        p = self.params
        forces = (quasi_static_force(p, rate[None], column)
                  + np.polyval(p.k1_N_per_mm, column) * np.asarray(stroke_m) / M_PER_MM)
        if p.tanh_velocity_m_per_s > 0:
            forces = forces + np.polyval(p.tanh_force_N, column) * np.tanh(
                rate / p.tanh_velocity_m_per_s)
        forces = np.broadcast_to(forces, (n_grid,) + shape)
        direction = np.where(forces[-1] >= forces[0], 1.0, -1.0)
        oriented = forces * direction
        target = np.broadcast_to(request, shape) * direction
        # The quasi-static force is monotone in the command: interpolate on the grid.
        idx = np.clip(np.sum(oriented < target, axis=0), 1, n_grid - 1)
        f_lo = np.take_along_axis(oriented, (idx - 1)[None], axis=0)[0]
        f_hi = np.take_along_axis(oriented, idx[None], axis=0)[0]
        with np.errstate(divide='ignore', invalid='ignore'):
            frac = np.clip(np.where(f_hi > f_lo, (target - f_lo) / (f_hi - f_lo), 0.0), 0.0, 1.0)
        return self.clamp_current(grid[idx - 1] + frac * (grid[idx] - grid[idx - 1]))


#: Fields of SpencerCoefficients that are arrays over the command (the last one is a scalar).
_ARRAY_FIELDS = ('c0_N_s_per_mm', 'c1_N_s_per_mm', 'k0_N_per_mm', 'k1_N_per_mm', 'x0_mm',
                 'alpha_N', 'A_per_mm', 'beta_per_mm', 'gamma_per_mm', 'n', 'tanh_force_N')


def _take(c: SpencerCoefficients, at) -> SpencerCoefficients:
    return SpencerCoefficients(*(np.asarray(getattr(c, f))[at] if np.ndim(getattr(c, f))
                                 else getattr(c, f) for f in _ARRAY_FIELDS),
                               c.tanh_velocity_m_per_s)


def spencer_update(z: ArrayLike, w_mm: ArrayLike, dx_mm: ArrayLike, dt_s: float,
                   c: SpencerCoefficients) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """
    One step of (z, w) over a stroke increment ``dx_mm`` (mm) lasting ``dt_s``, vectorised.

    The linearly implicit step of the module docstring; coefficients broadcast to ``z``.
    """
    z = np.asarray(z, dtype=float)
    w_mm = np.asarray(w_mm, dtype=float)
    pred = c.c1_N_s_per_mm * np.asarray(dx_mm) - dt_s * (c.alpha_N * z + c.k0_N_per_mm * w_mm)
    s = np.where(pred >= 0.0, 1.0, -1.0)
    absz = np.abs(z)
    slope = np.maximum(c.A_per_mm - c.gamma_per_mm * s * z * absz ** (c.n - 1.0)
                       - c.beta_per_mm * absz ** c.n, 0.0)
    dw = pred / (c.c0_N_s_per_mm + c.c1_N_s_per_mm
                 + dt_s * (c.k0_N_per_mm + c.alpha_N * slope))
    bw = BoucWenCoefficients(c0_N_s_per_m=0.0, k0_N_per_m=0.0, preload_N=0.0, alpha_N=0.0,
                             A_per_mm=c.A_per_mm, beta_per_mm=c.beta_per_mm,
                             gamma_per_mm=c.gamma_per_mm, n=c.n)
    return z_update(z, dw * M_PER_MM, bw), w_mm + dw


@njit(cache=True, inline='always')
def spencer_step(z, w, dx_mm, dt, c0, c1, k0, alpha, amplitude, beta, gamma, n):
    """Scalar twin of one step of :meth:`SpencerDamper.simulate`: returns (z, w)."""
    pred = c1 * dx_mm - dt * (alpha * z + k0 * w)
    s = 1.0 if pred >= 0.0 else -1.0
    absz = abs(z)
    slope = amplitude - gamma * s * z * absz ** (n - 1.0) - beta * absz ** n
    if slope < 0.0:
        slope = 0.0
    dw = pred / (c0 + c1 + dt * (k0 + alpha * slope))
    return z_step(z, dw * M_PER_MM, gamma, beta, amplitude, n), w + dw


@njit(cache=True)
def spencer_run(x_mm, dt, starts, c0, c1, k0, alpha, amplitude, beta, gamma, n, z0, w0,
                z_out, w_out):  # pragma: no cover - numba
    """
    Compute z and w along segments of a record; per-sample coefficient arrays (N,).

    ``starts`` (n_seg + 1,) delimits the segments; each starts from (z0, w0).
    """
    for seg in range(starts.size - 1):
        z = z0
        w = w0
        z_out[starts[seg]] = z
        w_out[starts[seg]] = w
        for k in range(starts[seg] + 1, starts[seg + 1]):
            z, w = spencer_step(z, w, x_mm[k] - x_mm[k - 1], dt, c0[k], c1[k], k0[k], alpha[k],
                                amplitude[k], beta[k], gamma[k], n[k])
            z_out[k] = z
            w_out[k] = w


@njit(cache=True)
def _lag_loop(command, decay, fall_decay, out):  # pragma: no cover - numba
    u = command[0]
    out[0] = u
    for k in range(1, command.size):
        u = command[k] + (u - command[k]) * (fall_decay if command[k] < u else decay)
        out[k] = u


def driver_lag(command: ArrayLike, dt_s: float, rate_per_s: float,
               fall_rate_per_s: float = 0.0) -> NDArray[np.float64]:
    """
    Effective command through the first-order driver/coil lag, shape of ``command``.

    ``command`` has shape (..., n_samples), time last. u_k = v_k + (u_{k-1} - v_k)
    exp(-eta dt): the exact response to a command held over each sample, the
    plant's coil lag (``QuarterCar``). Each row is taken to start in steady state
    (u_0 = v_0). ``rate_per_s`` = 0 or inf: no lag. ``fall_rate_per_s`` > 0 is
    the rate while the command is below u (a driver that lets the coil current
    decay more slowly than it drives it up); 0: the same rate both ways.
    """
    command = np.asarray(command, dtype=float)
    if not rate_per_s > 0 or math.isinf(rate_per_s) or command.size == 0:
        return command.copy()
    rows = np.ascontiguousarray(command.reshape(-1, command.shape[-1]))
    out = np.empty_like(rows)
    decay = math.exp(-rate_per_s * dt_s)
    fall = math.exp(-fall_rate_per_s * dt_s) if fall_rate_per_s > 0 else decay
    for i in range(rows.shape[0]):  # the compiled loop takes 1-D arrays only
        _lag_loop(rows[i], decay, fall, out[i])
    return out.reshape(command.shape)


def driver_lag_reference(command: ArrayLike, dt_s: float, rate_per_s: float
                         ) -> NDArray[np.float64]:
    """Vectorised twin of :func:`driver_lag` with one rate (a linear recursive filter)."""
    from scipy.signal import lfilter  # heavy optional import: only the reference needs it
    command = np.asarray(command, dtype=float)
    if not rate_per_s > 0:
        return command.copy()
    a = math.exp(-rate_per_s * dt_s)
    zi = a * command[..., :1]
    return lfilter([1.0 - a], [1.0, -a], command, axis=-1, zi=zi)[0]


def quasi_static_force(params: DamperParams, stroke_rate_m_per_s: ArrayLike,
                       command: ArrayLike) -> NDArray[np.float64]:
    """
    Force (N) at a steady stroke rate with the hysteresis saturated, either family.

    Stiffness and preload terms left out (they depend on the stroke, not the rate).
    ``bouc_wen``: c0 x' + alpha z_sat sign(x'). ``spencer``: with z saturated and
    the slow k0 spring neglected, the element slides at
    w' = (c1 x' - alpha z_sat sign w') / (c0 + c1) once |c1 x'| > alpha z_sat,
    giving c1 (c0 x' + alpha z_sat sign x') / (c0 + c1); below that the element
    holds (w' = 0) and the force is c1 x' (the pre-yield roll-off). Continuous
    at the yield rate.
    """
    rate = np.asarray(stroke_rate_m_per_s, dtype=float) / M_PER_MM
    sign = np.sign(rate)
    damper = damper_for(params)
    if isinstance(damper, SpencerDamper):
        c = damper.coefficients(command)
        z_sat = (c.A_per_mm / (c.gamma_per_mm + c.beta_per_mm)) ** (1.0 / c.n)
        hyst = c.alpha_N * z_sat
        post = c.c1_N_s_per_mm * (c.c0_N_s_per_mm * rate + hyst * sign) / (
            c.c0_N_s_per_mm + c.c1_N_s_per_mm)
        return np.where(np.abs(c.c1_N_s_per_mm * rate) <= hyst, c.c1_N_s_per_mm * rate, post)
    c = damper.coefficients(command)
    return c.c0_N_s_per_m * rate * M_PER_MM + c.alpha_N * c.z_saturation * sign


def quasi_static_band(params: DamperParams, stroke_rate_m_per_s: ArrayLike
                      ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Quasi-static forces (N) at command 0 and at the maximum: the band the damper spans."""
    return (quasi_static_force(params, stroke_rate_m_per_s, 0.0),
            quasi_static_force(params, stroke_rate_m_per_s, params.current_max_A))


def damper_for(params: DamperParams) -> BoucWenDamper | SpencerDamper:
    """Return the damper object of ``params.model``."""
    return SpencerDamper(params) if params.model == 'spencer' else BoucWenDamper(params)


def simulate_record_force(params: DamperParams, time_s: ArrayLike, stroke_m: ArrayLike,
                          stroke_rate_m_per_s: ArrayLike, command: ArrayLike,
                          z0: float = 0.0, w0_mm: float = 0.0, apply_lag: bool = True
                          ) -> NDArray[np.float64]:
    """
    Force (N, preload included) of either family along one record, compiled loops.

    The command goes through the damper's driver lag (``lag_rate_per_s``,
    ``lag_fall_rate_per_s``) unless ``apply_lag`` is False, then is clamped to
    [0, u_max]; the record is sampled uniformly (the median step is used). The
    force is what the bench's load cell reads: preload and ``force_offset_N`` in.
    """
    time_s = np.asarray(time_s, dtype=float)
    x_mm = np.ascontiguousarray(stroke_m, dtype=float) / M_PER_MM
    rate = np.asarray(stroke_rate_m_per_s, dtype=float) / M_PER_MM
    dt = float(np.median(np.diff(time_s)))
    u = np.asarray(command, dtype=float)
    u = (driver_lag(np.clip(u, 0.0, None), dt, params.lag_rate_per_s,
                    params.lag_fall_rate_per_s) if apply_lag else u)
    damper = damper_for(params)
    u = damper.clamp_current(u)
    starts = np.array([0, x_mm.size], dtype=np.int64)
    z = np.empty_like(x_mm)
    if isinstance(damper, SpencerDamper):
        c = damper.coefficients(u)
        full = [np.ascontiguousarray(np.broadcast_to(getattr(c, f), u.shape), dtype=float)
                for f in ('c0_N_s_per_mm', 'c1_N_s_per_mm', 'k0_N_per_mm', 'alpha_N',
                          'A_per_mm', 'beta_per_mm', 'gamma_per_mm', 'n')]
        w = np.empty_like(x_mm)
        spencer_run(x_mm, dt, starts, *full, float(z0), float(w0_mm), z, w)
        force = damper.force(x_mm * M_PER_MM, rate * M_PER_MM, z, w, c, include_preload=True)
        return force + params.force_offset_N
    # the compiled z loop with a per-sample A(u)
    c = damper.coefficients(u)
    full = [np.ascontiguousarray(np.broadcast_to(getattr(c, f), u.shape), dtype=float)
            for f in ('A_per_mm', 'beta_per_mm', 'gamma_per_mm', 'n')]
    bouc_wen_z(x_mm * M_PER_MM, starts, *full, float(z0), z)
    force = damper.force(x_mm * M_PER_MM, rate * M_PER_MM, z, c, include_preload=True)
    return force + params.force_offset_N


@njit(cache=False)
def bouc_wen_z(disp_m, starts, amplitude, beta, gamma, n, z0, z_out):  # pragma: no cover
    """Compute z of Eq. (1) along segments, per-sample coefficients (N,), each segment from z0."""
    for seg in range(starts.size - 1):
        z = z0
        z_out[starts[seg]] = z
        for k in range(starts[seg] + 1, starts[seg + 1]):
            z = z_step(z, disp_m[k] - disp_m[k - 1], gamma[k], beta[k], amplitude[k], n[k])
            z_out[k] = z
