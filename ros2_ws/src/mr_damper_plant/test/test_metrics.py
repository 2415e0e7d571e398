# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Ride metrics: ISO 2631-1 Wk weighting (analogue and digital), rms, peak, VDV, contact loss."""
from __future__ import annotations

from mr_damper_plant.metrics import (contact_loss_fraction, peak, ride_metrics, rms, vdv,
                                     wk_filter, wk_weighted, wk_weighting_magnitude)
import numpy as np
import pytest

#: ISO 2631-1:1997 Table 3, principal weighting Wk (factor x 1000 in the standard), by
#: one-third-octave band centre frequency (Hz).
ISO2631_WK = {
    0.1: 0.0312, 0.125: 0.0486, 0.16: 0.0790, 0.2: 0.121, 0.25: 0.182, 0.315: 0.263,
    0.4: 0.352, 0.5: 0.418, 0.63: 0.459, 0.8: 0.477, 1.0: 0.482, 1.25: 0.484, 1.6: 0.494,
    2.0: 0.531, 2.5: 0.631, 3.15: 0.804, 4.0: 0.967, 5.0: 1.039, 6.3: 1.054, 8.0: 1.036,
    10.0: 0.988, 12.5: 0.902, 16.0: 0.768, 20.0: 0.636, 25.0: 0.513, 31.5: 0.405,
    40.0: 0.314, 50.0: 0.246, 63.0: 0.186, 80.0: 0.132, 100.0: 0.0887,
}


def sine_amplitude(t, x, freq_hz):
    basis = np.column_stack([np.sin(2 * np.pi * freq_hz * t), np.cos(2 * np.pi * freq_hz * t)])
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    return float(np.hypot(*coef))


@pytest.mark.parametrize('freq_hz, weight', sorted(ISO2631_WK.items()))
def test_wk_magnitude_matches_iso2631_table(freq_hz, weight):
    assert float(wk_weighting_magnitude(freq_hz)) == pytest.approx(weight, rel=0.02)


def test_wk_magnitude_is_vectorised():
    f = np.array(sorted(ISO2631_WK))
    np.testing.assert_allclose(wk_weighting_magnitude(f), [ISO2631_WK[k] for k in f], rtol=0.02)


@pytest.mark.parametrize('freq_hz', [0.5, 1.0, 2.0, 4.0, 6.3, 8.0, 16.0, 31.5])
def test_digital_wk_filter_weights_a_sine_like_the_table(freq_hz):
    """Filter a 1 kHz sine causally; after settling its amplitude is the Wk weight."""
    dt, duration = 1e-3, 12.0
    t = np.arange(int(round(duration / dt))) * dt
    weighted = wk_weighted(2.0 * np.sin(2 * np.pi * freq_hz * t), dt)
    settled = t >= duration - 4.0  # an integer number of periods of every frequency here
    amplitude = sine_amplitude(t[settled], weighted[settled], freq_hz) / 2.0
    assert amplitude == pytest.approx(ISO2631_WK[freq_hz], rel=0.02)
    assert amplitude == pytest.approx(float(wk_weighting_magnitude(freq_hz)), rel=0.01)


def test_wk_filter_refuses_a_sample_rate_at_or_below_twice_100_hz():
    with pytest.raises(ValueError, match='fs_hz'):
        wk_filter(200.0)
    with pytest.raises(ValueError, match='fs_hz'):
        wk_filter(np.nan)
    assert wk_filter(1000.0).shape[1] == 6  # second-order sections


def test_wk_weighted_filters_each_row_of_a_batch_independently():
    dt = 1e-3
    t = np.arange(4000) * dt
    batch = np.stack([np.sin(2 * np.pi * 1.0 * t), np.sin(2 * np.pi * 8.0 * t)])
    out = wk_weighted(batch, dt)
    np.testing.assert_allclose(out[1], wk_weighted(batch[1], dt), rtol=0, atol=1e-14)
    assert rms(out[1, 2000:]) > 1.8 * rms(out[0, 2000:])  # 8 Hz weighs ~2x more than 1 Hz


