# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Quarter car with an MR damper, the paper's Eq. (6), vectorised over plants.

    m_b x_b'' = -k_s (x_b - x_w) - r F
    m_w x_w'' =  k_s (x_b - x_w) + r F - k_t (x_w - x_r)

with F the Bouc-Wen force resisting the damper extension r (x_b - x_w) and r
the installation (motion) ratio. Written this way F is the Bouc-Wen force of
the stroke x_b - x_w; the paper's F_d (force on the body) is -r F, i.e. the
Bouc-Wen force of the stroke x_w - x_b, the only reading of Eq. (6) that
dissipates energy (docs/architecture.md, section 6). Positions are measured from the
static equilibrium, so gravity and the gas-spring preload drop out.

Each step holds the commanded current (zero-order hold, optionally through a
first-order coil lag), integrates the mechanical states with classic RK4 and
z with the exact exponential update of :func:`~mr_damper_plant.damper.z_update`
along each stage's stroke increment.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .damper import BoucWenCoefficients, BoucWenDamper, z_update
from .params import QuarterCarParams

__all__ = ['DEFAULT_DT_S', 'Measurement', 'Sample', 'QuarterCar']

#: Loop period of the paper's simulation and of the ROS graph (1 kHz).
DEFAULT_DT_S = 1e-3


@dataclass(frozen=True)
class Measurement:
    """What the plant exposes at sample k; every field has shape (batch,), SI units."""

    body_velocity: NDArray[np.float64]        #: sprung-mass velocity, m/s, up positive
    wheel_velocity: NDArray[np.float64]       #: unsprung-mass velocity, m/s
    stroke: NDArray[np.float64]               #: damper extension r (x_b - x_w), m
    stroke_rate: NDArray[np.float64]          #: its rate, m/s
    damper_force: NDArray[np.float64]         #: force resisting extension, N
    body_acceleration: NDArray[np.float64]    #: sprung-mass acceleration, m/s^2
    deflection: NDArray[np.float64]           #: suspension deflection x_b - x_w, m
    tire_load: NDArray[np.float64]            #: dynamic tyre load k_t (x_w - x_r), N
    current: NDArray[np.float64]              #: coil current in effect, A
    z: NDArray[np.float64]                    #: Bouc-Wen hysteretic variable


class Sample(NamedTuple):
    """One plant's :class:`Measurement` as floats (:meth:`QuarterCar.measure_one`), SI units."""

    body_velocity: float       #: m/s, up positive
    wheel_velocity: float      #: m/s
    stroke: float              #: damper extension (x_b - x_w times the installation ratio), m
    stroke_rate: float         #: m/s
    damper_force: float        #: force resisting extension, N
    body_acceleration: float   #: m/s^2
    deflection: float          #: x_b - x_w, m
    tire_load: float           #: dynamic tyre load k_t (x_w - x_r), N
    current: float             #: coil current in effect, A
    z: float                   #: Bouc-Wen hysteretic variable


