# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Road profiles: determinism, ISO 8608 spectra and classes, pothole, bump, argument checks."""
from __future__ import annotations

from mr_damper_plant.roads import bump_road, iso8608_road, make_road, pothole_road, PotholeShape
import numpy as np
import pytest
from scipy import signal

#: ISO 8608 geometric-mean G_d(n0 = 0.1 cycles/m) of each class (m^3), from the standard.
ISO8608_GD_N0 = {'A': 16e-6, 'B': 64e-6, 'C': 256e-6, 'D': 1024e-6, 'E': 4096e-6}


def iso_psd(n, road_class):
    return ISO8608_GD_N0[road_class] * (np.asarray(n) / 0.1) ** -2.0


def spatial_psd(profile, speed, dt, segment_m=1000.0):
    """Welch estimate of the temporal PSD, converted to spatial: G_d(n) = G(f) v, n = f / v."""
    f, psd = signal.welch(profile, fs=1.0 / dt, nperseg=int(round(segment_m / speed / dt)))
    return f / speed, psd * speed


def octave_ratios(n, measured, road_class, edges):
    """Mean measured PSD over mean ISO PSD in each band [edges[i], edges[i+1])."""
    out = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        m = (n >= lo) & (n < hi)
        assert m.sum() >= 5
        out.append(measured[m].mean() / iso_psd(n[m], road_class).mean())
    return np.array(out)


#: Octaves from 0.0125 to 1.6 cycles/m and a last band to 2.8, all inside ISO 8608's band.
BANDS = np.concatenate([0.0125 * 2.0 ** np.arange(8), [2.8]])


def test_same_seed_same_road_and_different_seed_different_road():
    a = iso8608_road('C', 20.0, 2.0, 1e-3, seed=5)
    b = iso8608_road('C', 20.0, 2.0, 1e-3, seed=5)
    c = iso8608_road('C', 20.0, 2.0, 1e-3, seed=6)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 1e-3
    batch = iso8608_road('C', 20.0, 2.0, 1e-3, seed=[5, 6])
    assert batch.shape == (2, a.size)
    np.testing.assert_array_equal(batch[0], a)
    np.testing.assert_array_equal(batch[1], c)


def test_road_shape_and_start():
    road = iso8608_road('B', 15.0, 3.0, 2e-3, seed=1)
    assert road.shape == (1501,)
    assert road[0] == 0.0
    assert np.all(np.isfinite(road))


@pytest.mark.parametrize('road_class', ['A', 'C', 'E'])
@pytest.mark.parametrize('speed', [10.0, 25.0])
def test_iso8608_psd_matches_class_within_15_percent_over_the_band(road_class, speed):
    dt = 2e-3
    seed = 'ACE'.index(road_class) * 10 + int(speed)
    road = iso8608_road(road_class, speed, 4000.0 / speed, dt, seed=seed)
    n, measured = spatial_psd(road, speed, dt)
    ratios = octave_ratios(n, measured, road_class, BANDS)
    assert np.all(np.abs(ratios - 1.0) < 0.15), ratios


def test_psd_is_empty_outside_the_iso_band():
    speed, dt = 20.0, 2e-3
    road = iso8608_road('C', speed, 4000.0 / speed, dt, seed=2)
    n, measured = spatial_psd(road, speed, dt)
    above = (n > 4.0) & (n < 0.4 / dt / speed)
    assert measured[above].max() < 1e-4 * iso_psd(2.8, 'C')


def test_road_variance_equals_the_integral_of_the_class_psd():
    """sigma^2 = G_d(n0) n0^2 (1/n_lo - 1/n_hi) over the band 0.011..2.83 cycles/m."""
    speed = 20.0
    road = iso8608_road('D', speed, 200.0, 2e-3, seed=4)  # 4 km: the band's low end resolved
    expected = ISO8608_GD_N0['D'] * 0.1 ** 2 * (1 / 0.011 - 1 / 2.83)
    assert np.var(road) == pytest.approx(expected, rel=0.03)


@pytest.mark.parametrize('low, high', [('A', 'B'), ('B', 'C'), ('C', 'D'), ('D', 'E')])
def test_adjacent_classes_differ_by_4_in_psd(low, high):
    speed, dt = 20.0, 2e-3
    n, p_low = spatial_psd(iso8608_road(low, speed, 200.0, dt, seed=1), speed, dt)
    _, p_high = spatial_psd(iso8608_road(high, speed, 200.0, dt, seed=2), speed, dt)
    m = (n >= 0.02) & (n <= 2.8)
    assert p_high[m].mean() / p_low[m].mean() == pytest.approx(4.0, rel=0.15)
    # the same seed gives the same phases: exactly twice the height, four times the power
    same = iso8608_road(high, speed, 20.0, dt, seed=1)
    np.testing.assert_allclose(same, 2.0 * iso8608_road(low, speed, 20.0, dt, seed=1),
                               rtol=1e-12, atol=1e-15)


def test_road_class_is_case_insensitive():
    np.testing.assert_array_equal(iso8608_road('c', 20.0, 1.0, 1e-3, seed=0),
                                  iso8608_road('C', 20.0, 1.0, 1e-3, seed=0))


# -- pothole and bump -------------------------------------------------------------------------
@pytest.mark.parametrize('depth, length, start, speed', [(0.06, 0.6, 2.0, 20.0),
                                                         (0.1, 1.5, 0.5, 8.0)])
