# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The study's references.

The causal MPC is causal and beats passive, the clairvoyant optimiser's model is the
plant's and it never ends worse than its start, the exact-inverse loop agrees with the
NumPy reference loop.
"""
from dataclasses import replace

from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import load_damper, load_quarter_car
from mr_damper_plant.roads import make_road
from mr_suspension_control.laws.registry import make_controller
from mr_suspension_control.sim.closed_loop import NumericalInverse, simulate_closed_loop
from mr_suspension_control.sim.fast_loop import evaluate, LoopModel
from mr_suspension_control.sim.references import (_casadi_step, clairvoyant_currents,
                                                  ExactLoopModel, MpcSettings, root_current,
                                                  run_currents, run_mpc, with_c0_scale)
import numpy as np
import pytest

DT = 1e-3


@pytest.fixture(scope='module')
def plant():
    return BoucWenDamper(load_damper()), replace(load_quarter_car(), installation_ratio=0.64)


def _rms(run, settle=200):
    return float(np.sqrt(np.mean(run['body_acceleration'][:, settle:] ** 2)))


def test_mpc_is_causal_and_beats_passive(plant):
    damper, car = plant
    road = make_road('iso8608_C', 16.0, 1.5, DT, 3)
    other = road.copy()
    cut = 700
    other[cut + 1:] += 0.02 * np.sin(np.arange(other.size - cut - 1) * 0.05)
    settings = MpcSettings(20, 6, 1, 6000.0, 0, 0.0, 0.0, 3e4)
    a = run_mpc(road, car, damper, settings, DT)
    b = run_mpc(other, car, damper, settings, DT)
    # Decisions up to the sample where the roads part use nothing after it.
    np.testing.assert_array_equal(a['current'][0, :cut + 1], b['current'][0, :cut + 1])
    assert not np.array_equal(a['current'][0, cut + 1:], b['current'][0, cut + 1:])
    passive = run_currents(road, np.zeros((1, road.size)), car, damper, DT)
    assert _rms(a) < 0.97 * _rms(passive)
    assert np.all((a['current'] >= 0) & (a['current'] <= damper.current_max_A))


def test_open_loop_run_is_the_reference_loop(plant):
    damper, car = plant
    roads = np.atleast_2d(make_road('pothole', 16.0, 2.5, DT, [1, 2]))
    currents = np.random.default_rng(0).uniform(0, 1, roads.shape)
    mine = run_currents(roads, currents, car, damper, DT)

    class Replay:
        output = 'current'
        k = 0

        def compute(self, body_velocity, stroke, stroke_rate, damper_force):
            self.k += 1
            return currents[:, self.k - 1]

        def reset(self):
            self.k = 0
    ref = simulate_closed_loop(Replay(), roads, car, damper, dt_s=DT)
    np.testing.assert_allclose(mine['body_acceleration'], ref.body_acceleration, rtol=1e-9,
                               atol=1e-9)
    np.testing.assert_allclose(mine['tire_load'], ref.tire_load, rtol=1e-9, atol=1e-6)


def test_casadi_step_is_the_plant_step(plant):
    damper, car = plant
    step = _casadi_step(car, damper, DT)
    road = make_road('iso8608_C', 16.0, 1.0, DT, 5)
    currents = np.random.default_rng(1).uniform(0, 1, road.size)
    run = run_currents(road, currents, car, damper, DT)
    states = run['state'][0]
    errors = []
    for k in range(100, 900, 50):
        x_next, a_next = step(states[k, :5], currents[k], road[k], road[k + 1])
        exact = states[k + 1, :5]
        errors.append(float(abs(a_next - run['body_acceleration'][0, k + 1])))
        np.testing.assert_allclose(np.asarray(x_next).ravel()[:4], exact[:4], rtol=1e-3,
                                   atol=1e-7)
    # n = 1 and the branch rate gamma instead of gamma +- beta: a few mm/s^2 at most.
    assert max(errors) < 0.02


def test_clairvoyant_never_worse_than_its_start(plant):
    damper, car = plant
    road = make_road('iso8608_C', 16.0, 0.5, DT, 7)
    start = np.zeros(road.size)
    out = clairvoyant_currents(road, car, damper, start, DT, window=150, commit=100, tol=1e-4,
                               max_iter=60)
    u = out['current']
    assert u.shape == road.shape and np.all((u >= 0) & (u <= damper.current_max_A))
    before = run_currents(road, start[None], car, damper, DT)
    after = run_currents(road, u[None], car, damper, DT)
    # Each window is kept only where the exact plant confirms it lowers that window's cost.
    assert _rms(after, 1) < 0.99 * _rms(before, 1)
    assert out['stats']['windows'] == 5 and out['stats']['kept'] >= 1


def test_root_current_is_the_numerical_inverse(plant):
    damper, _ = plant
    from mr_damper_plant.kernels import damper_table
    rng = np.random.default_rng(2)
    table = damper_table(damper.params)
    for _ in range(200):
        stroke, rate = rng.uniform(-0.03, 0.03), rng.uniform(-0.4, 0.4)
        z = rng.uniform(-1.0, 1.0)
        lo, hi = damper.force_bounds(stroke, rate, z, DT)
        request = rng.uniform(min(lo, hi) - 100, max(lo, hi) + 100)
        grid = float(damper.invert(request, stroke, rate, z, DT))
        root = root_current(table, request, stroke, rate, z, DT, damper.current_max_A)
        assert abs(root - grid) < 5e-3


def test_exact_loop_matches_reference_loop_on_a_scaled_damper(plant):
    damper, car = plant
    scaled = with_c0_scale(damper, 0.4)
    assert scaled.coefficients(1.0).c0_N_s_per_m == pytest.approx(
        0.4 * damper.coefficients(1.0).c0_N_s_per_m)
    roads = np.atleast_2d(make_road('iso8608_C', 15.0, 2.0, DT, [0, 1]))
    exact = ExactLoopModel(car, scaled, DT)
    elman_free_passive = evaluate(exact, 'passive', np.zeros((1, 0)), roads, 0.5)
    from mr_inverse_model.runtime import load_inverse
    fast_passive = evaluate(LoopModel(car, scaled, load_inverse(), DT),
                            'passive', np.zeros((1, 0)), roads, 0.5)
    np.testing.assert_allclose(elman_free_passive, fast_passive, rtol=1e-12)
    gains = {'k_a': 5.0, 'k_v': 3.0, 'k_u': 2.0}
    fast = evaluate(exact, 'fuzzy', np.array([[5.0, 3.0, 2.0, 2000.0]]), roads, 0.5)[0, 0]
    ref = simulate_closed_loop(make_controller('fuzzy', scaled, **gains), roads, car, scaled,
                               NumericalInverse(scaled, DT), DT)
    assert fast == pytest.approx(float(np.mean(ref.metrics(0.5).rms_body_accel)), rel=2e-3)
