# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Quarter car with the modified (Spencer) Bouc-Wen damper, and the plant for either family.

:class:`SpencerQuarterCar` is :class:`~mr_damper_plant.quarter_car.QuarterCar`
(the same RK4 of Eq. 6, the same held command through the coil lag) with the
damper force of :class:`~mr_damper_plant.spencer.SpencerDamper`: each RK4 stage
advances (z, w) from the start of the step along the stage's stroke increment
over the stage's time (:func:`~mr_damper_plant.spencer.spencer_update`), as the
Bouc-Wen car does for z, and the end of the step advances them over the whole
increment, so the plant's force equals the bench model's along the same stroke.
``backend='numba'`` steps with the compiled twin
(:mod:`~mr_damper_plant.spencer_kernels`), equal to rounding; ``w`` lives
beside the (6, batch) state.

:func:`quarter_car_for` builds the plant a damper YAML describes (``model``).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .damper import BoucWenDamper, M_PER_MM
from .kernels import car_vector
from .params import DamperParams, QuarterCarParams
from .quarter_car import DEFAULT_DT_S, Measurement, QuarterCar, Sample
from .spencer import damper_for, spencer_update, SpencerDamper
from .spencer_kernels import (spencer_qc_step, spencer_sample_one,
                              spencer_step_sample_one, spencer_table)

__all__ = ['SpencerQuarterCar', 'quarter_car_for']


