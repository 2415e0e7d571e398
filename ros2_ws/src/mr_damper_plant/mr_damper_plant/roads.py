# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Road profiles: ISO 8608 random roads, a potholed road and a single bump.

Every generator is deterministic by seed and returns road heights (m) sampled
every ``dt_s`` from t = 0 to ``duration_s`` inclusive, shape (n_steps + 1,)
or (batch, n_steps + 1) when several seeds are given.

ISO 8608 displacement PSD, spatial frequency n (cycles/m)::

    G_d(n) = G_d(n0) (n / n0)^(-w),  n0 = 0.1 cycles/m,  w = 2

with G_d(n0) the geometric mean of each class (A: 16e-6 m^3, x4 per class).
The profile is synthesised as a sum of harmonics with exact PSD amplitudes
and uniformly random phases (an inverse real FFT), so every realisation has
the class's spectrum in the band, not only its expectation.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = [
    'ISO8608_CLASSES', 'ISO8608_N0', 'ISO8608_BAND', 'iso8608_gd_n0',
    'iso8608_psd', 'iso8608_road', 'PotholeShape', 'pothole_road', 'bump_road', 'make_road',
    'ROAD_NAMES',
]

ISO8608_CLASSES = 'ABCDEFGH'
#: Reference spatial frequency (cycles/m).
ISO8608_N0 = 0.1
#: Spatial-frequency band (cycles/m) of ISO 8608's classification plots.
ISO8608_BAND = (0.011, 2.83)
#: Waviness exponent of the class definitions.
ISO8608_WAVINESS = 2.0


def iso8608_gd_n0(road_class: str) -> float:
    """Geometric-mean G_d(n0) (m^3) of an ISO 8608 class 'A'..'H'."""
    key = str(road_class).upper()
    if len(key) != 1 or key not in ISO8608_CLASSES:
        raise ValueError(f'road class must be one of {list(ISO8608_CLASSES)}, got {road_class!r}')
    return 16e-6 * 4.0 ** ISO8608_CLASSES.index(key)


def iso8608_psd(spatial_frequency: NDArray[np.float64] | float, road_class: str = 'C'
                ) -> NDArray[np.float64]:
    """One-sided displacement PSD G_d(n) (m^3) at spatial frequency n (cycles/m)."""
    n = np.asarray(spatial_frequency, dtype=float)
    return iso8608_gd_n0(road_class) * (n / ISO8608_N0) ** (-ISO8608_WAVINESS)


def _check_timing(speed_m_per_s: float, duration_s: float, dt_s: float) -> int:
    for name, value in (('speed_m_per_s', speed_m_per_s), ('duration_s', duration_s),
                        ('dt_s', dt_s)):
        if not (np.isfinite(value) and value > 0):
            raise ValueError(f'{name} must be a finite number > 0, got {value}')
    n_steps = int(round(duration_s / dt_s))
    if n_steps < 2:
        raise ValueError(f'duration_s / dt_s must give at least 2 steps, got {n_steps}')
    return n_steps


def _seeds(seed: int | Sequence[int]) -> tuple[list[int], bool]:
    if np.ndim(seed) == 0:
        return [int(seed)], False
    return [int(s) for s in seed], True


def iso8608_road(road_class: str = 'C', speed_m_per_s: float = 20.0, duration_s: float = 10.0,
                 dt_s: float = 1e-3, seed: int | Sequence[int] = 0,
                 band: tuple[float, float] = ISO8608_BAND) -> NDArray[np.float64]:
    """
    Random road of an ISO 8608 class driven at constant speed.

    Parameters
    ----------
    road_class : {'A', ..., 'H'}
        ISO 8608 road class.
    speed_m_per_s : float
        Vehicle speed v; the temporal PSD is G_d(f / v) / v.
    duration_s, dt_s : float
        Length and sample time of the profile.
    seed : int or sequence of int
        One seed per realisation; a sequence gives shape (len(seed), n + 1).
    band : (float, float)
        Spatial-frequency band (cycles/m) holding the road's power.

    Returns
    -------
    ndarray, shape (n_steps + 1,) or (batch, n_steps + 1)
        Road height (m), starting at 0 m.

    """
    n_steps = _check_timing(speed_m_per_s, duration_s, dt_s)
    lo, hi = band
    if not (0 < lo < hi):
        raise ValueError(f'band must satisfy 0 < low < high (cycles/m), got {band}')
    gd_n0 = iso8608_gd_n0(road_class)
    n_fft = n_steps + 1
    freqs = np.fft.rfftfreq(n_fft, dt_s)  # Hz
    df = 1.0 / (n_fft * dt_s)
    spatial = freqs / speed_m_per_s
    in_band = (spatial >= lo) & (spatial <= hi) & (freqs > 0) & (freqs < 0.5 / dt_s)
    temporal_psd = np.zeros_like(freqs)
    temporal_psd[in_band] = (gd_n0 * (spatial[in_band] / ISO8608_N0) ** (-ISO8608_WAVINESS)
                             / speed_m_per_s)
    amplitude = np.sqrt(2.0 * temporal_psd * df)  # of each cosine
    seeds, batched = _seeds(seed)
    roads = np.empty((len(seeds), n_fft))
    for row, s in enumerate(seeds):
        phase = np.random.default_rng(s).uniform(0.0, 2.0 * np.pi, freqs.size)
        spectrum = amplitude * np.exp(1j * phase) * (n_fft / 2.0)
        profile = np.fft.irfft(spectrum, n=n_fft)
        roads[row] = profile - profile[0]
    return roads if batched else roads[0]


