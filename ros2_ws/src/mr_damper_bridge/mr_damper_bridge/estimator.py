# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
State estimation of one corner from its sensors, pure NumPy.

On a vehicle nothing measures the body velocity, the stroke rate or the
damper force the laws read. :class:`CornerEstimator` gets them from the body
and wheel accelerometers, the stroke sensor and the current applied:

* a **Kalman filter on the quarter car** (covariance propagated from a prior in
  which the accelerometer biases are unknown; the steady-state gain, computed once
  by structured doubling, is what it converges to):
  states d = x_b - x_w (m), e = x_w - x_r (m), v_b, v_w (m/s), a damper-force
  correction dF (N, first-order Gauss-Markov), the two accelerometer biases
  (m/s^2) and the stroke sensor's offset (m) (random walks; without the
  offset state a mounting offset of 0.1 mm reads as a spring force and the
  body velocity drifts). The low-frequency (common-mode) body velocity is only
  weakly observable from these sensors, so a pseudo-measurement v_b = 0 with a
  standard deviation of 0.3 m/s per sample holds it (0.3 was chosen on road
  seeds 21-24, which no test or benchmark uses). The road velocity is white
  noise of the ISO 8608 class's intensity (w = 2 makes it white):
  q = 2 pi^2 n0^2 G_d(n0) V.
  The modelled damper force F (the force of the damper's own family at the
  estimated stroke and stroke rate and the applied command: Bouc-Wen,
  :mod:`mr_damper_plant.damper`, carrying z; or Spencer,
  :mod:`mr_damper_plant.spencer`, carrying z and the internal stretch w) is the
  filter's input; the accelerometers measure (-k_s d - r(F + dF))/m_b + b_b and
  (k_s d + r(F + dF) - k_t e)/m_w + b_w, the stroke sensor r d + b_s.
* the **damper force** F + dF,
* the **dynamic tyre load** -(m_b a_b + m_w a_w) from the bias-corrected
  accelerations (Newton on both masses: k_t (x_w - x_r) = -(m_b a_b + m_w a_w)).

:class:`HighPassIntegrator` is the plain alternative (integrate the
accelerations, high-pass the result) the Kalman filter is measured against.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import NamedTuple

from mr_damper_plant import kernels
from mr_damper_plant.damper import BoucWenDamper, M_PER_MM
from mr_damper_plant.params import QuarterCarParams
from mr_damper_plant.spencer import spencer_update, SpencerDamper
from mr_damper_plant.spencer_kernels import spencer_table
import numpy as np

from .estimator_kernel import update_step, update_step_spencer

__all__ = ['Estimate', 'EstimatorConfig', 'CornerEstimator', 'HighPassIntegrator',
           'road_velocity_intensity', 'expm']

#: ISO 8608 reference spatial frequency (cycles/m).
N0 = 0.1


class Estimate(NamedTuple):
    """What the bridge publishes of one sample (SI units)."""

    body_velocity: float       #: m/s, up positive
    stroke: float              #: m
    stroke_rate: float         #: m/s
    damper_force: float        #: N, resisting extension
    body_acceleration: float   #: m/s^2, bias-corrected measurement
    wheel_acceleration: float  #: m/s^2, bias-corrected measurement
    tire_load: float           #: N


def road_velocity_intensity(gd_n0_m3: float, speed_m_per_s: float) -> float:
    """Intensity (m^2/s) of the white road velocity of an ISO 8608 road with w = 2."""
    return 2.0 * math.pi ** 2 * N0 ** 2 * gd_n0_m3 * speed_m_per_s


def expm(a: np.ndarray) -> np.ndarray:
    """Matrix exponential by scaling and squaring of a Taylor series (small dense matrices)."""
    norm = float(np.max(np.sum(np.abs(a), axis=1)))
    squarings = max(0, int(math.ceil(math.log2(norm / 0.25)))) if norm > 0.25 else 0
    scaled = a / (2.0 ** squarings)
    out = np.eye(a.shape[0])
    term = np.eye(a.shape[0])
    for k in range(1, 20):
        term = term @ scaled / k
        out = out + term
    for _ in range(squarings):
        out = out @ out
    return out


