# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Control laws: the fuzzy surface against scikit-fuzzy, the rules, skyhook quadrants, safety."""
import math

from mr_damper_plant.damper import BoucWenDamper
from mr_suspension_control.laws.controllers import (BandSkyhookController, FuzzySkyhookController,
                                                    passive_force_estimate, PassiveController,
                                                    SkyhookController)
from mr_suspension_control.laws.fuzzy import default_surface, RULE_TABLE, skfuzzy_output
from mr_suspension_control.laws.kernels import band_request, band_vector
from mr_suspension_control.laws.registry import make_controller
import numpy as np
import pytest


@pytest.fixture(scope='module')
def damper():
    return BoucWenDamper()


def test_surface_matches_skfuzzy_within_0p01():
    surface = default_surface()
    rng = np.random.default_rng(0)
    body = rng.uniform(-1.2, 1.2, 2000)
    relative = rng.uniform(-1.2, 1.2, 2000)
    difference = np.abs(surface(body, relative) - skfuzzy_output(body, relative))
    assert difference.max() < 0.01


def test_surface_follows_table_3_at_the_set_peaks():
    surface = default_surface()
    centroid = {'ZE': 1 / 9, 'S': 1 / 3, 'M': 2 / 3, 'B': 8 / 9}
    peaks = (-1.0, -0.5, 0.0, 0.5, 1.0)
    for i, body in enumerate(peaks):
        for j, relative in enumerate(peaks):
            assert surface(body, relative) == pytest.approx(centroid[RULE_TABLE[i][j]], abs=0.01)


def test_surface_is_symmetric_and_bounded():
    surface = default_surface()
    np.testing.assert_allclose(surface.values, surface.values[::-1, ::-1], atol=1e-9)
    assert surface.values.min() > 0.1 and surface.values.max() < 0.9


def test_passive_is_zero_current():
    out = PassiveController().compute(np.ones(4), np.zeros(4), np.ones(4), np.zeros(4))
    np.testing.assert_array_equal(out, 0.0)


def test_skyhook_switches_on_in_the_skyhook_quadrant():
    law = SkyhookController(on_current_A=0.8)
    v_s = np.array([1.0, 1.0, -1.0, -1.0, np.nan])
    v_rel = np.array([0.5, -0.5, -0.5, 0.5, 0.5])
    np.testing.assert_array_equal(law.compute(v_s, 0 * v_s, v_rel, 0 * v_s),
                                  [0.8, 0.0, 0.8, 0.0, 0.0])


def test_fuzzy_request_is_base_force_plus_scaled_skyhook_term(damper):
    law = FuzzySkyhookController(damper, k_a=2.0, k_v=3.0, k_u=1.5)
    v_s = np.array([0.1, -0.2, 0.3])
    stroke = np.array([0.002, -0.001, 0.0])
    v_rel = np.array([0.05, 0.1, -0.2])
    u = default_surface()(2.0 * v_s, 3.0 * v_rel)
    expected = passive_force_estimate(damper, stroke, v_rel) + 1.5 * u * 2000.0 * v_rel
    np.testing.assert_allclose(law.compute(v_s, stroke, v_rel, 0 * v_s), expected)


def test_fuzzy_law_refuses_bad_gains_and_masks_non_finite_input(damper):
    with pytest.raises(ValueError, match='k_u'):
        FuzzySkyhookController(damper, k_u=-1.0)
    law = FuzzySkyhookController(damper)
    out = law.compute(np.array([np.inf, 0.1]), np.zeros(2), np.array([0.1, np.nan]), np.zeros(2))
    np.testing.assert_array_equal(out, 0.0)


def test_band_skyhook_stays_inside_the_quasi_static_band(damper):
    law = BandSkyhookController(damper, skyhook_damping_N_s_per_m=1e6)
    rng = np.random.default_rng(1)
    v_s, v_rel, stroke = rng.normal(0, 0.3, (3, 500))
    request = law.compute(v_s, stroke, v_rel, 0 * v_s)
    low = passive_force_estimate(damper, stroke, v_rel)
    c = damper.coefficients(1.0)
    high = c.c0_N_s_per_m * v_rel + c.k0_N_per_m * stroke + c.alpha_N * c.z_saturation * \
        np.tanh(v_rel / 0.005)
    assert np.all(request >= np.minimum(low, high) - 1e-9)
    assert np.all(request <= np.maximum(low, high) + 1e-9)
    # An off-quadrant sample asks for exactly the least force.
    off = v_s * v_rel < 0
    np.testing.assert_allclose(request[off], low[off])