class QuarterCar:
    """
    A batch of quarter cars with MR dampers.

    ===========  =====================================  =====
    state        meaning                                unit
    ===========  =====================================  =====
    x_b, v_b     sprung-mass position and velocity      m, m/s
    x_w, v_w     unsprung-mass position and velocity    m, m/s
    z            Bouc-Wen hysteretic variable           --
    current      coil current in effect                 A
    ===========  =====================================  =====

    Input per step: the commanded current (A, clamped to [0, I_max], NaN
    treated as the fail-safe 0 A) and the road height x_r (m) at the start and
    end of the step.

    Parameters
    ----------
    params : QuarterCarParams
    damper : BoucWenDamper
    batch : int
        Number of independent plants.
    dt_s : float
        Step (s).
    backend : {'numba', 'numpy'}
        ``'numba'`` steps with the compiled kernels of :mod:`.kernels` (fast);
        ``'numpy'`` with the vectorised reference code of this module.

    """

    def __init__(self, params: QuarterCarParams | None = None,
                 damper: BoucWenDamper | None = None, batch: int = 1,
                 dt_s: float = DEFAULT_DT_S, backend: str = 'numba') -> None:
        if backend not in ('numba', 'numpy'):
            raise ValueError(f"backend must be 'numba' or 'numpy', got {backend!r}")
        self.backend = backend
        if batch < 1:
            raise ValueError(f'batch must be >= 1, got {batch}')
        if not (np.isfinite(dt_s) and 0 < dt_s <= 0.01):
            raise ValueError(f'dt_s must lie in (0, 0.01] s for the integrator, got {dt_s}')
        self.params = QuarterCarParams() if params is None else params
        self.damper = BoucWenDamper() if damper is None else damper
        self.batch = int(batch)
        self.dt_s = float(dt_s)
        rate = getattr(self.damper.params, 'lag_rate_per_s', 0.0)
        if self.params.coil_time_constant_s == 0.0 and rate > 0:
            # The damper YAML's identified driver lag is the coil lag, unless the vehicle
            # file sets one of its own.
            self.params = replace(self.params, coil_time_constant_s=1.0 / rate)
        p = self.params
        self._lag = (0.0 if p.coil_time_constant_s == 0.0
                     else float(np.exp(-self.dt_s / p.coil_time_constant_s)))
        if backend == 'numba':
            from . import kernels
            self._kernels = kernels
            self._table = kernels.damper_table(self.damper.params)
            self._car = kernels.car_vector(p, self.dt_s)
            self._command = np.zeros(self.batch)
            self._measure_out = np.zeros((len(kernels.MEASURE_ROWS), self.batch))
        self.state = np.zeros((6, self.batch))
        self.reset()

    # State rows as named views, so both backends share one storage.
    x_b = property(lambda self: self.state[0], lambda self, v: self.state.__setitem__(0, v))
    v_b = property(lambda self: self.state[1], lambda self, v: self.state.__setitem__(1, v))
    x_w = property(lambda self: self.state[2], lambda self, v: self.state.__setitem__(2, v))
    v_w = property(lambda self: self.state[3], lambda self, v: self.state.__setitem__(3, v))
    z = property(lambda self: self.state[4], lambda self, v: self.state.__setitem__(4, v))
    current = property(lambda self: self.state[5], lambda self, v: self.state.__setitem__(5, v))

    def reset(self, road_height_m: ArrayLike = 0.0) -> None:
        """Rest at static equilibrium on a road at ``road_height_m``, 0 A, z = 0."""
        height = np.broadcast_to(np.asarray(road_height_m, dtype=float), (self.batch,))
        self.state[:] = 0.0
        self.state[0] = height
        self.state[2] = height
        self._coeffs = self.damper.coefficients(self.current)
        self._road = height.copy()

    # -- physics -------------------------------------------------------------------------
    def _accelerations(self, x_b, v_b, x_w, v_w, z_start, stroke_start, coeffs, road
                       ) -> tuple[NDArray, NDArray, NDArray]:
        p = self.params
        r = p.installation_ratio
        stroke = r * (x_b - x_w)
        z = z_update(z_start, stroke - stroke_start, coeffs)
        force = BoucWenDamper.force(stroke, r * (v_b - v_w), z, coeffs)
        spring = p.spring_stiffness_N_per_m * (x_b - x_w)
        a_b = (-spring - r * force) / p.sprung_mass_kg
        a_w = (spring + r * force - p.tire_stiffness_N_per_m * (x_w - road)) / p.unsprung_mass_kg
        return a_b, a_w, force

    def step(self, current_command_A: ArrayLike, road_now_m: ArrayLike,
             road_next_m: ArrayLike) -> None:
        """
        Advance one step of ``dt_s`` holding ``current_command_A``.

        The road is linear between ``road_now_m`` and ``road_next_m`` (m) within the step.
        """
        road0 = np.broadcast_to(np.asarray(road_now_m, dtype=float), (self.batch,))
        road1 = np.broadcast_to(np.asarray(road_next_m, dtype=float), (self.batch,))
        if self.backend == 'numba':
            self._command[:] = current_command_A
            self._kernels.qc_step(self.state, self._command, np.ascontiguousarray(road0),
                                  np.ascontiguousarray(road1), self._car, self._table,
                                  self.damper.current_max_A, self.dt_s)
            self._road = road1.copy()
            self._coeffs = None
            return
        command = self.damper.clamp_current(np.broadcast_to(current_command_A, (self.batch,)))
        if self._lag:
            # Exact discretisation of tau di/dt = i_cmd - i under a held command.
            self.current = command + (self.current - command) * self._lag
        else:
            self.current = command
        coeffs = self.damper.coefficients(self.current)
        road_mid = 0.5 * (road0 + road1)
        h = self.dt_s
        r = self.params.installation_ratio
        x_b, v_b, x_w, v_w, z0 = (row.copy() for row in self.state[:5])
        stroke0 = r * (x_b - x_w)

        def rates(xb, vb, xw, vw, road):
            a_b, a_w, _ = self._accelerations(xb, vb, xw, vw, z0, stroke0, coeffs, road)
            return vb, a_b, vw, a_w

        k1 = rates(x_b, v_b, x_w, v_w, road0)
        k2 = rates(*(s + 0.5 * h * k for s, k in zip((x_b, v_b, x_w, v_w), k1)), road_mid)
        k3 = rates(*(s + 0.5 * h * k for s, k in zip((x_b, v_b, x_w, v_w), k2)), road_mid)
        k4 = rates(*(s + h * k for s, k in zip((x_b, v_b, x_w, v_w), k3)), road1)
        new = [s + h / 6.0 * (a + 2 * b + 2 * c + d)
               for s, a, b, c, d in zip((x_b, v_b, x_w, v_w), k1, k2, k3, k4)]
        self.x_b, self.v_b, self.x_w, self.v_w = new
        self.z = z_update(z0, r * (self.x_b - self.x_w) - stroke0, coeffs)
        self._coeffs = coeffs
        self._road = road1.copy()

    def step_one(self, current_command_A: float, road_now_m: float, road_next_m: float) -> None:
        """
        One plant (batch 1), floats in: the same arithmetic as :meth:`step`.

        What a node calls every sample: no arrays are built (numba backend).
        """
        if self.batch != 1:
            raise ValueError(f'step_one steps a batch of one; this car has {self.batch}')
        if self.backend != 'numba':
            self.step(current_command_A, road_now_m, road_next_m)
            return
        self._kernels.step_one(self.state, 0, float(current_command_A), float(road_now_m),
                               float(road_next_m), self._car, self._table,
                               self.damper.current_max_A, self.dt_s)
        self._road[0] = road_next_m
        self._coeffs = None

    def measure_one(self) -> Sample:
        """One plant (batch 1): :meth:`measure` as a :class:`Sample` of floats."""
        if self.batch != 1:
            raise ValueError(f'measure_one measures a batch of one; this car has {self.batch}')
        if self.backend != 'numba':
            return Sample(*(float(getattr(self.measure(), f)[0]) for f in Sample._fields))
        return Sample._make(self._kernels.sample_one(self.state, 0, float(self._road[0]),
                                                     self._car, self._table))

    def step_measure_one(self, current_command_A: float, road_now_m: float,
                         road_next_m: float) -> Sample:
        """:meth:`step_one` then :meth:`measure_one`, in one compiled call (the plant node's)."""
        if self.batch != 1 or self.backend != 'numba':
            self.step_one(current_command_A, road_now_m, road_next_m)
            return self.measure_one()
        sample = self._kernels.step_sample_one(
            self.state, 0, float(current_command_A), float(road_now_m), float(road_next_m),
            self._car, self._table, self.damper.current_max_A, self.dt_s)
        self._road[0] = road_next_m
        self._coeffs = None
        return Sample._make(sample)

    def measure(self) -> Measurement:
        """Return the outputs at the present sample, with the current now in effect."""
        if self.backend == 'numba':
            out = self._measure_out
            self._kernels.qc_measure(self.state, np.ascontiguousarray(self._road), self._car,
                                     self._table, out)
            return Measurement(*(row.copy() for row in out))
        p = self.params
        r = p.installation_ratio
        stroke = r * (self.x_b - self.x_w)
        rate = r * (self.v_b - self.v_w)
        force = BoucWenDamper.force(stroke, rate, self.z, self.coefficients)
        deflection = self.x_b - self.x_w
        a_b = (-p.spring_stiffness_N_per_m * deflection - r * force) / p.sprung_mass_kg
        return Measurement(
            body_velocity=self.v_b.copy(), wheel_velocity=self.v_w.copy(), stroke=stroke,
            stroke_rate=rate, damper_force=force, body_acceleration=a_b, deflection=deflection,
            tire_load=p.tire_stiffness_N_per_m * (self.x_w - self._road),
            current=self.current.copy(), z=self.z.copy())

    @property
    def coefficients(self) -> BoucWenCoefficients:
        """Bouc-Wen coefficients at the current in effect."""
        if self._coeffs is None:
            self._coeffs = self.damper.coefficients(self.current)
        return self._coeffs

    def state_vector(self) -> NDArray[np.float64]:
        """State as an array of shape (6, batch): x_b, v_b, x_w, v_w, z, current."""
        return self.state.copy()

    def set_state_vector(self, state: ArrayLike, road_height_m: ArrayLike = 0.0) -> None:
        """Restore a state of shape (6, batch) (see :meth:`state_vector`)."""
        self.state[:] = np.asarray(state, dtype=float).reshape(6, self.batch)
        self._coeffs = self.damper.coefficients(self.current)
        self._road = np.broadcast_to(np.asarray(road_height_m, dtype=float), (self.batch,)).copy()