# -- rms, peak, VDV ---------------------------------------------------------------------------
def test_rms_and_peak_of_known_signals():
    t = np.arange(0, 2.0, 1e-3)
    sine = 3.0 * np.sin(2 * np.pi * 5.0 * t)
    assert float(rms(sine)) == pytest.approx(3.0 / np.sqrt(2), rel=1e-9)
    assert float(peak(sine)) == pytest.approx(3.0, rel=1e-6)
    assert float(rms(np.full(10, -2.5))) == pytest.approx(2.5)
    assert float(peak([1.0, -4.0, 3.0])) == 4.0
    square = np.where(np.arange(1000) % 2, 1.0, -1.0)
    assert float(rms(square)) == pytest.approx(1.0)
    # time on the last axis, one figure per row
    np.testing.assert_allclose(rms(np.stack([sine, 2 * sine])), [3 / np.sqrt(2), 6 / np.sqrt(2)],
                               rtol=1e-9)
    np.testing.assert_array_equal(peak(np.array([[1.0, -3.0], [0.5, 0.25]])), [3.0, 0.5])


@pytest.mark.parametrize('amplitude, duration', [(1.0, 8.0), (2.5, 20.0)])
def test_vdv_of_a_sine_is_fourth_root_of_3T_over_8_times_amplitude(amplitude, duration):
    dt = 1e-3
    t = np.arange(int(round(duration / dt))) * dt
    a = amplitude * np.sin(2 * np.pi * 4.0 * t)
    assert float(vdv(a, dt)) == pytest.approx((3 * duration / 8) ** 0.25 * amplitude, rel=1e-6)


def test_vdv_of_a_constant_and_its_time_scaling():
    dt = 1e-3
    assert float(vdv(np.full(5000, 2.0), dt)) == pytest.approx(2.0 * 5.0 ** 0.25, rel=1e-9)
    # doubling the exposure multiplies VDV by 2^(1/4), unlike rms
    x = np.random.default_rng(0).normal(size=4000)
    assert float(vdv(np.tile(x, 2), dt)) == pytest.approx(2 ** 0.25 * float(vdv(x, dt)))


# -- contact loss -----------------------------------------------------------------------------
def test_contact_loss_fraction_counts_samples_where_the_tyre_lifts_off():
    static = 4414.5
    load = np.array([0.0, 1000.0, static, static + 1.0, -static, 5000.0, -100.0, 10.0])
    # lift-off where the dynamic load reaches the static one: 3 of 8 samples
    assert float(contact_loss_fraction(load, static)) == pytest.approx(3 / 8)
    assert float(contact_loss_fraction(-load, static)) == pytest.approx(1 / 8)  # -(-static)
    np.testing.assert_allclose(contact_loss_fraction(np.stack([load, np.zeros(8)]), static),
                               [3 / 8, 0.0])


def test_ride_metrics_drops_the_settling_time_and_reduces_the_batch():
    dt = 1e-3
    t = np.arange(0, 6.0, dt)
    clean = np.stack([np.sin(2 * np.pi * 4.0 * t), 2 * np.sin(2 * np.pi * 4.0 * t)])
    acc = clean.copy()
    acc[:, :1000] *= 20.0  # a much larger first second, to be dropped
    defl = np.stack([0.01 * np.cos(2 * np.pi * t)] * 2)
    defl[:, :1000] = 1.0
    load = np.stack([np.full(t.size, 100.0), np.where(t % 1.0 < 0.25, 5000.0, 0.0)])
    load[:, :1000] = 1e5
    m = ride_metrics(acc, defl, load, dt, static_wheel_load_N=4414.5, settle_s=1.0)
    np.testing.assert_allclose(m.rms_body_accel, [1 / np.sqrt(2), 2 / np.sqrt(2)], rtol=1e-6)
    np.testing.assert_allclose(m.peak_body_accel, [1.0, 2.0], rtol=1e-3)
    np.testing.assert_allclose(m.rms_deflection, 0.01 / np.sqrt(2), rtol=1e-6)
    np.testing.assert_allclose(m.peak_tire_load, [100.0, 5000.0])
    np.testing.assert_allclose(m.contact_loss_fraction, [0.0, 0.25], atol=1e-3)
    assert set(m.as_dict()) >= {'rms_body_accel', 'vdv', 'contact_loss_fraction'}
    # weighted figures: a 4 Hz sine is weighted by Wk(4 Hz) = 0.967
    w = ride_metrics(clean, defl, load, dt, settle_s=1.0)
    np.testing.assert_allclose(w.wk_rms_accel, np.array([1.0, 2.0]) * 0.967 / np.sqrt(2),
                               rtol=0.02)
    np.testing.assert_allclose(w.vdv, np.array([1.0, 2.0]) * 0.967 * (3 * 5.0 / 8) ** 0.25,
                               rtol=0.02)
