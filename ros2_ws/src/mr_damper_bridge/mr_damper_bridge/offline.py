# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The sensing loop without ROS: ECU, CAN frames, estimator and a control policy.

The arithmetic the graph runs with ``run_graph --plant bridge`` in lockstep,
sample by sample: the ECU samples its sensors and sends frame k; the bridge
checks it (CRC, counter, range), estimates the states and hands them to the
policy (what controller and inverse compute); the command goes back as a
DamperCommand frame in integer milliamperes; the ECU steps with it. With
``use_estimates=False`` the policy reads the true states instead (the
simulated plant), on the same plant and road, so the two compare directly.
The damper's family (Bouc-Wen or Spencer, its file's ``model``) is the ECU's
plant (:func:`~mr_damper_plant.spencer_car.quarter_car_for`) and the
estimator's force model alike.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import QuarterCarParams
from mr_damper_plant.spencer import SpencerDamper
from mr_damper_plant.spencer_car import quarter_car_for
import numpy as np

from .codec import CanCodec, COMMAND, current_to_mA, FrameCounts, MODE_NORMAL, SENSORS
from .ecu import VirtualEcu
from .estimator import CornerEstimator, EstimatorConfig
from .sensors import CornerSensors

__all__ = ['Policy', 'SensingResult', 'run_sensing_loop', 'make_ecu', 'make_estimator']

#: (body velocity m/s, stroke m, stroke rate m/s) -> coil current (A).
Policy = Callable[[float, float, float], float]


@dataclass
class SensingResult:
    """Per-sample histories (n_steps + 1,) of the truth and of what the bridge estimated."""

    truth: dict[str, np.ndarray]
    estimate: dict[str, np.ndarray]
    current: np.ndarray        #: current commanded at sample k (A, after the mA rounding)
    counts: FrameCounts


def make_ecu(car_params: QuarterCarParams, damper: BoucWenDamper | SpencerDamper,
             road: np.ndarray, dt_s: float, sensor_seed: int, codec: CanCodec,
             **kwargs) -> VirtualEcu:
    """Build a VirtualEcu on a fresh quarter car of the damper's family (numba, as the node)."""
    car = quarter_car_for(car_params, damper, batch=1, dt_s=dt_s, backend='numba')
    car.reset(road[0])
    sensors = CornerSensors(codec.sensor_scale, sensor_seed, 1.0 / dt_s)
    return VirtualEcu(car, road, codec, sensors, **kwargs)


def make_estimator(car_params: QuarterCarParams, damper: BoucWenDamper | SpencerDamper,
                   dt_s: float, gd_n0_m3: float, speed_m_per_s: float) -> CornerEstimator:
    """Build the bridge's estimator for this vehicle and road class."""
    return CornerEstimator(car_params, damper, dt_s,
                           EstimatorConfig(road_gd_n0_m3=gd_n0_m3, speed_m_per_s=speed_m_per_s,
                                           coil_time_constant_s=car_params.coil_time_constant_s))


def run_sensing_loop(policy: Policy, road: np.ndarray, car_params: QuarterCarParams,
                     damper: BoucWenDamper | SpencerDamper, dt_s: float, sensor_seed: int,
                     speed_m_per_s: float,
                     gd_n0_m3: float = 256e-6, use_estimates: bool = True,
                     failsafe_current_A: float = 0.0, codec: CanCodec | None = None,
                     estimator: CornerEstimator | None = None) -> SensingResult:
    """Run ``policy`` on ``road`` through the ECU, the frames and the estimator."""
    codec = codec or CanCodec()
    ecu = make_ecu(car_params, damper, road, dt_s, sensor_seed, codec,
                   failsafe_current_A=failsafe_current_A)
    est = estimator or make_estimator(car_params, damper, dt_s, gd_n0_m3, speed_m_per_s)
    est.reset()
    counts = FrameCounts()
    counters: dict = {}
    i_max = damper.current_max_A
    n = ecu.n_steps + 1
    names = ('body_velocity', 'stroke', 'stroke_rate', 'damper_force', 'body_acceleration',
             'tire_load')
    estimate = {k: np.full(n, np.nan) for k in names}
    commanded = np.zeros(n)
    applied = failsafe_current_A  # what the bridge sent last (the arming fail-safe command)
    sensor_id, command_id = codec.ids[SENSORS], codec.ids[COMMAND]
    tx = 0
    for k in range(n):
        data = ecu.sensor_frame()
        checked = codec.check(sensor_id, data, counts, counters)
        if checked is None:
            raise RuntimeError(f'sensor frame {k} refused: {counts.as_dict()}')
        a_b, a_w, stroke = codec.physical(checked[1])
        e = est.update(a_b, a_w, stroke, applied)
        for name in names:
            estimate[name][k] = getattr(e, name)
        if use_estimates:
            current = policy(e.body_velocity, e.stroke, e.stroke_rate)
        else:
            current = policy(ecu.truth['body_velocity'][-1], ecu.truth['stroke'][-1],
                             ecu.truth['stroke_rate'][-1])
        milli = current_to_mA(min(max(current, 0.0), i_max))
        commanded[k] = milli * 1e-3
        if k + 1 < n:
            frame = codec.encode(COMMAND, {'Mode': MODE_NORMAL, 'CurrentCmd': milli}, tx)
            tx = (tx + 1) & 0x0F
            ecu.receive(command_id, frame, 0)
            applied = ecu.commanded_current()
            ecu.step(ecu.current_for_step(0))
    return SensingResult(truth=ecu.truth_arrays(), estimate=estimate, current=commanded,
                         counts=counts)