@dataclass(frozen=True)
class EstimatorConfig:
    """Noise model of the filter (SI; standard deviations per sample unless said)."""

    road_gd_n0_m3: float = 256e-6         #: ISO 8608 class C
    speed_m_per_s: float = 20.0
    body_accel_std: float = 0.02
    wheel_accel_std: float = 0.15
    stroke_std: float = 2e-5
    lsb: tuple[float, float, float] = (0.0095768066, 0.0766144531, 3.662109375e-5)
    force_error_std_N: float = 30.0       #: stationary std of dF
    force_error_tau_s: float = 0.02       #: its correlation time
    bias_walk: tuple[float, float] = (1e-3, 1e-3)   #: m/s^2 per sqrt(s)
    #: Prior standard deviations of the accelerometer biases (m/s^2), larger than the parts'.
    bias_prior_std: tuple[float, float] = (0.05, 0.3)
    stroke_offset_prior_std_m: float = 1e-3
    stroke_offset_walk: float = 1e-6      #: m per sqrt(s)
    #: Standard deviation (m/s, per sample) of the pseudo-measurement v_b = 0 that keeps
    #: the weakly observable low-frequency body velocity from drifting (0 = off).
    body_velocity_anchor_std: float = 0.3
    coil_time_constant_s: float = 0.0