class SpencerQuarterCar(QuarterCar):
    """
    A batch of quarter cars with Spencer-model MR dampers.

    Parameters as :class:`QuarterCar`; ``damper`` is a :class:`SpencerDamper`;
    ``backend`` ``'numpy'`` (the reference) or ``'numba'`` (the compiled twin).
    The element stretch ``w`` (mm, shape (batch,)) is not part of
    :meth:`state_vector`; :meth:`reset` and :meth:`set_state_vector` set it to 0.
    """

    def __init__(self, params: QuarterCarParams | None = None,
                 damper: SpencerDamper | None = None, batch: int = 1,
                 dt_s: float = DEFAULT_DT_S, backend: str = 'numpy') -> None:
        if not isinstance(damper, SpencerDamper):
            raise ValueError('SpencerQuarterCar needs a SpencerDamper')
        if backend not in ('numba', 'numpy'):
            raise ValueError(f"backend must be 'numba' or 'numpy', got {backend!r}")
        self.w = np.zeros(int(batch))
        super().__init__(params, BoucWenDamper(), batch, dt_s, backend='numpy')
        self.damper = damper  # set after the base class's Bouc-Wen placeholder
        rate = damper.params.lag_rate_per_s
        if self.params.coil_time_constant_s == 0.0 and rate > 0:
            self._lag = float(np.exp(-self.dt_s * rate))
        fall = damper.params.lag_fall_rate_per_s
        # The damper's own slower decay (driver_lag), where the vehicle takes the damper's lag.
        self._fall_lag = (float(np.exp(-self.dt_s * fall))
                          if fall > 0 and self._lag and self.params.coil_time_constant_s == 0.0
                          else self._lag)
        self.spencer_backend = backend
        if backend == 'numba':
            self._table = spencer_table(damper.params)
            self._car = car_vector(self.params, self.dt_s)
            self._command = np.zeros(self.batch)
            self._measure_out = np.zeros((10, self.batch))
        self.reset()

    def reset(self, road_height_m: ArrayLike = 0.0) -> None:
        super().reset(road_height_m)
        self.w = np.zeros(self.batch)

    @property
    def lag_factors(self) -> tuple[float, float]:
        """Per-step decay of the command lag, rising and falling (0: no lag), for the kernels."""
        return self._lag, self._fall_lag

    def step_one(self, current_command_A: float, road_now_m: float, road_next_m: float) -> None:
        """One plant (batch 1), floats in: :meth:`step` (compiled on the numba backend)."""
        self.step_measure_one(current_command_A, road_now_m, road_next_m)

    def measure_one(self) -> Sample:
        """One plant (batch 1): :meth:`measure` as a :class:`Sample` of floats."""
        if self.batch != 1:
            raise ValueError(f'measure_one measures a batch of one; this car has {self.batch}')
        if self.spencer_backend != 'numba':
            return Sample(*(float(getattr(self.measure(), f)[0]) for f in Sample._fields))
        return Sample._make(spencer_sample_one(self.state, self.w, 0, float(self._road[0]),
                                               self._car, self._table,
                                               self.damper.params.tanh_velocity_m_per_s))

    def step_measure_one(self, current_command_A: float, road_now_m: float,
                         road_next_m: float) -> Sample:
        """:meth:`step_one` then :meth:`measure_one`, one compiled call (the plant node's)."""
        if self.batch != 1:
            raise ValueError(f'step_one steps a batch of one; this car has {self.batch}')
        if self.spencer_backend != 'numba':
            self.step(current_command_A, road_now_m, road_next_m)
            return self.measure_one()
        sample = spencer_step_sample_one(
            self.state, self.w, 0, float(current_command_A), float(road_now_m),
            float(road_next_m), self._car, self._table, self.damper.params.tanh_velocity_m_per_s,
            self._lag, self._fall_lag, self.damper.current_max_A, self.dt_s)
        self._road[0] = road_next_m
        self._coeffs = None
        return Sample._make(sample)

    def set_state_vector(self, state: ArrayLike, road_height_m: ArrayLike = 0.0) -> None:
        super().set_state_vector(state, road_height_m)
        self.w = np.zeros(self.batch)

    def _accelerations(self, x_b, v_b, x_w, v_w, z_start, stroke_start, coeffs, road,
                       w_start=None, elapsed=0.0):
        p = self.params
        r = p.installation_ratio
        stroke = r * (x_b - x_w)
        z, w = spencer_update(z_start, w_start, (stroke - stroke_start) / M_PER_MM, elapsed,
                              coeffs)
        force = SpencerDamper.force(stroke, r * (v_b - v_w), z, w, coeffs)
        spring = p.spring_stiffness_N_per_m * (x_b - x_w)
        a_b = (-spring - r * force) / p.sprung_mass_kg
        a_w = (spring + r * force - p.tire_stiffness_N_per_m * (x_w - road)) / p.unsprung_mass_kg
        return a_b, a_w, force

    def step(self, current_command_A: ArrayLike, road_now_m: ArrayLike,
             road_next_m: ArrayLike) -> None:
        """Advance one step of ``dt_s`` holding the command (A or V, the damper's unit)."""
        road0 = np.broadcast_to(np.asarray(road_now_m, dtype=float), (self.batch,))
        road1 = np.broadcast_to(np.asarray(road_next_m, dtype=float), (self.batch,))
        if self.spencer_backend == 'numba':
            self._command[:] = current_command_A
            spencer_qc_step(self.state, self.w, self._command, np.ascontiguousarray(road0),
                            np.ascontiguousarray(road1), self._car, self._table,
                            self.damper.params.tanh_velocity_m_per_s, self._lag, self._fall_lag,
                            self.damper.current_max_A, self.dt_s)
            self._road = road1.copy()
            self._coeffs = None
            return
        command = self.damper.clamp_current(np.broadcast_to(current_command_A, (self.batch,)))
        if self._lag:
            decay = np.where(command < self.current, self._fall_lag, self._lag)
            self.current = command + (self.current - command) * decay
        else:
            self.current = command
        coeffs = self.damper.coefficients(self.current)
        road_mid = 0.5 * (road0 + road1)
        h = self.dt_s
        r = self.params.installation_ratio
        x_b, v_b, x_w, v_w, z0 = (row.copy() for row in self.state[:5])
        w0 = self.w.copy()
        stroke0 = r * (x_b - x_w)

        def rates(xb, vb, xw, vw, road, elapsed):
            a_b, a_w, _ = self._accelerations(xb, vb, xw, vw, z0, stroke0, coeffs, road, w0,
                                              elapsed)
            return vb, a_b, vw, a_w

        start = (x_b, v_b, x_w, v_w)
        k1 = rates(*start, road0, 0.0)
        k2 = rates(*(s + 0.5 * h * k for s, k in zip(start, k1)), road_mid, 0.5 * h)
        k3 = rates(*(s + 0.5 * h * k for s, k in zip(start, k2)), road_mid, 0.5 * h)
        k4 = rates(*(s + h * k for s, k in zip(start, k3)), road1, h)
        new = [s + h / 6.0 * (a + 2 * b + 2 * c + d)
               for s, a, b, c, d in zip(start, k1, k2, k3, k4)]
        self.x_b, self.v_b, self.x_w, self.v_w = new
        self.z, self.w = spencer_update(z0, w0, (r * (self.x_b - self.x_w) - stroke0) / M_PER_MM,
                                        h, coeffs)
        self._coeffs = coeffs
        self._road = road1.copy()

    def measure(self) -> Measurement:
        """Return the outputs at the present sample, with the command now in effect."""
        p = self.params
        r = p.installation_ratio
        stroke = r * (self.x_b - self.x_w)
        rate = r * (self.v_b - self.v_w)
        force = SpencerDamper.force(stroke, rate, self.z, self.w, self.coefficients)
        deflection = self.x_b - self.x_w
        a_b = (-p.spring_stiffness_N_per_m * deflection - r * force) / p.sprung_mass_kg
        return Measurement(
            body_velocity=self.v_b.copy(), wheel_velocity=self.v_w.copy(), stroke=stroke,
            stroke_rate=rate, damper_force=force, body_acceleration=a_b, deflection=deflection,
            tire_load=p.tire_stiffness_N_per_m * (self.x_w - self._road),
            current=self.current.copy(), z=self.z.copy())


def quarter_car_for(params: QuarterCarParams | None, damper: BoucWenDamper | SpencerDamper
                    | DamperParams, batch: int = 1, dt_s: float = DEFAULT_DT_S,
                    backend: str = 'numba') -> QuarterCar:
    """Return the quarter car of either family, on ``backend`` (``'numba'`` or ``'numpy'``)."""
    if isinstance(damper, DamperParams):
        damper = damper_for(damper)
    if isinstance(damper, SpencerDamper):
        return SpencerQuarterCar(params, damper, batch, dt_s, backend)
    return QuarterCar(params, damper, batch, dt_s, backend)
