# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The inverse's figures beyond the paper's: |dF/dI| and per road class.

Small deterministic cases: a one-sample current perturbation checks the
sensitivity against the forward model's force, and the per-class figures. The
closed-loop and law-driven cases need the control laws: they are in the
repository's ``tests/test_inverse_training.py``.
"""
from __future__ import annotations

from dataclasses import replace

from mr_damper_plant import BoucWenDamper, load_damper
from mr_inverse_model.training.dataset import (generate_split, road_class_scenarios,
                                               ROAD_CLASSES, Scenario)
from mr_inverse_model.training.evaluation import (constant_weights, current_sensitivity,
                                                  error_by_sensitivity, evaluate_by_road_class,
                                                  evaluate_weights, produced_force, weighted_rms)
import numpy as np
import pytest


@pytest.fixture(scope='module')
def split():
    """Two runs of 1.2 s on different classes and ratios."""
    return generate_split((Scenario('C', 20.0, 1.0, 41), Scenario('E', 30.0, 0.63, 42)), 1.2)


def test_sensitivity_is_the_forward_models_one_sample_derivative(split):
    """Perturbing one sample's current moves that sample's force by |dF/dI| times the step."""
    sensitivity = current_sensitivity(split, step_A=1e-4)
    assert sensitivity.shape == split.force_N.shape and np.all(np.isfinite(sensitivity))
    assert np.all(sensitivity >= 0.0) and np.median(sensitivity) > 30.0
    rows = np.arange(split.n_runs)
    for k in (5, 300, 1100):
        current = np.clip(split.current_A[:, k], 1e-3, 1.0 - 1e-3)
        base = split.current_A.copy()
        base[rows, k] = current
        up, down = base.copy(), base.copy()
        up[rows, k] += 1e-4
        down[rows, k] -= 1e-4
        moved = (produced_force(split, up) - produced_force(split, down))[rows, k] / 2e-4
        lifted = replace(split, current_A=base)
        np.testing.assert_allclose(current_sensitivity(lifted, step_A=1e-4)[rows, k],
                                   np.abs(moved), rtol=1e-4, atol=1e-3)


def test_weighted_error_and_bands_on_known_errors():
    sensitivity = np.array([10.0, 20.0, 50.0, 200.0, 400.0])
    error = np.array([0.3, 0.3, 0.1, 0.01, 0.01])
    # sqrt(sum w e^2 / sum w) by hand.
    expected = np.sqrt((10 * 0.09 + 20 * 0.09 + 50 * 0.01 + 600 * 1e-4) / 680.0)
    assert weighted_rms(error, sensitivity) == pytest.approx(expected, rel=1e-12)
    assert weighted_rms(np.full(5, 0.2), sensitivity) == pytest.approx(0.2, rel=1e-12)
    bands = error_by_sensitivity(error, sensitivity)
    assert [b['fraction'] for b in bands] == [0.4, 0.2, 0.4]
    assert [b['rms_current_error_A'] for b in bands] == pytest.approx([0.3, 0.1, 0.01])
    assert bands[-1]['abs_dF_dI_N_per_A'] == [100.0, None]


def test_constant_current_model_has_the_errors_of_that_constant(split):
    """A model that always answers 0.5 A: its weighted error is the |dF/dI|-weighted RMS."""
    figures = evaluate_weights(constant_weights(0.5), split)
    error = 0.5 - split.current_A
    assert figures['rms_current_error_A'] == pytest.approx(np.sqrt(np.mean(error ** 2)))
    assert figures['sensitivity_weighted_current_error_A'] == pytest.approx(
        weighted_rms(error, current_sensitivity(split)), rel=1e-12)
    assert figures['force_rms_N'] == pytest.approx(np.sqrt(np.mean(split.force_N ** 2)))
    assert sum(b['fraction'] for b in figures['rms_current_error_by_sensitivity']) == \
        pytest.approx(1.0)


def test_per_class_evaluation_keys_are_present_and_finite():
    result = evaluate_by_road_class(constant_weights(0.5), 0.4)
    assert list(result['by_road_class']) == list(ROAD_CLASSES)
    force_rms = []
    for road_class, entry in result['by_road_class'].items():
        for key in ('force_tracking_rms_N', 'force_tracking_relative', 'force_rms_N',
                    'rms_current_error_A', 'sensitivity_weighted_current_error_A'):
            assert np.isfinite(entry[key]) and entry[key] > 0.0, (road_class, key)
        assert np.isfinite(entry['with_force_band']['force_tracking_relative'])
        assert result['force_tracking_relative_by_class'][road_class] == \
            entry['force_tracking_relative']
        force_rms.append(entry['force_rms_N'])
        speeds = {s['speed_m_per_s'] for s in result['scenarios'][road_class]}
        assert min(speeds) == 10.0 and max(speeds) == 30.0
    assert np.all(np.diff(force_rms) > 0.0)  # rougher roads, larger forces
    seeds = [s.seed for c in ROAD_CLASSES for s in road_class_scenarios(c)]
    assert len(set(seeds)) == len(seeds)


def test_requests_on_a_band_edge_to_rounding_get_the_edge_current():
    """A law that clips to the band computes the edge with its own rounding: still the edge."""
    from mr_inverse_model import kernels
    from mr_inverse_model.runtime import QuasiStaticForceBand
    band = QuasiStaticForceBand.from_band(BoucWenDamper(load_damper()).quasi_static_band(), 1.0)
    x, v = np.array([0.002, -0.001]), np.array([0.08, -0.05])
    low, high = band.bounds(x, v)
    for nudge, on_edge in ((1e-9, True), (1e-3, False)):
        above_low = low + np.sign(v) * nudge   # just inside the band from its 0 A edge
        below_high = high - np.sign(v) * nudge  # just inside from its I_max edge
        assert list(band.decide(x, v, above_low)[0]) == [on_edge] * 2
        assert list(band.decide(x, v, below_high)[1]) == [on_edge] * 2
        for i in range(2):
            codes = (kernels.band_decision(band.vector(), x[i], v[i], above_low[i]),
                     kernels.band_decision(band.vector(), x[i], v[i], below_high[i]))
            assert codes == ((kernels.BAND_ZERO, kernels.BAND_MAX) if on_edge
                             else (kernels.BAND_NETWORK, kernels.BAND_NETWORK))


@pytest.mark.parametrize('rate_scale', [0.0, 0.005])
def test_band_decision_equals_its_compiled_twin_on_random_requests(rate_scale):
    """decide() (from bounds()) and kernels.band_decision agree everywhere, edges included."""
    from mr_inverse_model import kernels
    from mr_inverse_model.runtime import QuasiStaticForceBand
    band = QuasiStaticForceBand.from_band(BoucWenDamper(load_damper()).quasi_static_band(), 1.0,
                                          rate_scale)
    rng = np.random.default_rng(1)
    n = 4000
    x, v = rng.uniform(-0.03, 0.03, n), rng.uniform(-0.5, 0.5, n)
    v[:20] = 0.0
    low, high = band.bounds(x, v)
    force = np.concatenate([rng.uniform(-3000.0, 3000.0, n - 400), low[:200], high[200:400]])
    zero, full = band.decide(x, v, force)
    expected = np.where(zero, kernels.BAND_ZERO, np.where(full, kernels.BAND_MAX,
                                                          kernels.BAND_NETWORK))
    vector = band.vector()
    got = [kernels.band_decision(vector, x[i], v[i], force[i]) for i in range(n)]
    np.testing.assert_array_equal(got, expected)
    assert 0 < zero.sum() < n and 0 < full.sum() < n and not np.any(zero & full)