class CornerEstimator:
    """
    Kalman filter + damper force + tyre load of one corner (see the module).

    Parameters
    ----------
    car : QuarterCarParams
    damper : BoucWenDamper or SpencerDamper
        The damper model; its family picks the force model (and the states carried).
    dt_s : float
        Sample period (s).
    config : EstimatorConfig
        Its ``coil_time_constant_s`` = 0 takes the damper file's driver lag
        (``lag_rate_per_s``, for a Spencer damper ``lag_fall_rate_per_s`` too), as
        the plant does (:class:`~mr_damper_plant.quarter_car.QuarterCar`).

    """

    N_STATES = 8

    def __init__(self, car: QuarterCarParams, damper: BoucWenDamper | SpencerDamper,
                 dt_s: float,
                 config: EstimatorConfig | None = None) -> None:
        self.car = car
        self.damper = damper
        self.dt_s = float(dt_s)
        self.cfg = cfg = config or EstimatorConfig()
        ks, kt = car.spring_stiffness_N_per_m, car.tire_stiffness_N_per_m
        mb, mw, r = car.sprung_mass_kg, car.unsprung_mass_kg, car.installation_ratio
        self.mb, self.mw, self.r = mb, mw, r
        n = self.N_STATES
        a = np.zeros((n, n))
        a[0, 2], a[0, 3] = 1.0, -1.0
        a[1, 3] = 1.0
        a[2, 0], a[2, 4] = -ks / mb, -r / mb
        a[3, 0], a[3, 1], a[3, 4] = ks / mw, -kt / mw, r / mw
        a[4, 4] = -1.0 / cfg.force_error_tau_s
        b = np.zeros(n)
        b[2], b[3] = -r / mb, r / mw
        g = np.zeros((n, 5))
        g[1, 0] = -1.0   # road velocity
        g[4, 1] = 1.0    # dF driving noise
        g[5, 2] = g[6, 3] = g[7, 4] = 1.0
        qc = np.diag([road_velocity_intensity(cfg.road_gd_n0_m3, cfg.speed_m_per_s),
                      2.0 * cfg.force_error_std_N ** 2 / cfg.force_error_tau_s,
                      cfg.bias_walk[0] ** 2, cfg.bias_walk[1] ** 2,
                      cfg.stroke_offset_walk ** 2])
        dt = self.dt_s
        # Van Loan: the exact discretisation of the state, the input and the process noise.
        big = np.zeros((2 * n, 2 * n))
        big[:n, :n] = -a
        big[:n, n:] = g @ qc @ g.T
        big[n:, n:] = a.T
        vl = expm(big * dt)
        self.phi = vl[n:, n:].T
        qd = self.phi @ vl[:n, n:]
        self.qd = 0.5 * (qd + qd.T)
        aug = np.zeros((n + 1, n + 1))
        aug[:n, :n] = a
        aug[:n, n] = b
        self.gamma = expm(aug * dt)[:n, n]
        anchor = cfg.body_velocity_anchor_std > 0
        h = np.zeros((4 if anchor else 3, n))
        h[0, 0], h[0, 4], h[0, 5] = -ks / mb, -r / mb, 1.0
        h[1, 0], h[1, 1], h[1, 4], h[1, 6] = ks / mw, -kt / mw, r / mw, 1.0
        h[2, 0], h[2, 7] = r, 1.0
        stds = (cfg.body_accel_std, cfg.wheel_accel_std, cfg.stroke_std)
        variances = [s ** 2 + q ** 2 / 12.0 for s, q in zip(stds, cfg.lsb)]
        self.d = np.array([-r / mb, r / mw, 0.0])
        if anchor:
            h[3, 2] = 1.0
            variances.append(cfg.body_velocity_anchor_std ** 2)
            self.d = np.append(self.d, 0.0)
        self.h = h
        self.rm = np.diag(variances)
        self.gain, self.p_steady = self._steady_gain()
        p0 = self.p_steady.copy()
        p0[5, 5] += cfg.bias_prior_std[0] ** 2
        p0[6, 6] += cfg.bias_prior_std[1] ** 2
        p0[7, 7] += cfg.stroke_offset_prior_std_m ** 2
        self._p0 = p0
        self._coeffs: dict[float, tuple[float, ...]] = {}
        self.spencer = isinstance(damper, SpencerDamper)
        self._table = (spencer_table(damper.params) if self.spencer
                       else kernels.damper_table(damper.params))
        self._tanh_velocity = float(damper.params.tanh_velocity_m_per_s)
        self._y = np.zeros(self.h.shape[0])  # the compiled step's measurement vector
        self._current_max = float(damper.current_max_A)
        self._lag, self._fall_lag = self._lag_factors(damper, cfg.coil_time_constant_s, dt)
        self.reset()

    def _lag_factors(self, damper, coil_time_constant_s: float, dt: float
                     ) -> tuple[float, float]:
        """Per-sample decay of the coil lag, rising and falling (0: none), as the plant's."""
        rate = float(getattr(damper.params, 'lag_rate_per_s', 0.0))
        if coil_time_constant_s > 0.0:
            lag = math.exp(-dt / coil_time_constant_s)
        elif rate > 0.0:  # the damper file's driver lag, as the plant takes it
            lag = (float(np.exp(-dt * rate)) if self.spencer
                   else float(np.exp(-dt / (1.0 / rate))))
        else:
            return 0.0, 0.0
        fall = float(damper.params.lag_fall_rate_per_s)
        if self.spencer and fall > 0.0 and coil_time_constant_s <= 0.0:
            return lag, float(np.exp(-dt * fall))
        return lag, lag

    def _steady_gain(self) -> tuple[np.ndarray, np.ndarray]:
        """Steady-state gain from the filter's Riccati equation (structured doubling)."""
        a = self.phi.T
        g = self.h.T @ np.linalg.solve(self.rm, self.h)
        q = self.qd.copy()
        eye = np.eye(self.N_STATES)
        for _ in range(100):
            w = np.linalg.inv(eye + g @ q)
            a_next = a @ w @ a
            g = g + a @ w @ g @ a.T
            q_next = q + a.T @ q @ w @ a
            done = np.max(np.abs(q_next - q)) <= 1e-14 * max(1e-300, np.max(np.abs(q_next)))
            a, q = a_next, 0.5 * (q_next + q_next.T)
            if done:
                break
        prior = q
        gain = prior @ self.h.T @ np.linalg.inv(self.h @ prior @ self.h.T + self.rm)
        return gain, prior

    def reset(self) -> None:
        """At rest at static equilibrium, z = 0, no bias known."""
        self.x = np.zeros(self.N_STATES)
        # z, stroke (m), rate (m/s), force (N), w (mm, Spencer): the kernel's memory
        self._mem = np.zeros(5)
        self.current = 0.0
        self.started = False
        self.p = self._p0.copy()

    # The latest estimate's Bouc-Wen state, kept in the compiled step's memory array.
    @property
    def z(self) -> float:
        """Hysteretic variable of the Bouc-Wen model in the latest estimate."""
        return float(self._mem[0])

    @z.setter
    def z(self, value: float) -> None:
        self._mem[0] = value

    @property
    def stroke(self) -> float:
        """Latest estimate of the damper travel (m)."""
        return float(self._mem[1])

    @stroke.setter
    def stroke(self, value: float) -> None:
        self._mem[1] = value

    @property
    def rate(self) -> float:
        """Latest estimate of the damper's travel speed (m/s)."""
        return float(self._mem[2])

    @rate.setter
    def rate(self, value: float) -> None:
        self._mem[2] = value

    @property
    def w(self) -> float:
        """Return the internal stretch x - y (mm) of a Spencer damper's estimate (else 0)."""
        return float(self._mem[4])

    @w.setter
    def w(self, value: float) -> None:
        self._mem[4] = value

    @property
    def force(self) -> float:
        """Latest modelled damper output (N), without the correction dF."""
        return float(self._mem[3])

    @force.setter
    def force(self, value: float) -> None:
        self._mem[3] = value

    def _advance_current(self, current_A: float) -> None:
        """Set the coil current over this step: the applied one through the coil's lag."""
        if self._lag and self.started:
            decay = self._fall_lag if current_A < self.current else self._lag
            self.current = current_A + (self.current - current_A) * decay
        else:
            self.current = current_A

    def _coefficients(self, current: float) -> tuple[float, ...]:
        """(c0, k0, alpha, A, beta, gamma, n) at ``current`` as floats, cached per current."""
        c = self._coeffs.get(current)
        if c is None:
            if len(self._coeffs) > 4096:
                self._coeffs.clear()
            co = self.damper.coefficients(np.array([current]))
            c = self._coeffs[current] = tuple(float(np.ravel(v)[0]) for v in (
                co.c0_N_s_per_m, co.k0_N_per_m, co.alpha_N, co.A_per_mm, co.beta_per_mm,
                co.gamma_per_mm, co.n))
        return c

    @staticmethod
    def _bouc_wen(stroke: float, rate: float, z_start: float, stroke_start: float,
                  c: tuple[float, ...]) -> tuple[float, float]:
        z = kernels.z_step(z_start, stroke - stroke_start, c[5], c[4], c[3], c[6])
        return z, c[0] * rate + c[1] * stroke + c[2] * z

    def _bouc_wen_states(self, stroke: float, rate: float, stroke_start: float,
                         c: tuple[float, ...]) -> tuple[tuple[float, float], float]:
        """((z, w = 0), force) after the stroke moved from ``stroke_start`` (Bouc-Wen)."""
        z, force = self._bouc_wen(stroke, rate, self.z, stroke_start, c)
        return (z, 0.0), force

    def _spencer_coefficients(self, command: float):
        """:meth:`SpencerDamper.coefficients` at ``command``, cached per command."""
        c = self._coeffs.get(command)
        if c is None:
            if len(self._coeffs) > 4096:
                self._coeffs.clear()
            c = self._coeffs[command] = self.damper.coefficients(np.asarray(command))
        return c

    def _spencer(self, stroke: float, rate: float, stroke_start: float, c
                 ) -> tuple[tuple[float, float], float]:
        """
        ((z, w), force) of the Spencer damper after one step, NumPy reference.

        (z, w) advance from the latest estimate's over the stroke increment and
        one sample (none on the first: the stroke has not moved), by
        :func:`~mr_damper_plant.spencer.spencer_update`; the force is
        :meth:`SpencerDamper.force` at (``stroke``, ``rate``), without the preload.
        """
        elapsed = self.dt_s if self.started else 0.0
        z, w = spencer_update(self.z, self.w, (stroke - stroke_start) / M_PER_MM, elapsed, c)
        return (float(z), float(w)), float(SpencerDamper.force(stroke, rate, z, w, c))

    def update(self, body_accel: float, wheel_accel: float, stroke: float,
               current_A: float) -> Estimate:
        """
        Estimate one sample (compiled: :func:`.estimator_kernel.update_step`).

        The same arguments, arithmetic and result as :meth:`update_reference`,
        to rounding; the bridge calls this one on every sensor frame.
        """
        self._advance_current(current_A)
        y = self._y  # the anchor's pseudo-measurement, if any, stays 0
        y[0], y[1], y[2] = body_accel, wheel_accel, stroke
        x = self.x
        current = self.current if self.current >= 0.0 else 0.0  # NaN -> 0 A, as clamp does
        if self.spencer:
            update_step_spencer(x, self.p, self._mem, self.started, self._table,
                                self._tanh_velocity, min(current, self._current_max),
                                self.dt_s, self.phi, self.qd, self.gamma, self.h, self.d,
                                self.rm, self.r, y)
        else:
            update_step(x, self.p, self._mem, self.started, self._table,
                        min(current, self._current_max), self.phi, self.qd, self.gamma,
                        self.h, self.d, self.rm, self.r, y)
        self.started = True
        a_b = body_accel - float(x[5])
        a_w = wheel_accel - float(x[6])
        return Estimate(float(x[2]), self.stroke, self.rate, self.force + float(x[4]), a_b,
                        a_w, -(self.mb * a_b + self.mw * a_w))

    def update_reference(self, body_accel: float, wheel_accel: float, stroke: float,
                         current_A: float) -> Estimate:
        """
        Estimate one sample: the NumPy reference of :meth:`update`.

        Parameters
        ----------
        body_accel, wheel_accel : float
            Accelerometer readings (m/s^2).
        stroke : float
            Stroke sensor reading (m).
        current_A : float
            Coil current applied since the previous sample (A).

        Returns
        -------
        Estimate

        """
        self._advance_current(current_A)
        model = self._spencer if self.spencer else self._bouc_wen_states
        coeffs = (self._spencer_coefficients(self.current) if self.spencer
                  else self._coefficients(self.current))
        r = self.r
        if self.started:
            # The force over the step: the model at the start of the step, new current.
            if self.spencer:
                force_in = float(SpencerDamper.force(self.stroke, self.rate, self.z, self.w,
                                                     coeffs))
            else:
                force_in = coeffs[0] * self.rate + coeffs[1] * self.stroke + coeffs[2] * self.z
            prior = self.phi @ self.x + self.gamma * force_in
        else:
            prior = self.x.copy()
            prior[0] = stroke / r  # start on the first stroke reading
        stroke_p = r * prior[0]
        rate_p = r * (prior[2] - prior[3])
        _, force_p = model(stroke_p, rate_p, self.stroke if self.started else stroke_p, coeffs)
        y = (np.array([body_accel, wheel_accel, stroke]) if self.h.shape[0] == 3
             else np.array([body_accel, wheel_accel, stroke, 0.0]))
        innovation = y - (self.h @ prior + self.d * force_p)
        # Time-varying gain from the prior covariance: the biases start unknown (a
        # steady-state gain from sample 0 would learn them only at the random walk's pace).
        h = self.h
        p = self.p
        if self.started:
            p = self.phi @ p @ self.phi.T + self.qd
        gain = p @ h.T @ np.linalg.inv(h @ p @ h.T + self.rm)
        p = p - gain @ h @ p
        self.p = 0.5 * (p + p.T)
        x = prior + gain @ innovation
        new_stroke = r * x[0]
        new_rate = r * (x[2] - x[3])
        states, force_bw = model(new_stroke, new_rate,
                                 self.stroke if self.started else new_stroke, coeffs)
        self.z, self.w = states
        self.x = x
        self.stroke, self.rate, self.force = new_stroke, new_rate, force_bw
        self.started = True
        a_b = body_accel - x[5]
        a_w = wheel_accel - x[6]
        return Estimate(float(x[2]), float(new_stroke), float(new_rate),
                        float(force_bw + x[4]), float(a_b), float(a_w),
                        float(-(self.mb * a_b + self.mw * a_w)))


class HighPassIntegrator:
    """
    The plain estimate: integrate the accelerations, high-pass at ``cutoff_hz``.

    Body velocity = HP(integral of a_b); stroke rate = r HP(integral of (a_b - a_w));
    a first-order leaky integrator v_k = alpha (v_{k-1} + a_k dt), alpha = tau / (tau + dt).
    """

    def __init__(self, installation_ratio: float, dt_s: float, cutoff_hz: float = 0.3) -> None:
        tau = 1.0 / (2.0 * math.pi * cutoff_hz)
        self.alpha = tau / (tau + dt_s)
        self.dt_s = dt_s
        self.r = installation_ratio
        self.v_b = 0.0
        self.v_rel = 0.0

    def update(self, body_accel: float, wheel_accel: float) -> tuple[float, float]:
        """(body velocity m/s, stroke rate m/s) after one sample."""
        self.v_b = self.alpha * (self.v_b + body_accel * self.dt_s)
        self.v_rel = self.alpha * (self.v_rel + (body_accel - wheel_accel) * self.dt_s)
        return self.v_b, self.r * self.v_rel
