# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Bouc-Wen model of the MR damper with current-dependent parameters.

The paper's Eq. (1), in its own units (stroke x in mm, rate in mm/s)::

    F  = c0 x' + k0 (x - x0) + alpha z
    z' = -gamma |x'| z |z|^(n-1) - beta x' |z|^n + A x'

Sign convention: the stroke is the extension x_b - x_w and F is the force that
resists extension, so F x' > 0 on average (the damper dissipates).

The z equation is rate independent (dz/dx does not depend on x'), and for a
fixed sign of the stroke increment and of z it is linear in z when n = 1.
:func:`z_update` integrates it exactly over a stroke increment in that case
and, for n != 1, freezes |z|^(n-1) at the start of the increment. That
exponential update is unconditionally stable, where explicit RK4 at 1 ms
diverges above ~77 mm/s (docs/architecture.md, section 6).

The constant ``-k0 x0`` is the gas-spring preload. In the vehicle it is
carried statically (it only shifts the equilibrium), so :meth:`BoucWenDamper.force`
leaves it out unless ``include_preload`` is set, as a test bench would measure it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .params import DamperParams, load_damper, ParameterError

__all__ = ['M_PER_MM', 'BoucWenCoefficients', 'BoucWenDamper', 'z_update', 'BAND_FIELDS',
           'HYSTERESIS_RATE_SCALE_M_PER_S', 'band_force']

#: Metres per millimetre: the paper's parameters are in mm.
M_PER_MM = 1e-3
#: Floor on |z| when raising it to n - 1, so z = 0 stays a regular point.
_Z_FLOOR = 1e-12
#: The entries of :meth:`BoucWenDamper.quasi_static_band`, in order.
BAND_FIELDS = ('c0_N_s_per_m@0A', 'k0_N_per_m@0A', 'hysteretic_N@0A',
               'c0_N_s_per_m@Imax', 'k0_N_per_m@Imax', 'hysteretic_N@Imax')
#: Stroke rate (m/s) over which the control laws let the quasi-static hysteretic force
#: change sign (a tanh), so a force request has no jump at a reversal.
HYSTERESIS_RATE_SCALE_M_PER_S = 0.005


@dataclass(frozen=True)
class BoucWenCoefficients:
    """
    Bouc-Wen coefficients at given currents, in SI where the name says so.

    Every field is an array broadcast to the shape of the current.
    """

    c0_N_s_per_m: NDArray[np.float64]
    k0_N_per_m: NDArray[np.float64]
    preload_N: NDArray[np.float64]
    alpha_N: NDArray[np.float64]
    A_per_mm: NDArray[np.float64]
    beta_per_mm: NDArray[np.float64]
    gamma_per_mm: NDArray[np.float64]
    n: NDArray[np.float64]

    @property
    def z_saturation(self) -> NDArray[np.float64]:
        """|z| reached under steady motion in one direction, (A / (gamma + beta))^(1/n)."""
        return (self.A_per_mm / (self.gamma_per_mm + self.beta_per_mm)) ** (1.0 / self.n)


def z_update(z: ArrayLike, stroke_increment_m: ArrayLike, coeffs: BoucWenCoefficients
             ) -> NDArray[np.float64]:
    """
    Advance the hysteretic variable over a stroke increment.

    Parameters
    ----------
    z : array_like, shape (...)
        Hysteretic variable at the start of the increment (dimensionless).
    stroke_increment_m : array_like, shape (...)
        Change of stroke over the step (m), taken as monotone within the step.
    coeffs : BoucWenCoefficients
        Coefficients broadcastable to ``z``.

    Returns
    -------
    ndarray
        z at the end of the increment. Exact for n = 1; for n != 1 the factor
        |z|^(n-1) is frozen at the mean |z| of a first exact pass (one
        predictor-corrector pass). That keeps the update unconditionally
        stable; for the paper's n = 1.0013 it is within 5e-5 of a fine ODE
        solve in steady cycling and within 2e-3 on a long first step from
        z = 0 (up to (n - 1) ln 2 z_sat), which the tests record.

    """
    z = np.asarray(z, dtype=float)
    increment = np.asarray(stroke_increment_m, dtype=float)
    du = np.abs(increment) / M_PER_MM  # mm travelled
    s = np.where(increment >= 0.0, 1.0, -1.0)
    exponent = coeffs.n - 1.0
    if not np.any(exponent):
        return _z_exact(z, du, s, coeffs.gamma_per_mm, coeffs.beta_per_mm, coeffs.A_per_mm)
    factor = np.maximum(np.abs(z), _Z_FLOOR) ** exponent
    predicted = _z_exact(z, du, s, coeffs.gamma_per_mm * factor, coeffs.beta_per_mm * factor,
                         coeffs.A_per_mm)
    factor = np.maximum(0.5 * (np.abs(z) + np.abs(predicted)), _Z_FLOOR) ** exponent
    return _z_exact(z, du, s, coeffs.gamma_per_mm * factor, coeffs.beta_per_mm * factor,
                    coeffs.A_per_mm)


def _z_exact(z: NDArray[np.float64], du: NDArray[np.float64], s: NDArray[np.float64],
             gamma: ArrayLike, beta: ArrayLike, amplitude: ArrayLike) -> NDArray[np.float64]:
    """
    Exact solution of dz/du = s A - gamma z - s beta |z| over du >= 0 (n = 1).

    On a piece where sign z is fixed the equation is linear,
    z -> z_inf + (z - z_inf) exp(-lambda du); a z moving against its own
    sign crosses zero once and continues on the other piece.
    """
    # z = 0 takes the sign of the motion: it leaves zero on the loading branch (gamma + beta).
    sign_z = np.where(z > 0.0, 1.0, np.where(z < 0.0, -1.0, s))
    crossing = (sign_z != s) & (z != 0.0)
    lam_now = gamma + s * beta * sign_z
    z_inf_now = s * amplitude / lam_now
    lam_after = gamma + beta  # once z has the sign of the motion
    z_inf_after = s * amplitude / lam_after
    with np.errstate(divide='ignore', invalid='ignore'):
        ratio = np.where(crossing, z_inf_now / (z_inf_now - z), 1.0)
        u_zero = np.where(crossing, -np.log(np.clip(ratio, 1e-300, 1.0)) / lam_now, np.inf)
    first_leg = np.minimum(du, u_zero)
    # z + (z_inf - z)(1 - e^-x) keeps precision when lambda du is tiny (n > 1 near z = 0).
    z_mid = z - (z_inf_now - z) * np.expm1(-lam_now * first_leg)
    rest = du - first_leg
    z_mid = np.where(crossing & (rest > 0.0), 0.0, z_mid)
    lam_rest = np.where(crossing, lam_after, lam_now)
    z_inf_rest = np.where(crossing, z_inf_after, z_inf_now)
    return np.where(rest > 0.0, z_mid - (z_inf_rest - z_mid) * np.expm1(-lam_rest * rest),
                    z_mid)


class BoucWenDamper:
    """
    Bouc-Wen MR damper, vectorised over any array shape.

    ================  =========================================  ======
    quantity          meaning                                    unit
    ================  =========================================  ======
    stroke            extension x_b - x_w (from static position)  m
    stroke rate       d(stroke)/dt                                m/s
    current           coil current, clamped to [0, I_max]        A
    z                 Bouc-Wen hysteretic variable               --
    force             force resisting extension                  N
    ================  =========================================  ======

    Parameters
    ----------
    params : DamperParams, optional
        Parameter set (default: the paper's Table 2).

    """

    def __init__(self, params: DamperParams | None = None) -> None:
        self.params = load_damper() if params is None else params
        self._band: NDArray[np.float64] | None = None
        if self.params.model != 'bouc_wen':
            # ParameterError: the plant node reports it as a bad damper file, one line.
            raise ParameterError(f'BoucWenDamper needs a bouc_wen parameter set, got model '
                                 f'{self.params.model!r}; the compiled plant takes bouc_wen '
                                 f'only (SpencerQuarterCar, mr_damper_plant.spencer_car, '
                                 f'takes spencer)')

    @property
    def current_max_A(self) -> float:
        return self.params.current_max_A

    def clamp_current(self, current: ArrayLike) -> NDArray[np.float64]:
        """Clamp to [0, I_max]; NaN becomes 0 A (the fail-safe, least damping)."""
        current = np.asarray(current, dtype=float)
        return np.clip(np.nan_to_num(current, nan=0.0), 0.0, self.params.current_max_A)

    def coefficients(self, current: ArrayLike) -> BoucWenCoefficients:
        """Evaluate every current law at ``current`` (A, clamped to [0, I_max])."""
        i = self.clamp_current(current)
        p = self.params
        k0 = np.polyval(p.k0_N_per_mm, i)
        return BoucWenCoefficients(
            c0_N_s_per_m=np.polyval(p.c0_N_s_per_mm, i) / M_PER_MM,
            k0_N_per_m=k0 / M_PER_MM,
            preload_N=-k0 * np.polyval(p.x0_mm, i),
            alpha_N=np.polyval(p.alpha_N, i),
            A_per_mm=np.polyval(p.A, i),
            beta_per_mm=np.polyval(p.beta, i),
            gamma_per_mm=np.polyval(p.gamma, i),
            n=np.polyval(p.n, i),
        )

    @staticmethod
    def force(stroke_m: ArrayLike, stroke_rate_m_per_s: ArrayLike, z: ArrayLike,
              coeffs: BoucWenCoefficients, include_preload: bool = False
              ) -> NDArray[np.float64]:
        """Return the damper force in N resisting extension; the preload only if asked."""
        force = (coeffs.c0_N_s_per_m * np.asarray(stroke_rate_m_per_s)
                 + coeffs.k0_N_per_m * np.asarray(stroke_m) + coeffs.alpha_N * np.asarray(z))
        return force + coeffs.preload_N if include_preload else force

    def simulate(self, stroke_m: ArrayLike, stroke_rate_m_per_s: ArrayLike, current: ArrayLike,
                 z0: ArrayLike = 0.0, include_preload: bool = False
                 ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """
        Force and z along a prescribed stroke history (a bench test).

        Parameters
        ----------
        stroke_m, stroke_rate_m_per_s, current : array_like, shape (..., n_samples)
            Sampled stroke (m), stroke rate (m/s) and current (A); time is the last axis.
        z0 : array_like, shape (...)
            Initial hysteretic variable.
        include_preload : bool
            Add the gas-spring preload ``-k0 x0`` to the force (default False).

        Returns
        -------
        force_N, z : ndarray, shape (..., n_samples)

        """
        stroke = np.asarray(stroke_m, dtype=float)
        rate = np.broadcast_to(np.asarray(stroke_rate_m_per_s, dtype=float), stroke.shape)
        current = np.broadcast_to(np.asarray(current, dtype=float), stroke.shape)
        z = np.empty_like(stroke)
        z_now = np.broadcast_to(np.asarray(z0, dtype=float), stroke.shape[:-1]).copy()
        z[..., 0] = z_now
        coeffs_all = self.coefficients(current)
        for k in range(1, stroke.shape[-1]):
            coeffs_k = _take(coeffs_all, k)
            z_now = z_update(z_now, stroke[..., k] - stroke[..., k - 1], coeffs_k)
            z[..., k] = z_now
        force = self.force(stroke, rate, z, coeffs_all, include_preload)
        return force, z

    def force_after_step(self, stroke_m: ArrayLike, stroke_rate_m_per_s: ArrayLike,
                         z: ArrayLike, current: ArrayLike, dt_s: float) -> NDArray[np.float64]:
        """
        Force one step ahead if ``current`` is held and the stroke rate stays the same.

        Used to invert the damper numerically and to bound what it can give now.
        """
        coeffs = self.coefficients(current)
        rate = np.asarray(stroke_rate_m_per_s, dtype=float)
        increment = rate * dt_s
        z_next = z_update(z, increment, coeffs)
        return self.force(np.asarray(stroke_m) + increment, rate, z_next, coeffs)

    def quasi_static_band(self) -> NDArray[np.float64]:
        """
        Return the damper's quasi-static force band: its settled force law at 0 A and at I_max.

        ``F(I) = c0(I) rate + k0(I) stroke + alpha(I) z_sat(I) h(rate)`` where the
        hysteretic variable has saturated in the direction of motion
        (``h = sign(rate)``, or a smoothed sign). This is the one definition of
        the band; the control laws, the inverse model's band rules (stored with
        its weights) and the fused loop all take it from here.

        Returns
        -------
        ndarray, shape (6,)
            :data:`BAND_FIELDS`: c0 (N s/m), k0 (N/m) and the saturated
            hysteretic force alpha z_sat (N) at 0 A, then the same at I_max.

        """
        if self._band is None:  # the laws ask every step; the parameters are immutable
            c = self.coefficients(np.array([0.0, self.current_max_A]))
            hysteretic = c.alpha_N * c.z_saturation
            self._band = np.array([c.c0_N_s_per_m[0], c.k0_N_per_m[0], hysteretic[0],
                                   c.c0_N_s_per_m[1], c.k0_N_per_m[1], hysteretic[1]])
            self._band.setflags(write=False)
        return self._band

    def quasi_static_force(self, at_max: bool, stroke_m: ArrayLike,
                           stroke_rate_m_per_s: ArrayLike,
                           rate_scale_m_per_s: float = HYSTERESIS_RATE_SCALE_M_PER_S
                           ) -> NDArray[np.float64]:
        """
        Quasi-static force (N) at 0 A (``at_max`` False) or at I_max, from the band.

        The hysteretic part follows ``tanh(rate / rate_scale_m_per_s)`` (a sharp
        sign for a scale of 0).
        """
        return band_force(self.quasi_static_band(), at_max, stroke_m, stroke_rate_m_per_s,
                          rate_scale_m_per_s)

    def force_bounds(self, stroke_m: ArrayLike, stroke_rate_m_per_s: ArrayLike, z: ArrayLike,
                     dt_s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Return the forces (N) at 0 A and I_max one step ahead: the band the damper can give."""
        low = self.force_after_step(stroke_m, stroke_rate_m_per_s, z, 0.0, dt_s)
        high = self.force_after_step(stroke_m, stroke_rate_m_per_s, z, self.current_max_A, dt_s)
        return low, high

    def invert(self, force_request_N: ArrayLike, stroke_m: ArrayLike,
               stroke_rate_m_per_s: ArrayLike, z: ArrayLike, dt_s: float,
               n_grid: int = 41) -> NDArray[np.float64]:
        """
        Numerical inverse: the current (A) whose one-step-ahead force is nearest the request.

        Evaluates the forward model on a grid of currents and interpolates
        linearly between the two grid points that bracket the request, so the
        answer is clamped to [0, I_max]. A reference for the neural inverse.
        """
        request = np.asarray(force_request_N, dtype=float)
        shape = np.broadcast_shapes(request.shape, np.shape(stroke_m),
                                    np.shape(stroke_rate_m_per_s), np.shape(z))
        grid = np.linspace(0.0, self.current_max_A, n_grid)
        currents = grid.reshape((n_grid,) + (1,) * len(shape))
        forces = self.force_after_step(stroke_m, stroke_rate_m_per_s, z, currents, dt_s)
        forces = np.broadcast_to(forces, (n_grid,) + shape)
        # Orient so that force grows with current (it falls for negative stroke rates).
        direction = np.where(forces[-1] >= forces[0], 1.0, -1.0)
        oriented = forces * direction
        target = np.broadcast_to(request, shape) * direction
        above = oriented >= target
        idx = np.clip(np.argmax(above, axis=0), 1, n_grid - 1)
        none_above = ~np.any(above, axis=0)
        f_lo = np.take_along_axis(oriented, (idx - 1)[None], axis=0)[0]
        f_hi = np.take_along_axis(oriented, idx[None], axis=0)[0]
        with np.errstate(divide='ignore', invalid='ignore'):
            frac = np.clip(np.where(f_hi > f_lo, (target - f_lo) / (f_hi - f_lo), 0.0), 0.0, 1.0)
        current = grid[idx - 1] + frac * (grid[idx] - grid[idx - 1])
        current = np.where(none_above, self.current_max_A, current)
        current = np.where(target <= oriented[0], 0.0, current)
        return self.clamp_current(current)


def band_force(band: ArrayLike, at_max: bool, stroke_m: ArrayLike,
               stroke_rate_m_per_s: ArrayLike,
               rate_scale_m_per_s: float = HYSTERESIS_RATE_SCALE_M_PER_S) -> NDArray[np.float64]:
    """
    Quasi-static force (N) of a (6,) band (:data:`BAND_FIELDS`) at 0 A or at I_max.

    ``c0 rate + k0 stroke + hysteretic h(rate)``, h = ``tanh(rate / rate_scale_m_per_s)``
    (a sharp sign for a scale of 0); the one formula of the band, for either family.
    """
    band = np.asarray(band, dtype=float)
    c0, k0, hysteretic = band[3:6] if at_max else band[:3]
    rate = np.asarray(stroke_rate_m_per_s, dtype=float)
    shape = np.sign(rate) if rate_scale_m_per_s == 0 else np.tanh(rate / rate_scale_m_per_s)
    return c0 * rate + k0 * np.asarray(stroke_m, dtype=float) + hysteretic * shape


def _take(coeffs: BoucWenCoefficients, k: int) -> BoucWenCoefficients:
    """Coefficients at time index k of the last axis (or all of them if constant)."""
    def pick(a: NDArray[np.float64]) -> NDArray[np.float64]:
        return a[..., k] if np.ndim(a) > 0 else a
    return BoucWenCoefficients(*(pick(getattr(coeffs, f)) for f in coeffs.__dataclass_fields__))