@dataclass(frozen=True)
class PotholeShape:
    """
    A pothole: a smooth (1 - cos) dip of ``depth_m`` over ``length_m`` along the road.

    It is entered at ``start_s`` seconds into the run. The defaults, 60 mm deep and 0.6 m long
    at 2 s, are a common urban pothole; the paper's Figure 19 does not give its numbers.
    """

    depth_m: float = 0.06
    length_m: float = 0.6
    start_s: float = 2.0

    def __post_init__(self) -> None:
        for name in ('depth_m', 'length_m'):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f'pothole {name} must be a finite number > 0, got {value}')
        if not (np.isfinite(self.start_s) and self.start_s >= 0):
            raise ValueError(f'pothole start_s must be >= 0 s, got {self.start_s}')


def _dip(time_s: NDArray[np.float64], start_s: float, length_s: float, height_m: float
         ) -> NDArray[np.float64]:
    phase = np.clip((time_s - start_s) / length_s, 0.0, 1.0)
    return height_m * 0.5 * (1.0 - np.cos(2.0 * np.pi * phase))


def pothole_road(speed_m_per_s: float = 20.0, duration_s: float = 10.0, dt_s: float = 1e-3,
                 seed: int | Sequence[int] = 0, shape: PotholeShape = PotholeShape(),
                 base_class: str | None = 'C', base_scale: float = 1.0) -> NDArray[np.float64]:
    """
    Return a potholed road: an ISO 8608 road of ``base_class`` (None: flat) with one pothole.

    ``base_scale`` multiplies the base road's heights, i.e. its G_d(n0) is
    ``base_scale ** 2`` times the class's (the study's Table 5 fit uses it).
    """
    if not (np.isfinite(base_scale) and base_scale >= 0):
        raise ValueError(f'base_scale must be a finite number >= 0, got {base_scale}')
    n_steps = _check_timing(speed_m_per_s, duration_s, dt_s)
    time_s = np.arange(n_steps + 1) * dt_s
    hole = -_dip(time_s, shape.start_s, shape.length_m / speed_m_per_s, shape.depth_m)
    if base_class is None:
        seeds, batched = _seeds(seed)
        return np.tile(hole, (len(seeds), 1)) if batched else hole
    return base_scale * iso8608_road(base_class, speed_m_per_s, duration_s, dt_s, seed) + hole


def bump_road(height_m: float = 0.05, length_m: float = 0.5, start_s: float = 1.0,
              speed_m_per_s: float = 10.0, duration_s: float = 5.0, dt_s: float = 1e-3
              ) -> NDArray[np.float64]:
    """Return a single (1 - cos) bump on a flat road."""
    n_steps = _check_timing(speed_m_per_s, duration_s, dt_s)
    if not (np.isfinite(height_m) and np.isfinite(length_m) and length_m > 0):
        raise ValueError('bump height_m must be finite and length_m > 0')
    time_s = np.arange(n_steps + 1) * dt_s
    return _dip(time_s, start_s, length_m / speed_m_per_s, height_m)


#: Road names the study, the simulator and the plant node accept.
ROAD_NAMES = tuple(f'iso8608_{c}' for c in ISO8608_CLASSES) + ('pothole', 'bump', 'flat')


def make_road(name: str, speed_m_per_s: float, duration_s: float, dt_s: float,
              seed: int | Sequence[int] = 0) -> NDArray[np.float64]:
    """Road by name (see :data:`ROAD_NAMES`)."""
    if name.startswith('iso8608_') and name in ROAD_NAMES:
        return iso8608_road(name[-1], speed_m_per_s, duration_s, dt_s, seed)
    if name == 'pothole':
        return pothole_road(speed_m_per_s, duration_s, dt_s, seed)
    n_steps = _check_timing(speed_m_per_s, duration_s, dt_s)
    seeds, batched = _seeds(seed)
    if name == 'bump':
        profile = bump_road(speed_m_per_s=speed_m_per_s, duration_s=duration_s, dt_s=dt_s)
    elif name == 'flat':
        profile = np.zeros(n_steps + 1)
    else:
        raise ValueError(f'unknown road {name!r}; choose one of {list(ROAD_NAMES)}')
    return np.tile(profile, (len(seeds), 1)) if batched else profile
