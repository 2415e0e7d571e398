# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Roads with two tracks for the full vehicle: ISO 8608 left and right, pothole, bump.

Every generator returns road heights (m) under the four wheels, in
:data:`~mr_damper_plant.full_vehicle.CORNERS` order, sampled every ``dt_s`` from t = 0 to
``duration_s``: shape (4, n_steps + 1), or (batch, 4, n_steps + 1) for several seeds.
The rear wheels run over the front tracks ``wheelbase / speed`` later (linear
interpolation between samples).

Coherence between the tracks: the isotropic road (Kamash and Robson 1978; Bogsjö 2007).
A road surface whose 2-D spectrum depends only on |kappa| and whose 1-D track PSD is
ISO 8608's G_d(n) ~ n^-2 has, for two parallel tracks ``B`` apart (the track width), the
real cross-spectrum ratio::

    rho(n) = G_LR(n) / G_d(n) = (2 pi n B) K_1(2 pi n B)

(the 2-D spectrum is ~|kappa|^-3; integrate it across the road with and without the
phase e^{i 2 pi m B}). The magnitude-squared coherence is rho^2: 1 for long waves, 0.36 at
2 pi n B = 1. The right track is synthesised per frequency as
``X_R = rho X_L + sqrt(1 - rho^2) X_I`` with X_I an independent realisation of the same
amplitude, so both tracks have the class's PSD in expectation and the model's coherence.

The first ``lead_m`` metres of road ahead of the rear axle are level and the profile fades
in over ``fade_m`` after the front axle (a raised cosine), so the car starts in its static
equilibrium on a level road.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np
from numpy.typing import NDArray
from scipy import special

from .roads import (_check_timing, _dip, _seeds, ISO8608_BAND, iso8608_gd_n0, ISO8608_N0,
                    ISO8608_WAVINESS, PotholeShape)

__all__ = ['isotropic_coherence', 'two_track_iso8608', 'two_track_pothole',
           'two_track_bump', 'make_two_track_road', 'TWO_TRACK_ROAD_NAMES', 'DEFAULT_FADE_M']

#: Distance (m) over which a random road fades in after the front axle.
DEFAULT_FADE_M = 5.0


def isotropic_coherence(spatial_frequency: NDArray[np.float64] | float, track_width_m: float
                        ) -> NDArray[np.float64]:
    """
    rho(n) = x K_1(x), x = 2 pi n B: the left-right cross-spectrum ratio (see module).

    ``spatial_frequency`` in cycles/m; 1 at n = 0. The magnitude-squared coherence is rho^2.
    """
    x = 2.0 * np.pi * np.asarray(spatial_frequency, dtype=float) * float(track_width_m)
    with np.errstate(invalid='ignore', divide='ignore'):
        rho = np.where(x > 0, x * special.k1(np.maximum(x, 1e-300)), 1.0)
    return np.clip(rho, 0.0, 1.0)


def _corners_from_tracks(left: NDArray[np.float64], right: NDArray[np.float64], n_steps: int,
                         dt_s: float, delay_s: float) -> NDArray[np.float64]:
    """(4, n + 1) from tracks sampled from the rear axle's t = 0 over n + delay samples."""
    time_s = np.arange(n_steps + 1) * dt_s
    track_t = np.arange(left.size) * dt_s
    out = np.empty((4, n_steps + 1))
    out[0] = np.interp(time_s + delay_s, track_t, left)
    out[1] = np.interp(time_s + delay_s, track_t, right)
    out[2] = np.interp(time_s, track_t, left)
    out[3] = np.interp(time_s, track_t, right)
    return out


def _fade(track_t: NDArray[np.float64], delay_s: float, fade_s: float) -> NDArray[np.float64]:
    phase = np.clip((track_t - delay_s) / fade_s, 0.0, 1.0)
    return 0.5 * (1.0 - np.cos(np.pi * phase))