def test_pothole_depth_length_and_position_are_as_parametrised(depth, length, start, speed):
    dt = 1e-3
    shape = PotholeShape(depth_m=depth, length_m=length, start_s=start)
    road = pothole_road(speed, 4.0, dt, shape=shape, base_class=None)
    t = np.arange(road.size) * dt
    assert road.min() == pytest.approx(-depth, rel=1e-4)
    assert np.all(road <= 0.0)
    inside = road < 0.0
    # the dip is zero at its ends, so it spans from the sample before the first one below 0
    # to the sample after the last one
    start_m, end_m = (t[inside][0] - dt) * speed, (t[inside][-1] + dt) * speed
    assert start_m == pytest.approx(start * speed, abs=speed * dt)
    assert end_m - start_m == pytest.approx(length, abs=speed * dt)
    deepest = t[np.argmin(road)]
    assert deepest == pytest.approx(start + 0.5 * length / speed, abs=dt)
    # smooth (1 - cos) dip: half depth a quarter of the way in, symmetric about the middle
    dip = t[inside]
    quarter = dip[np.argmin(np.abs(dip - (start + 0.25 * length / speed)))]
    phase = (quarter - start) * speed / length
    assert road[int(round(quarter / dt))] == pytest.approx(
        -depth * 0.5 * (1 - np.cos(2 * np.pi * phase)), rel=1e-6)
    assert abs(phase - 0.25) <= speed * dt / length
    expected = -depth * 0.5 * (1 - np.cos(2 * np.pi * (t[inside] - start) * speed / length))
    np.testing.assert_allclose(road[inside], expected, rtol=1e-9, atol=1e-12)


def test_pothole_on_a_random_road_adds_the_dip_to_that_road():
    shape = PotholeShape(depth_m=0.05, length_m=0.8, start_s=1.0)
    road = pothole_road(15.0, 3.0, 1e-3, seed=3, shape=shape, base_class='C')
    base = iso8608_road('C', 15.0, 3.0, 1e-3, seed=3)
    hole = pothole_road(15.0, 3.0, 1e-3, shape=shape, base_class=None)
    np.testing.assert_allclose(road, base + hole, rtol=0, atol=1e-15)
    batch = pothole_road(15.0, 3.0, 1e-3, seed=[1, 2], shape=shape, base_class=None)
    assert batch.shape == (2, hole.size)
    np.testing.assert_array_equal(batch[1], hole)


def test_bump_height_length_and_position():
    height, length, start, speed, dt = 0.08, 0.4, 1.0, 10.0, 1e-3
    road = bump_road(height, length, start, speed, 3.0, dt)
    t = np.arange(road.size) * dt
    assert road.max() == pytest.approx(height, rel=1e-4)
    assert t[np.argmax(road)] == pytest.approx(start + 0.5 * length / speed, abs=dt)
    raised = road > 0
    extent_m = (t[raised][-1] - t[raised][0] + 2 * dt) * speed
    assert extent_m == pytest.approx(length, abs=speed * dt)
    assert np.all(road[t < start] == 0) and np.all(road[t > start + length / speed] == 0)


def test_make_road_by_name():
    np.testing.assert_array_equal(make_road('iso8608_E', 12.0, 2.0, 1e-3, seed=4),
                                  iso8608_road('E', 12.0, 2.0, 1e-3, seed=4))
    flat = make_road('flat', 12.0, 2.0, 1e-3, seed=[1, 2, 3])
    assert flat.shape == (3, 2001) and not flat.any()
    bump = make_road('bump', 12.0, 2.0, 1e-3)
    assert bump.max() > 0.0 and bump.min() == 0.0
    assert make_road('pothole', 12.0, 3.0, 1e-3).min() < -0.03


# -- bad arguments ----------------------------------------------------------------------------
@pytest.mark.parametrize('call, name', [
    (lambda: iso8608_road('Z'), r'road.class'),
    (lambda: iso8608_road('CC'), r'road.class'),
    (lambda: iso8608_road('C', speed_m_per_s=-5.0), 'speed_m_per_s'),
    (lambda: iso8608_road('C', speed_m_per_s=np.nan), 'speed_m_per_s'),
    (lambda: iso8608_road('C', duration_s=0.0), 'duration_s'),
    (lambda: iso8608_road('C', duration_s=1e-3, dt_s=1e-3), 'duration_s'),
    (lambda: iso8608_road('C', dt_s=0.0), 'dt_s'),
    (lambda: iso8608_road('C', band=(2.0, 1.0)), 'band'),
    (lambda: pothole_road(speed_m_per_s=0.0), 'speed_m_per_s'),
    (lambda: pothole_road(duration_s=-1.0), 'duration_s'),
    (lambda: PotholeShape(depth_m=-0.05), 'depth_m'),
    (lambda: PotholeShape(length_m=0.0), 'length_m'),
    (lambda: PotholeShape(start_s=-1.0), 'start_s'),
    (lambda: bump_road(length_m=0.0), 'length_m'),
    (lambda: bump_road(speed_m_per_s=-1.0), 'speed_m_per_s'),
    (lambda: bump_road(duration_s=0.0), 'duration_s'),
    (lambda: make_road('cobbles', 10.0, 1.0, 1e-3), 'cobbles'),
    (lambda: make_road('iso8608_Q', 10.0, 1.0, 1e-3), 'iso8608_Q'),
])
def test_bad_arguments_raise_value_error_naming_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()