def test_band_skyhook_without_negative_stiffness_is_the_plain_sky_groundhook(damper):
    """k_neg = 0 gives, bit for bit, the clipped sky/groundhook request of before."""
    rng = np.random.default_rng(7)
    v_s, v_rel, stroke = rng.normal(0, 0.3, (3, 500))
    stroke *= 0.05
    r, c_sky, c_gnd = 0.64, 8500.0, 300.0
    v_w = v_s - v_rel / r
    low = damper.quasi_static_force(False, stroke, v_rel)
    high = damper.quasi_static_force(True, stroke, v_rel)
    plain = np.clip((c_sky * v_s - c_gnd * v_w) / r, np.minimum(low, high),
                    np.maximum(low, high))
    law = BandSkyhookController(damper, skyhook_damping_N_s_per_m=c_sky,
                                groundhook_damping_N_s_per_m=c_gnd, installation_ratio=r)
    assert law.negative_stiffness_N_per_m == 0.0
    np.testing.assert_array_equal(law.compute(v_s, stroke, v_rel, 0 * v_s), plain)
    # The compiled path against the former kernel's arithmetic, written out in Python.
    band = band_vector(damper)

    def edge(o, x, v):
        return band[o] * v + band[o + 1] * x + band[o + 2] * math.tanh(v / band[6])

    for a, x, v in zip(v_s, stroke, v_rel):
        target = (c_sky * a - c_gnd * (a - v / r)) / r
        lo, hi = edge(0, x, v), edge(3, x, v)
        assert law.compute_one(a, x, v) == min(max(target, min(lo, hi)), max(lo, hi))
        assert band_request(band, c_sky, c_gnd, 0.0, r, a, x, v) == law.compute_one(a, x, v)


def test_band_skyhook_negative_stiffness_takes_k_x_off_the_request(damper):
    """Inside the band the request is the sky/groundhook force less k_neg x, then clipped."""
    rng = np.random.default_rng(8)
    v_s, v_rel, stroke = rng.normal(0, 0.3, (3, 500))
    stroke *= 0.05
    plain = BandSkyhookController(damper, skyhook_damping_N_s_per_m=1e9)
    stiff = BandSkyhookController(damper, skyhook_damping_N_s_per_m=1e9,
                                  negative_stiffness_N_per_m=6e4)
    # Huge c_sky: both sit on a band edge, the same edge, whatever the stroke term.
    np.testing.assert_array_equal(plain.compute(v_s, stroke, v_rel, 0 * v_s),
                                  stiff.compute(v_s, stroke, v_rel, 0 * v_s))
    law = BandSkyhookController(damper, skyhook_damping_N_s_per_m=0.0,
                                negative_stiffness_N_per_m=6e4)
    request = law.compute(v_s, stroke, v_rel, 0 * v_s)
    low = damper.quasi_static_force(False, stroke, v_rel)
    high = damper.quasi_static_force(True, stroke, v_rel)
    np.testing.assert_allclose(request, np.clip(-6e4 * stroke, np.minimum(low, high),
                                                np.maximum(low, high)), rtol=1e-12)
    assert np.any(request != low)


def test_make_controller_knows_every_law_and_refuses_others(damper):
    for law in ('passive', 'skyhook', 'fuzzy', 'clipped_optimal', 'band_skyhook'):
        assert make_controller(law, damper).output in ('current', 'force')
    with pytest.raises(ValueError, match='unknown law'):
        make_controller('sky-hook', damper)


@pytest.mark.parametrize('law, gains', [
    ('fuzzy', {'k_a': 4.0, 'k_v': 2.0, 'k_u': 1.7}),
    ('band_skyhook', {'skyhook_damping_N_s_per_m': 7000.0, 'groundhook_damping_N_s_per_m': 900.0,
                      'installation_ratio': 0.64}),
    ('band_skyhook', {'skyhook_damping_N_s_per_m': 7000.0, 'groundhook_damping_N_s_per_m': 900.0,
                      'negative_stiffness_N_per_m': 58000.0, 'installation_ratio': 0.64}),
])
def test_compiled_one_sample_path_equals_the_vectorised_law(damper, law, gains):
    controller = make_controller(law, damper, **gains)
    rng = np.random.default_rng(3)
    v_s, stroke, rate = rng.normal(0.0, 0.3, (3, 400))
    stroke *= 0.05
    batch = controller.compute(v_s, stroke, rate, 0 * v_s)
    one = np.array([controller.compute(np.array([a]), np.array([b]), np.array([c]),
                                       np.zeros(1))[0] for a, b, c in zip(v_s, stroke, rate)])
    np.testing.assert_allclose(one, batch, rtol=1e-12, atol=1e-9)
    assert controller.compute(np.array([np.nan]), np.zeros(1), np.ones(1), np.zeros(1))[0] == 0.0