def two_track_iso8608(road_class: str = 'C', speed_m_per_s: float = 20.0,
                      duration_s: float = 10.0, dt_s: float = 1e-3,
                      seed: int | Sequence[int] = 0, track_width_m: float = 1.55,
                      wheelbase_m: float = 2.6, band: tuple[float, float] = ISO8608_BAND,
                      fade_m: float = DEFAULT_FADE_M) -> NDArray[np.float64]:
    """
    Two correlated ISO 8608 tracks under four wheels (see the module).

    Parameters
    ----------
    road_class : {'A', ..., 'H'}
        ISO 8608 road class.
    speed_m_per_s, duration_s, dt_s : float
        Vehicle speed (m/s), length (s) and sample time (s) of the profile.
    seed : int or sequence of int
        One seed per realisation (two independent phase sets are drawn from it).
    track_width_m : float
        Distance B between the left and right tracks (m).
    wheelbase_m : float
        Front-to-rear delay is ``wheelbase_m / speed_m_per_s``.
    band : (float, float)
        Spatial band (cycles/m).
    fade_m : float
        Fade-in length (m) after the front axle; 0 = none (then the car does not start in
        equilibrium).

    Returns
    -------
    ndarray, shape (4, n_steps + 1) or (batch, 4, n_steps + 1)

    """
    n_steps = _check_timing(speed_m_per_s, duration_s, dt_s)
    if not (np.isfinite(track_width_m) and track_width_m > 0):
        raise ValueError(f'track_width_m must be > 0, got {track_width_m}')
    if not (np.isfinite(wheelbase_m) and wheelbase_m >= 0):
        raise ValueError(f'wheelbase_m must be >= 0, got {wheelbase_m}')
    delay_s = wheelbase_m / speed_m_per_s
    n_track = n_steps + int(np.ceil(delay_s / dt_s)) + 2
    lo, hi = band
    freqs = np.fft.rfftfreq(n_track, dt_s)
    df = 1.0 / (n_track * dt_s)
    spatial = freqs / speed_m_per_s
    in_band = (spatial >= lo) & (spatial <= hi) & (freqs > 0) & (freqs < 0.5 / dt_s)
    psd = np.zeros_like(freqs)
    psd[in_band] = (iso8608_gd_n0(road_class) * (spatial[in_band] / ISO8608_N0)
                    ** (-ISO8608_WAVINESS) / speed_m_per_s)
    amplitude = np.sqrt(2.0 * psd * df) * (n_track / 2.0)
    rho = isotropic_coherence(spatial, track_width_m)
    track_t = np.arange(n_track) * dt_s
    fade = (_fade(track_t, delay_s, fade_m / speed_m_per_s) if fade_m > 0
            else np.ones(n_track))
    seeds, batched = _seeds(seed)
    out = np.empty((len(seeds), 4, n_steps + 1))
    for row, s in enumerate(seeds):
        rng = np.random.default_rng(s)
        phase_l = rng.uniform(0.0, 2.0 * np.pi, freqs.size)
        phase_i = rng.uniform(0.0, 2.0 * np.pi, freqs.size)
        x_l = amplitude * np.exp(1j * phase_l)
        x_r = rho * x_l + np.sqrt(1.0 - rho ** 2) * amplitude * np.exp(1j * phase_i)
        left = np.fft.irfft(x_l, n=n_track)
        right = np.fft.irfft(x_r, n=n_track)
        # Level before the front axle's start, then a fade-in: a static start.
        left = (left - left[0]) * fade
        right = (right - right[0]) * fade
        out[row] = _corners_from_tracks(left, right, n_steps, dt_s, delay_s)
    return out if batched else out[0]


