# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The corner's sensors as a real car has them: seeded noise, bias, 12-bit counts, rates.

==============  =========================================  =======  ========  ========  =======
sensor          part (typical)                             range    noise     bias      rate
==============  =========================================  =======  ========  ========  =======
body accel      MEMS accelerometer, +-2 g, 12-bit          +-2 g    0.02      0.02      1 kHz
                                                                    m/s^2     m/s^2
wheel accel     MEMS accelerometer, +-16 g, 12-bit         +-16 g   0.15      0.10      1 kHz
                                                                    m/s^2     m/s^2
stroke          linear potentiometer, 150 mm travel,       +-75 mm  0.02 mm   0.10 mm   1 kHz
                ratiometric 12-bit converter, mid-mounted
==============  =========================================  =======  ========  ========  =======

Noise is white per converter sample (standard deviation as in the table),
the bias one draw per sensor at power-up (the residual after the end-of-line
calibration that also removes the 1 g of the accelerometers), both from one
seeded generator. A reading is quantised to the DBC's scale and offset
(counts 0..4095, which saturate; 0 and 4095 mean out of range) and held
between the samples of a sensor slower than the loop.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

__all__ = ['SensorSpec', 'DEFAULT_SPECS', 'CornerSensors']


@dataclass(frozen=True)
class SensorSpec:
    """One sensor: its DBC signal, white noise and bias standard deviations (SI), rate (Hz)."""

    signal: str
    noise_std: float
    bias_std: float
    rate_hz: float = 1000.0


DEFAULT_SPECS = (SensorSpec('BodyAccel', 0.02, 0.02), SensorSpec('WheelAccel', 0.15, 0.10),
                 SensorSpec('Stroke', 2e-5, 1e-4))


class CornerSensors:
    """
    The three sensors of a corner, sampled each loop step (see the module).

    Parameters
    ----------
    scales : dict
        signal -> (scale, offset) of the DBC (physical = count * scale + offset).
    seed : int
        Seed of the bias and noise draws.
    loop_rate_hz : float
        Rate of :meth:`sample` calls; each sensor's rate must divide it.
    specs : sequence of SensorSpec

    """

    def __init__(self, scales: dict[str, tuple[float, float]], seed: int,
                 loop_rate_hz: float = 1000.0, specs=DEFAULT_SPECS) -> None:
        self.specs = tuple(specs)
        self.scales = [scales[s.signal] for s in self.specs]
        self.rng = np.random.default_rng(seed)
        self.bias = [float(b) for b in self.rng.normal(0.0, 1.0, len(self.specs))
                     * np.array([s.bias_std for s in self.specs])]
        self.every = []
        for spec in self.specs:
            # A sensor faster than the loop is read once per loop sample.
            ratio = max(loop_rate_hz / spec.rate_hz, 1.0)
            if abs(ratio - round(ratio)) > 1e-9:
                raise ValueError(f'{spec.signal}: rate {spec.rate_hz:g} Hz must divide the loop '
                                 f'rate {loop_rate_hz:g} Hz')
            self.every.append(int(round(ratio)))
        self.held = [2048] * len(self.specs)
        self.k = 0

    def sample(self, true_values: tuple[float, ...]) -> dict[str, int]:
        """Convert the true values (SI) into each sensor's counts at this loop step."""
        noise = self.rng.standard_normal(len(self.specs))  # drawn every step: deterministic
        for i, (spec, (scale, offset)) in enumerate(zip(self.specs, self.scales)):
            if self.k % self.every[i] == 0:
                value = true_values[i] + self.bias[i] + spec.noise_std * float(noise[i])
                self.held[i] = min(max(int(math.floor((value - offset) / scale + 0.5)), 0), 4095)
        self.k += 1
        return {spec.signal: self.held[i] for i, spec in enumerate(self.specs)}
