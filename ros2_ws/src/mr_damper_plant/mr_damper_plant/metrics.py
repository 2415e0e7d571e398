# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Ride and handling metrics, and the ISO 2631-1 Wk frequency weighting.

All functions take time along the last axis and reduce it, so a batch of
runs of shape (batch, n_samples) gives one figure per run.
"""
from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy import signal

__all__ = [
    'rms', 'peak', 'wk_weighting_magnitude', 'wk_filter', 'wk_weighted', 'vdv',
    'contact_loss_fraction', 'RideMetrics', 'ride_metrics',
]


def rms(x: ArrayLike) -> NDArray[np.float64]:
    """Root mean square over the last axis."""
    x = np.asarray(x, dtype=float)
    return np.sqrt(np.mean(x * x, axis=-1))


def peak(x: ArrayLike) -> NDArray[np.float64]:
    """Largest absolute value over the last axis."""
    return np.max(np.abs(np.asarray(x, dtype=float)), axis=-1)


# ISO 2631-1:1997 Annex A, Table A.2: Wk (vertical, seated) filter constants.
_WK_F1, _WK_F2 = 0.4, 100.0            # band limiting, Hz
_WK_F3, _WK_F4, _WK_Q4 = 12.5, 12.5, 0.63  # acceleration-velocity transition
_WK_F5, _WK_Q5, _WK_F6, _WK_Q6 = 2.37, 0.91, 3.35, 0.91  # upward step


def _wk_analog() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Numerator and denominator (in s) of the Wk weighting, the product of four sections."""
    w1, w2, w3, w4, w5, w6 = (2 * np.pi * f
                              for f in (_WK_F1, _WK_F2, _WK_F3, _WK_F4, _WK_F5, _WK_F6))
    q1 = q2 = 1.0 / np.sqrt(2.0)
    high_pass = ([1.0, 0.0, 0.0], [1.0, w1 / q1, w1 ** 2])
    low_pass = ([w2 ** 2], [1.0, w2 / q2, w2 ** 2])
    transition = ([w4 ** 2 / w3, w4 ** 2], [1.0, w4 / _WK_Q4, w4 ** 2])
    # Upward step: gain (f5/f6)^2 ~ 0.5 below f5, 1 above f6.
    step = ([1.0, w5 / _WK_Q5, w5 ** 2], [1.0, w6 / _WK_Q6, w6 ** 2])
    num, den = np.array([1.0]), np.array([1.0])
    for b, a in (high_pass, low_pass, transition, step):
        num = np.polymul(num, b)
        den = np.polymul(den, a)
    return num, den


def wk_weighting_magnitude(frequency_hz: ArrayLike) -> NDArray[np.float64]:
    """|Wk(j 2 pi f)| of ISO 2631-1 Annex A (band limiting included)."""
    num, den = _wk_analog()
    s = 2j * np.pi * np.asarray(frequency_hz, dtype=float)
    return np.abs(np.polyval(num, s) / np.polyval(den, s))


def wk_filter(fs_hz: float) -> NDArray[np.float64]:
    """
    Digital Wk filter at sample rate ``fs_hz`` as second-order sections.

    Bilinear transform with the analogue filter as given; at 1 kHz its
    magnitude is within 1 % of the analogue one up to 30 Hz.
    """
    if not (np.isfinite(fs_hz) and fs_hz > 2 * _WK_F2):
        raise ValueError(f'fs_hz must exceed {2 * _WK_F2} Hz for the Wk filter, got {fs_hz}')
    num, den = _wk_analog()
    z, p, k = signal.tf2zpk(num, den)
    zd, pd, kd = signal.bilinear_zpk(z, p, k, fs_hz)
    return signal.zpk2sos(zd, pd, kd)


def wk_weighted(acceleration: ArrayLike, dt_s: float) -> NDArray[np.float64]:
    """Wk-weighted acceleration (m/s^2), filtered causally along the last axis."""
    return signal.sosfilt(wk_filter(1.0 / dt_s), np.asarray(acceleration, dtype=float), axis=-1)


def vdv(weighted_acceleration: ArrayLike, dt_s: float) -> NDArray[np.float64]:
    """Vibration dose value (m/s^1.75), (integral of a_w^4 dt)^(1/4)."""
    a = np.asarray(weighted_acceleration, dtype=float)
    return (np.sum(a ** 4, axis=-1) * dt_s) ** 0.25


def contact_loss_fraction(tire_load: ArrayLike, static_wheel_load_N: float) -> NDArray[np.float64]:
    """
    Fraction of samples where the dynamic tyre load undoes the static one.

    ``tire_load`` is k_t (x_w - x_r): positive when the wheel lifts off the
    road, so the tyre leaves the road where it exceeds the static load.
    """
    return np.mean(np.asarray(tire_load, dtype=float) >= static_wheel_load_N, axis=-1)


@dataclass(frozen=True)
class RideMetrics:
    """Figures of one or many runs (arrays of shape (batch,) or floats), SI units."""

    rms_body_accel: NDArray[np.float64]
    rms_deflection: NDArray[np.float64]
    rms_tire_load: NDArray[np.float64]
    peak_body_accel: NDArray[np.float64]
    peak_deflection: NDArray[np.float64]
    peak_tire_load: NDArray[np.float64]
    wk_rms_accel: NDArray[np.float64]
    vdv: NDArray[np.float64]
    contact_loss_fraction: NDArray[np.float64]

    def as_dict(self) -> dict[str, NDArray[np.float64]]:
        return asdict(self)


def ride_metrics(body_acceleration: ArrayLike, deflection: ArrayLike, tire_load: ArrayLike,
                 dt_s: float, static_wheel_load_N: float = (400.0 + 50.0) * 9.81,
                 settle_s: float = 0.0) -> RideMetrics:
    """
    All figures from time histories (time on the last axis).

    ``settle_s`` seconds at the start are dropped from every figure (the Wk
    filter still runs over them so it starts settled).
    """
    acc = np.asarray(body_acceleration, dtype=float)
    start = int(round(settle_s / dt_s))
    weighted = wk_weighted(acc, dt_s)[..., start:]
    acc = acc[..., start:]
    dfl = np.asarray(deflection, dtype=float)[..., start:]
    load = np.asarray(tire_load, dtype=float)[..., start:]
    return RideMetrics(
        rms_body_accel=rms(acc), rms_deflection=rms(dfl), rms_tire_load=rms(load),
        peak_body_accel=peak(acc), peak_deflection=peak(dfl), peak_tire_load=peak(load),
        wk_rms_accel=rms(weighted), vdv=vdv(weighted, dt_s),
        contact_loss_fraction=contact_loss_fraction(load, static_wheel_load_N))
