# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The causal reference designs of issue 30.

The spectrum road model is the road generator's statistics and keeps the MPC causal, the
LQR gain solves its Riccati equation, the feedback kernel with the headline law's gains
is the band skyhook's exact-inverse loop, the policy search repeats for a seed, and the
CLI refuses an unknown profile.
"""
from dataclasses import replace
import json

from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import load_damper, load_quarter_car
from mr_damper_plant.roads import iso8608_gd_n0, iso8608_road, make_road
from mr_suspension_control.laws.registry import get_law
from mr_suspension_control.sim.causal_laws import (increment_covariance, lqr_gain,
                                                   riccati_residual, road_predictor)
from mr_suspension_control.sim.references import ExactLoopModel, MpcSettings, run_currents, \
    run_mpc
from mr_suspension_control.study import causal_references as cr
from mr_suspension_control.study.config import StudyConfig
from mr_suspension_control.study.pipeline import main
import numpy as np
import pytest

DT = 1e-3
SPEED = 16.0


@pytest.fixture(scope='module')
def plant():
    return BoucWenDamper(load_damper()), replace(load_quarter_car(), installation_ratio=0.64)


def test_increment_covariance_is_the_generators():
    road = iso8608_road('C', SPEED, 2.0, DT, 4)
    d = np.diff(np.append(road, road[0]))  # the generator's road is periodic over its length
    lags = 30
    empirical = np.array([np.mean(d * np.roll(d, -lag)) for lag in range(lags)])
    model = increment_covariance(iso8608_gd_n0('C'), SPEED, 2.0, DT, lags)
    np.testing.assert_allclose(empirical, model, rtol=1e-9, atol=1e-12 * model[0])


def test_spectrum_mpc_is_causal_and_beats_the_held_road_prediction(plant):
    damper, car = plant
    road = make_road('iso8608_C', SPEED, 1.5, DT, 3)
    other = road.copy()
    cut = 700
    other[cut + 1:] += 0.02 * np.sin(np.arange(other.size - cut - 1) * 0.05)
    settings = MpcSettings(20, 6, 1, 6000.0, 0, 0.0, 0.0, 3e4)
    model = road_predictor(iso8608_gd_n0('C'), SPEED, 1.5, DT, 20, 10, 3, 0)
    a = run_mpc(road, car, damper, settings, DT, model)
    b = run_mpc(other, car, damper, settings, DT, model)
    np.testing.assert_array_equal(a['current'][0, :cut + 1], b['current'][0, :cut + 1])
    assert not np.array_equal(a['current'][0, cut + 1:], b['current'][0, cut + 1:])
    # The predictor's mean path is closer to the road ahead than the held road is.
    pred, _ = model
    k = np.arange(20, road.size - 21)
    past = np.stack([road[k - 9 + j] - road[k - 10 + j] for j in range(10)], axis=1)
    ahead = np.stack([road[k + h + 1] - road[k] for h in range(20)], axis=1)
    assert np.mean((ahead - past @ pred.T) ** 2) < 0.5 * np.mean(ahead ** 2)
    with pytest.raises(ValueError, match='horizon'):
        run_mpc(road, car, damper, replace(settings, horizon=10), DT, model)


def test_lqr_gain_solves_the_riccati_equation(plant):
    _, car = plant
    for weights in ((0.0, 1e-6, 1e-8), (300.0, 0.0, 1e-7)):
        assert riccati_residual(car, DT, *weights) < 1e-9
        k = lqr_gain(car, DT, *weights)
        ad, bd, *_ = cr_problem(car, weights)
        assert np.max(np.abs(np.linalg.eigvals(ad - bd @ k[None]))) < 1.0


def cr_problem(car, weights):
    from mr_suspension_control.sim.causal_laws import _lqr_problem
    return _lqr_problem(car, DT, *weights)


def test_feedback_with_the_headline_gains_is_the_band_skyhook(plant):
    damper, car = plant
    roads = np.atleast_2d(make_road('iso8608_C', SPEED, 1.5, DT, [5, 6]))
    gains = {'skyhook_damping_N_s_per_m': 7000.0, 'groundhook_damping_N_s_per_m': 200.0,
             'negative_stiffness_N_per_m': 50000.0}
    cfg = StudyConfig(duration_s=1.5, settle_s=0.2)
    from mr_suspension_control.study.config import Plant
    p = Plant(SPEED, car, damper.params)
    mine = cr._rms3(cr._feedback(p, cr.headline_rows(gains, car.installation_ratio), roads,
                                 cfg), cfg)
    row = [gains[k] for k in get_law('band_skyhook').gain_names]
    ref = ExactLoopModel(car, damper, DT).run('band_skyhook', np.tile(row, (2, 1)), roads, 0.2)
    np.testing.assert_allclose(mine, ref[:, :3], rtol=1e-12)
    passive = cr._rms3(run_currents(roads, np.zeros_like(roads), car, damper, DT), cfg)
    assert np.all(mine[:, 0] < passive[:, 0])


def test_policy_search_repeats_for_a_seed(plant, monkeypatch):
    damper, car = plant
    from mr_suspension_control.study.config import Plant
    p = Plant(SPEED, car, damper.params)
    monkeypatch.setattr(cr, 'POLICY_POPULATION', 4)
    monkeypatch.setattr(cr, 'POLICY_ITERATIONS', 2)
    cfg = StudyConfig(duration_s=0.6, settle_s=0.1)
    roads = np.atleast_2d(make_road('iso8608_C', SPEED, 0.6, DT, [0]))
    passive = cr._rms3(run_currents(roads, np.zeros_like(roads), car, damper, DT), cfg)[0]
    start = lqr_gain(car, DT, 0.0, 1e-6, 1e-8)
    headline = cr.headline_rows({'skyhook_damping_N_s_per_m': 7000.0,
                                 'groundhook_damping_N_s_per_m': 200.0,
                                 'negative_stiffness_N_per_m': 50000.0}, 0.64)[0]
    a, b = (cr._tune_policy(p, roads, passive, start, headline, cfg) for _ in range(2))
    assert a['gains'] == b['gains'] and a['fitness'] == b['fitness']
    for member in (start, headline):  # the box holds the LQR and the headline law
        assert np.all(np.asarray(a['box_lower']) < np.tile(member, 2))
        assert np.all(np.tile(member, 2) < np.asarray(a['box_upper']))


def test_cli_refuses_an_unknown_profile(tmp_path, capsys):
    (tmp_path / 'study.json').write_text(json.dumps({'profiles': {'paper_calibrated': {}}}))
    with pytest.raises(SystemExit) as err:
        main(['--out', str(tmp_path), '--causal-references-only', '--profiles', 'nope'])
    assert err.value.code == 2
    assert "unknown profile 'nope'" in capsys.readouterr().err


def test_summary_names_the_best_design_per_seed_and_the_headline_share():
    def cell(values):
        return {'per_seed': {'rms_body_accel': values}}
    cells = {'passive': cell([1.0, 1.0]), 'causal_mpc': cell([0.90, 0.95]),
             'band_skyhook': cell([0.92, 0.90])}
    found = {'spectrum_mpc': cell([0.88, 0.96]), 'headline_smooth_band': cell([0.89, 0.97])}
    s = cr.summarise(cells, found)
    assert s['designs'] == ['causal_mpc', 'spectrum_mpc']
    assert s['best'] == 'spectrum_mpc' and s['best_per_seed'] == ['spectrum_mpc', 'causal_mpc']
    np.testing.assert_allclose(s['margin_pt_per_seed'], [2.0, 1.0])
    np.testing.assert_allclose(s['best_margin_pt'], 0.5)
    sharp = s['headline']['sharp']
    np.testing.assert_allclose(sharp['share_of_best_pct'], 100.0 * 9.0 / 8.0)
    assert sharp['seeds_at_or_above_best'] == 1
    np.testing.assert_allclose(s['headline']['smooth_band']['gap_pt_per_seed'], [1.0, 1.0])
