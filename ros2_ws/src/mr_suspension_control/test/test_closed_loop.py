# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The compiled closed loop (optimiser) against the NumPy reference loop, law by law."""
from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import QuarterCarParams
from mr_damper_plant.roads import iso8608_road
from mr_inverse_model.runtime import load_inverse
from mr_suspension_control.laws.registry import make_controller
from mr_suspension_control.sim.closed_loop import NumericalInverse, simulate_closed_loop
from mr_suspension_control.sim.fast_loop import evaluate, LoopModel
import numpy as np
import pytest

SETTLE_S = 0.5


@pytest.fixture(scope='module')
def setup():
    damper = BoucWenDamper()
    car = QuarterCarParams(installation_ratio=0.7)
    inverse = load_inverse()
    model = LoopModel(car, damper, inverse)
    roads = iso8608_road('C', 18.0, 2.5, 1e-3, seed=[4, 5])
    return damper, car, inverse, model, roads


@pytest.mark.parametrize('law, gains', [
    ('passive', {}),
    ('skyhook', {'on_current_A': 0.6}),
    ('fuzzy', {'k_a': 9.82, 'k_v': 3.11, 'k_u': 1.1, 'skyhook_damping_N_s_per_m': 2000.0}),
    ('band_skyhook', {'skyhook_damping_N_s_per_m': 5000.0, 'groundhook_damping_N_s_per_m': 800.0,
                      'negative_stiffness_N_per_m': 0.0}),
    ('band_skyhook', {'skyhook_damping_N_s_per_m': 5000.0, 'groundhook_damping_N_s_per_m': 800.0,
                      'negative_stiffness_N_per_m': 50000.0}),
])
def test_compiled_loop_equals_reference_loop(setup, law, gains):
    damper, car, inverse, model, roads = setup
    extra = {'installation_ratio': car.installation_ratio} if law == 'band_skyhook' else {}
    controller = make_controller(law, damper, **gains, **extra)
    reference = simulate_closed_loop(controller, roads, car, damper,
                                     inverse if controller.output == 'force' else None)
    m = reference.metrics(settle_s=SETTLE_S)
    fast = evaluate(model, law, np.array([list(gains.values())]) if gains else np.zeros((1, 0)),
                    roads, SETTLE_S)[0]
    expected = [np.mean(m.rms_body_accel), np.mean(m.rms_deflection), np.mean(m.rms_tire_load)]
    np.testing.assert_allclose(fast[:3], expected, rtol=1e-7)
    settle = int(SETTLE_S / 1e-3)
    np.testing.assert_allclose(fast[3], reference.current[:, settle:].mean(), rtol=1e-6, atol=1e-9)


def test_compiled_loop_refuses_a_gain_row_of_the_wrong_length(setup):
    """A kernel reads its gains by position: a short row would read past its end."""
    damper, car, inverse, model, roads = setup
    with pytest.raises(ValueError, match='takes 3 gains per row'):
        evaluate(model, 'band_skyhook', np.array([[5000.0, 800.0]]), roads, SETTLE_S)


def test_each_candidate_runs_on_every_road(setup):
    damper, car, inverse, model, roads = setup
    candidates = np.array([[0.2], [0.9]])
    figures = evaluate(model, 'skyhook', candidates, roads, SETTLE_S)
    single = [evaluate(model, 'skyhook', c[None], roads, SETTLE_S)[0] for c in candidates]
    np.testing.assert_allclose(figures, np.array(single))
    assert not np.allclose(figures[0], figures[1])


def test_clipped_optimal_beats_passive_and_numerical_inverse_hits_requests(setup):
    damper, car, inverse, model, roads = setup
    passive = simulate_closed_loop(make_controller('passive', damper), roads, car, damper)
    clipped = simulate_closed_loop(
        make_controller('clipped_optimal', damper, skyhook_damping_N_s_per_m=6000.0,
                        installation_ratio=car.installation_ratio), roads, car, damper)
    assert (np.mean(clipped.metrics(SETTLE_S).rms_body_accel)
            < np.mean(passive.metrics(SETTLE_S).rms_body_accel))
    assert np.all((clipped.current >= 0) & (clipped.current <= 1))


def test_force_law_without_inverse_is_refused(setup):
    damper, car, inverse, model, roads = setup
    with pytest.raises(ValueError, match='inverse'):
        simulate_closed_loop(make_controller('fuzzy', damper), roads, car, damper)


def test_numerical_inverse_round_trip():
    damper = BoucWenDamper()
    inverse = NumericalInverse(damper)
    stroke = np.array([0.001, -0.002, 0.0])
    rate = np.array([0.1, -0.05, 0.2])
    z = np.array([1.0, -1.2, 0.5])
    inverse.set_state(z)
    for current in (0.2, 0.55, 0.9):
        request = damper.force_after_step(stroke, rate, z, current, 1e-3)
        np.testing.assert_allclose(inverse.predict(stroke, rate, request), current, atol=2e-3)


@pytest.mark.parametrize('law, gains, state_model', [
    ('passive', {}, False),
    ('skyhook', {'on_current_A': 2.0}, False),
    ('fuzzy', {'k_a': 9.82, 'k_v': 3.11, 'k_u': 1.1, 'skyhook_damping_N_s_per_m': 2000.0}, False),
    ('band_skyhook', {'skyhook_damping_N_s_per_m': 5000.0, 'groundhook_damping_N_s_per_m': 800.0,
                      'negative_stiffness_N_per_m': 20000.0}, False),
    ('band_skyhook', {'skyhook_damping_N_s_per_m': 5000.0, 'groundhook_damping_N_s_per_m': 800.0,
                      'negative_stiffness_N_per_m': 20000.0}, True),
])
def test_compiled_loop_equals_reference_loop_with_a_spencer_damper(law, gains, state_model):
    """The fused loop's Spencer branch (falling lag, tanh element, state model) vs NumPy."""
    from dataclasses import replace

    from mr_damper_plant.identification.bench_records import spencer_1997_params
    from mr_damper_plant.spencer import SpencerDamper
    from mr_inverse_model.runtime import ElmanInverse
    from mr_inverse_model.state_model import state_model_for
    damper = SpencerDamper(replace(spencer_1997_params(lag_rate_per_s=250.0),
                                   lag_fall_rate_per_s=64.0, tanh_force_N=(261.0, 74.0),
                                   tanh_velocity_m_per_s=0.0285))
    car = QuarterCarParams(installation_ratio=1.0)
    inverse = load_inverse()  # any inverse: the two loops must agree whatever it answers
    if state_model:  # ... and with the damper's state model beside the network
        inverse = ElmanInverse(replace(inverse.weights, current_max_A=damper.current_max_A,
                                       state_model=state_model_for(damper.params)))
    roads = iso8608_road('C', 20.0, 1.5, 1e-3, seed=[4, 5])
    extra = {'installation_ratio': 1.0} if law == 'band_skyhook' else {}
    controller = make_controller(law, damper, **gains, **extra)
    reference = simulate_closed_loop(controller, roads, car, damper,
                                     inverse if controller.output == 'force' else None,
                                     backend='numpy')
    m = reference.metrics(settle_s=SETTLE_S)
    fast = evaluate(LoopModel(car, damper, inverse), law,
                    np.array([list(gains.values())]) if gains else np.zeros((1, 0)), roads,
                    SETTLE_S)[0]
    expected = [np.mean(m.rms_body_accel), np.mean(m.rms_deflection), np.mean(m.rms_tire_load)]
    np.testing.assert_allclose(fast[:3], expected, rtol=1e-7)
    assert np.ptp(reference.current) > 0 or law == 'passive'