def two_track_pothole(speed_m_per_s: float = 20.0, duration_s: float = 10.0,
                      dt_s: float = 1e-3, seed: int | Sequence[int] = 0,
                      shape: PotholeShape = PotholeShape(), base_class: str | None = 'C',
                      side: str = 'left', track_width_m: float = 1.55,
                      wheelbase_m: float = 2.6) -> NDArray[np.float64]:
    """
    Return a one-sided pothole (excites roll), in the ``side`` track only.

    It lies on a two-track ISO road of ``base_class`` (None: flat). The front wheel enters
    it at ``shape.start_s``.
    """
    if side not in ('left', 'right'):
        raise ValueError(f"side must be 'left' or 'right', got {side!r}")
    n_steps = _check_timing(speed_m_per_s, duration_s, dt_s)
    delay_s = wheelbase_m / speed_m_per_s
    time_s = np.arange(n_steps + 1) * dt_s
    length_s = shape.length_m / speed_m_per_s
    holes = np.zeros((4, n_steps + 1))
    rows = (0, 2) if side == 'left' else (1, 3)
    holes[rows[0]] = -_dip(time_s, shape.start_s, length_s, shape.depth_m)
    holes[rows[1]] = -_dip(time_s, shape.start_s + delay_s, length_s, shape.depth_m)
    seeds, batched = _seeds(seed)
    if base_class is None:
        base = np.zeros((len(seeds), 4, n_steps + 1))
    else:
        base = two_track_iso8608(base_class, speed_m_per_s, duration_s, dt_s, seeds,
                                 track_width_m, wheelbase_m)
    out = base + holes
    return out if batched else out[0]


def two_track_bump(height_m: float = 0.05, length_m: float = 0.5, start_s: float = 1.0,
                   speed_m_per_s: float = 10.0, duration_s: float = 5.0, dt_s: float = 1e-3,
                   wheelbase_m: float = 2.6) -> NDArray[np.float64]:
    """Return a full-width (1 - cos) bump on a flat road (excites heave, pitch), (4, n + 1)."""
    n_steps = _check_timing(speed_m_per_s, duration_s, dt_s)
    if not (np.isfinite(height_m) and np.isfinite(length_m) and length_m > 0):
        raise ValueError('bump height_m must be finite and length_m > 0')
    time_s = np.arange(n_steps + 1) * dt_s
    length_s = length_m / speed_m_per_s
    front = _dip(time_s, start_s, length_s, height_m)
    rear = _dip(time_s, start_s + wheelbase_m / speed_m_per_s, length_s, height_m)
    return np.stack([front, front, rear, rear])


#: Road names of the full vehicle (the quarter car's names, two-track).
TWO_TRACK_ROAD_NAMES = tuple(f'iso8608_{c}' for c in 'ABCDEFGH') + ('pothole', 'bump', 'flat')


def make_two_track_road(name: str, speed_m_per_s: float, duration_s: float, dt_s: float,
                        seed: int | Sequence[int] = 0, track_width_m: float = 1.55,
                        wheelbase_m: float = 2.6) -> NDArray[np.float64]:
    """
    Two-track road by name (see :data:`TWO_TRACK_ROAD_NAMES`): (4, n + 1) or batched.

    ``pothole`` is one-sided (left), ``bump`` full width.
    """
    if name.startswith('iso8608_') and name in TWO_TRACK_ROAD_NAMES:
        return two_track_iso8608(name[-1], speed_m_per_s, duration_s, dt_s, seed,
                                 track_width_m, wheelbase_m)
    if name == 'pothole':
        return two_track_pothole(speed_m_per_s, duration_s, dt_s, seed,
                                 track_width_m=track_width_m, wheelbase_m=wheelbase_m)
    n_steps = _check_timing(speed_m_per_s, duration_s, dt_s)
    seeds, batched = _seeds(seed)
    if name == 'bump':
        profile = two_track_bump(speed_m_per_s=speed_m_per_s, duration_s=duration_s,
                                 dt_s=dt_s, wheelbase_m=wheelbase_m)
    elif name == 'flat':
        profile = np.zeros((4, n_steps + 1))
    else:
        raise ValueError(f'unknown road {name!r}; choose one of {list(TWO_TRACK_ROAD_NAMES)}')
    return np.tile(profile, (len(seeds), 1, 1)) if batched else profile
