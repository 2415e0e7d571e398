# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The damper driver (ECU) of one corner, free of ROS and of any transport.

It runs the quarter car and MR damper of :mod:`mr_damper_plant` (either
family: :func:`~mr_damper_plant.spencer_car.quarter_car_for`) as the vehicle
behind it, samples the sensors (:mod:`.sensors`), and behaves as a
driver does: it applies a command only if its CRC and counter are right; with
no valid command for ``watchdog_ns`` it applies the fail-safe current and
sets ``FaultCmdTimeout`` in its status; it reports the measured coil
current, a coil temperature (first-order thermal model) and the fault bits.
An open coil can be injected (no current flows; ``FaultOpenCoil``).
The process around it (:mod:`.virtual_ecu`) moves the frames.
"""
from __future__ import annotations

import math

import numpy as np

from .codec import (CanCodec, COMMAND, FrameCounts, MODE_FAILSAFE, MODE_NORMAL, SENSORS,
                    STATUS)
from .sensors import CornerSensors

__all__ = ['VirtualEcu', 'TRUTH_FIELDS']

#: What the ECU records of the true plant at every sample (SI units).
TRUTH_FIELDS = ('body_velocity', 'wheel_velocity', 'stroke', 'stroke_rate', 'damper_force',
                'body_acceleration', 'wheel_acceleration', 'deflection', 'tire_load',
                'current')


class VirtualEcu:
    """
    The driver's logic (see the module).

    Parameters
    ----------
    car : QuarterCar
        Batch of one, reset on the road's first height.
    road : ndarray
        Road heights (m) at every sample.
    codec : CanCodec
    sensors : CornerSensors
    watchdog_ns : int
        No valid command for this long -> fail-safe current (20 ms on a driver).
    failsafe_current_A : float
    status_every : int
        Status frame once every this many samples.

    """

    def __init__(self, car, road, codec: CanCodec, sensors: CornerSensors,
                 watchdog_ns: int = 20_000_000, failsafe_current_A: float = 0.0,
                 status_every: int = 10, record: bool = True) -> None:
        self.car = car
        self.road = [float(v) for v in road]
        self.n_steps = len(self.road) - 1
        self.codec = codec
        self.sensors = sensors
        self.watchdog_ns = int(watchdog_ns)
        self.failsafe_current = float(failsafe_current_A)
        self.status_every = int(status_every)
        p = car.params
        self._ks, self._mw, self._r = (p.spring_stiffness_N_per_m, p.unsprung_mass_kg,
                                       p.installation_ratio)
        self.i_max = car.damper.current_max_A
        self.k = 0
        self.counts = FrameCounts()
        self.counters: dict = {}
        self.tx_counter = {SENSORS: 0, STATUS: 0}
        self.command_mA = 0
        self.command_mode = MODE_FAILSAFE
        self.command_rx_ns: int | None = None
        self.fresh = False            # a valid command arrived since the last sensor frame
        self.timed_out = True
        self.open_coil = False
        self.invalid_commands = 0
        self.fallback_steps = 0
        self.applied = self.failsafe_current
        self.coil_temp_C = 25.0
        self.truth: dict[str, list[float]] | None = (
            {f: [] for f in TRUTH_FIELDS} if record else None)

    # -- frames out ------------------------------------------------------------------------
    def _next(self, name: str) -> int:
        c = self.tx_counter[name]
        self.tx_counter[name] = (c + 1) & 0x0F
        return c

    def sensor_frame(self) -> bytes:
        """Sample the sensors into the present sample's frame (and record the truth)."""
        m = self.car.measure_one()
        wheel_acc = (self._ks * m.deflection + self._r * m.damper_force - m.tire_load) / self._mw
        if self.truth is not None:
            for name, value in zip(TRUTH_FIELDS, (
                    m.body_velocity, m.wheel_velocity, m.stroke, m.stroke_rate, m.damper_force,
                    m.body_acceleration, wheel_acc, m.deflection, m.tire_load, m.current)):
                self.truth[name].append(value)
        raw = self.sensors.sample((m.body_acceleration, wheel_acc, m.stroke))
        raw['SampleTick'] = self.k & 0xFFF
        self.fresh = False
        return self.codec.encode(SENSORS, raw, self._next(SENSORS))

    def status_frame(self) -> bytes:
        """Build the status frame (measured coil current, faults, coil temperature)."""
        coil = 0 if self.open_coil else int(math.floor(self.applied * 1000.0 + 0.5))
        raw = {'Mode': MODE_FAILSAFE if (self.timed_out or self.command_mode == MODE_FAILSAFE)
               else MODE_NORMAL, 'CoilCurrent': coil,
               'FaultOpenCoil': int(self.open_coil),
               'FaultOverTemp': int(self.coil_temp_C > 150.0),
               'FaultCmdTimeout': int(self.timed_out),
               'FaultCmdInvalid': int(self.invalid_commands > 0),
               'CoilTemp': min(max(int(round(self.coil_temp_C)) + 40, 0), 255)}
        return self.codec.encode(STATUS, raw, self._next(STATUS))

    def status_due(self) -> bool:
        return self.k % self.status_every == 0

    # -- frames in -------------------------------------------------------------------------
    def receive(self, frame_id: int, data: bytes, now_ns: int) -> bool:
        """Take a frame from the bus; True if it was a valid command (now held)."""
        checked = self.codec.check(frame_id, data, self.counts, self.counters)
        if checked is None or checked[0] != COMMAND:
            if checked is None and frame_id == self.codec.ids[COMMAND]:
                self.invalid_commands += 1
            return False
        raw = checked[1]
        self.command_mA = raw['CurrentCmd']
        self.command_mode = raw['Mode']
        self.command_rx_ns = now_ns
        self.timed_out = False
        self.fresh = True
        return True

    def commanded_current(self) -> float:
        """Return the current the held command asks for (A); the fail-safe in fail-safe mode."""
        if self.command_mode != MODE_NORMAL:
            return self.failsafe_current
        return min(self.command_mA * 1e-3, self.i_max)

    def current_for_step(self, now_ns: int, timeout_ns: int | None = None) -> float:
        """Return the current to step with: the held command, or the fail-safe after 20 ms."""
        limit = self.watchdog_ns if timeout_ns is None else timeout_ns
        if self.command_rx_ns is None or now_ns - self.command_rx_ns > limit:
            self.timed_out = True
            self.fallback_steps += 1
            return self.failsafe_current
        return self.commanded_current()

    # -- the plant -------------------------------------------------------------------------
    def step(self, current_A: float) -> None:
        """Advance the vehicle one sample with ``current_A`` in the coil (0 if it is open)."""
        if self.k >= self.n_steps:
            return
        self.applied = 0.0 if self.open_coil else float(current_A)
        self.car.step_one(self.applied, self.road[self.k], self.road[self.k + 1])
        self.k += 1
        # Coil: 5 ohm, 8 K/W to the body, 60 s thermal time constant, 25 degC ambient.
        dt = self.car.dt_s
        target = 25.0 + 8.0 * 5.0 * self.applied ** 2
        self.coil_temp_C += (target - self.coil_temp_C) * (dt / 60.0)

    @property
    def finished(self) -> bool:
        return self.k >= self.n_steps

    def truth_arrays(self) -> dict[str, np.ndarray]:
        if self.truth is None:
            return {}
        return {k: np.asarray(v, dtype=float) for k, v in self.truth.items()}
