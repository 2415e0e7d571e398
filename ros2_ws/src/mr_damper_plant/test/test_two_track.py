# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Two-track roads: PSD of each track and left-right coherence against the model, delays."""
from __future__ import annotations

from mr_damper_plant.roads import iso8608_psd
from mr_damper_plant.two_track import (isotropic_coherence, make_two_track_road,
                                       two_track_bump, two_track_iso8608, two_track_pothole)
import numpy as np
import pytest
from scipy import signal

SPEED, DT, B, L = 20.0, 2e-3, 1.55, 2.6


def test_psd_of_each_track_and_their_coherence_match_the_model():
    road = two_track_iso8608('C', SPEED, 400.0, DT, seed=11, track_width_m=B, wheelbase_m=L)
    nper = int(round(200.0 / SPEED / DT))  # 200 m segments: 0.005 cycles/m resolution
    f, g_l = signal.welch(road[0], fs=1 / DT, nperseg=nper)
    _, g_r = signal.welch(road[1], fs=1 / DT, nperseg=nper)
    _, coh = signal.coherence(road[0], road[1], fs=1 / DT, nperseg=nper)
    n = f / SPEED
    edges = 0.02 * 2.0 ** np.arange(7)  # 0.02 .. 1.28 cycles/m, octaves
    for lo, hi in zip(edges[:-1], edges[1:]):
        band = (n >= lo) & (n < hi)
        model = iso8608_psd(n[band], 'C').mean()
        for g in (g_l, g_r):
            assert g[band].mean() * SPEED / model == pytest.approx(1.0, abs=0.15), (lo, hi)
    # Coherence where the model has some (rho^2 >= 0.2); estimator bias is ~1/segments.
    model_coh = isotropic_coherence(n, B) ** 2
    edges = np.array([0.01, 0.02, 0.04, 0.06, 0.08, 0.1, 0.12])
    checked = 0
    for lo, hi in zip(edges[:-1], edges[1:]):
        band = (n >= lo) & (n < hi)
        if model_coh[band].mean() < 0.2:
            continue
        checked += 1
        assert coh[band].mean() / model_coh[band].mean() == pytest.approx(1.0, abs=0.15), \
            (lo, hi)
    assert checked >= 4


def test_isotropic_coherence_limits():
    assert isotropic_coherence(0.0, B) == 1.0
    assert isotropic_coherence(1.0 / (2 * np.pi * B), B) == pytest.approx(0.6019, abs=1e-4)
    assert isotropic_coherence(2.0, B) < 1e-3


def test_rear_wheels_see_the_front_tracks_a_wheelbase_later():
    road = two_track_iso8608('C', SPEED, 5.0, 1e-3, seed=1, wheelbase_m=L)
    lag = int(round(L / SPEED / 1e-3))  # 130 samples, exact here
    assert np.allclose(road[2, lag:], road[0, :-lag], atol=1e-12)
    assert np.allclose(road[3, lag:], road[1, :-lag], atol=1e-12)
    assert np.all(road[:, 0] == 0.0)  # a level, static start under all four wheels


def test_pothole_is_one_sided_and_bump_full_width():
    hole = two_track_pothole(10.0, 4.0, 1e-3, base_class=None, wheelbase_m=L)
    assert hole[0].min() == pytest.approx(-0.06, abs=1e-4) and hole[2].min() < -0.059
    assert np.all(hole[[1, 3]] == 0.0)
    assert np.argmin(hole[2]) - np.argmin(hole[0]) == int(round(L / 10.0 / 1e-3))
    bump = two_track_bump(wheelbase_m=L)
    assert np.array_equal(bump[0], bump[1]) and np.array_equal(bump[2], bump[3])
    assert bump[0].max() == pytest.approx(0.05, abs=1e-4)


def test_same_seed_same_road_and_batches():
    a = make_two_track_road('iso8608_C', SPEED, 1.0, 1e-3, seed=5)
    b = make_two_track_road('iso8608_C', SPEED, 1.0, 1e-3, seed=[5, 6])
    assert b.shape == (2, 4, 1001) and np.array_equal(a, b[0])
    assert not np.allclose(b[0], b[1])
    with pytest.raises(ValueError, match='unknown road'):
        make_two_track_road('cobbles', SPEED, 1.0, 1e-3)
