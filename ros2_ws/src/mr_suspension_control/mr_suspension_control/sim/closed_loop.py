# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Offline closed loop: quarter car, controller and inverse model stepped together.

The loop is the one the ROS graph runs in lockstep (docs/architecture.md, section 3):
at sample k the plant exposes its measurement, the controller answers with a
current or a force request, a force request goes through the inverse model,
and the plant steps to k + 1 holding that current. The graph and this
function step the same objects, so their figures agree to rounding.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.metrics import ride_metrics, RideMetrics
from mr_damper_plant.params import QuarterCarParams
from mr_damper_plant.quarter_car import DEFAULT_DT_S, Measurement
from mr_damper_plant.spencer import SpencerDamper
from mr_damper_plant.spencer_car import quarter_car_for
import numpy as np
from numpy.typing import NDArray

from ..laws.controllers import Controller

__all__ = ['InverseModel', 'NumericalInverse', 'ClosedLoopResult', 'simulate_closed_loop',
           'controller_current']


class InverseModel(Protocol):
    """Force request to coil current (the Elman runtime, the BP runtime, a numerical inverse)."""

    def predict(self, stroke_m: NDArray[np.float64], stroke_rate_m_per_s: NDArray[np.float64],
                force_request_N: NDArray[np.float64]) -> NDArray[np.float64]:
        ...

    def predict_one(self, stroke_m: float, stroke_rate_m_per_s: float,
                    force_request_N: float) -> float:
        """One sample on floats (batch 1; what the inverse node calls)."""
        ...

    def reset(self) -> None:
        ...


class NumericalInverse:
    """
    Inverse by the forward model itself, with the true hysteretic state (simulation only).

    The reference an inverse network is measured against: for each request
    it gives the current whose force one step ahead is nearest to it.
    """

    def __init__(self, damper: BoucWenDamper, dt_s: float = DEFAULT_DT_S) -> None:
        self.damper = damper
        self.dt_s = dt_s
        self.z: NDArray[np.float64] | None = None

    def set_state(self, z: NDArray[np.float64]) -> None:
        self.z = z

    def predict(self, stroke_m, stroke_rate_m_per_s, force_request_N):
        z = np.zeros(np.shape(force_request_N)) if self.z is None else self.z
        return self.damper.invert(force_request_N, stroke_m, stroke_rate_m_per_s, z, self.dt_s)

    def predict_one(self, stroke_m: float, stroke_rate_m_per_s: float,
                    force_request_N: float) -> float:
        return float(self.predict(np.array([stroke_m]), np.array([stroke_rate_m_per_s]),
                                  np.array([force_request_N]))[0])

    def reset(self) -> None:
        self.z = None


@dataclass(frozen=True)
class ClosedLoopResult:
    """Time histories of a closed-loop run, each of shape (batch, n_steps + 1), SI units."""

    dt_s: float
    body_velocity: NDArray[np.float64]
    body_acceleration: NDArray[np.float64]
    deflection: NDArray[np.float64]
    tire_load: NDArray[np.float64]
    stroke: NDArray[np.float64]
    stroke_rate: NDArray[np.float64]
    damper_force: NDArray[np.float64]
    current: NDArray[np.float64]          #: current commanded at sample k (A)
    force_request: NDArray[np.float64]    #: NaN where the law commands a current
    road: NDArray[np.float64]

    @property
    def time_s(self) -> NDArray[np.float64]:
        return np.arange(self.body_acceleration.shape[-1]) * self.dt_s

    def metrics(self, settle_s: float = 0.0, static_wheel_load_N: float | None = None
                ) -> RideMetrics:
        kwargs = {} if static_wheel_load_N is None else {'static_wheel_load_N':
                                                         static_wheel_load_N}
        return ride_metrics(self.body_acceleration, self.deflection, self.tire_load, self.dt_s,
                            settle_s=settle_s, **kwargs)


def controller_current(controller: Controller, inverse: InverseModel | None, m: Measurement
                       ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """One control decision: (current A, force request N or NaN) from a measurement."""
    out = controller.compute(m.body_velocity, m.stroke, m.stroke_rate, m.damper_force)
    if controller.output == 'current':
        return np.asarray(out, dtype=float), np.full(np.shape(out), np.nan)
    if inverse is None:
        raise ValueError('this law asks for a force; pass an inverse model')
    return np.asarray(inverse.predict(m.stroke, m.stroke_rate, out), dtype=float), out


def simulate_closed_loop(controller: Controller, road_m: NDArray[np.float64],
                         car_params: QuarterCarParams | None = None,
                         damper: BoucWenDamper | SpencerDamper | None = None,
                         inverse: InverseModel | None = None, dt_s: float = DEFAULT_DT_S,
                         backend: str = 'numba') -> ClosedLoopResult:
    """
    Run a controller on a batch of roads.

    Parameters
    ----------
    controller : Controller
        The control law.
    road_m : ndarray, shape (n_steps + 1,) or (batch, n_steps + 1)
        Road heights (m) at every sample.
    car_params, damper : QuarterCarParams, BoucWenDamper or SpencerDamper, optional
        The plant (default: the paper's); either damper family (``quarter_car_for``).
    inverse : InverseModel, optional
        Needed when the controller asks for forces.
    dt_s : float
        Step (s), the road's sample time.
    backend : {'numba', 'numpy'}
        Backend of the quarter car (:class:`QuarterCar`).

    Returns
    -------
    ClosedLoopResult
        Sample k holds the state after k steps and the command issued there.

    """
    road = np.atleast_2d(np.asarray(road_m, dtype=float))
    batch, n_samples = road.shape
    damper = BoucWenDamper() if damper is None else damper
    car = quarter_car_for(car_params, damper, batch=batch, dt_s=dt_s, backend=backend)
    car.reset(road[:, 0])
    controller.reset()
    if inverse is not None:
        inverse.reset()
    names = ('body_velocity', 'body_acceleration', 'deflection', 'tire_load', 'stroke',
             'stroke_rate', 'damper_force', 'current', 'force_request')
    rec = {name: np.empty((batch, n_samples)) for name in names}
    needs_state = [o for o in (controller, inverse) if hasattr(o, 'set_state')]
    for k in range(n_samples):
        m = car.measure()
        for obj in needs_state:
            obj.set_state(m.z)
        current, request = controller_current(controller, inverse, m)
        for name in names[:7]:
            rec[name][:, k] = getattr(m, name)
        rec['current'][:, k] = current
        rec['force_request'][:, k] = request
        if k + 1 < n_samples:
            car.step(current, road[:, k], road[:, k + 1])
    return ClosedLoopResult(dt_s=dt_s, road=road, **rec)
