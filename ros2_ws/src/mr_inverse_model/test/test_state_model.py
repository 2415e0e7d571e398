# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The state-model inverse of a Spencer damper: kernel = NumPy reference, exact on its data."""
from __future__ import annotations

from dataclasses import replace

from mr_damper_plant.identification.bench_records import spencer_1997_params
import numpy as np
import pytest


@pytest.fixture(scope='module')
def spencer():
    """Return a Spencer damper with the tanh element and a lag, its data, a network for it."""
    from mr_inverse_model.training.dataset import Scenario, generate_split
    from mr_inverse_model.weight_files import InverseWeights
    params = replace(spencer_1997_params(lag_rate_per_s=250.0), lag_fall_rate_per_s=64.0,
                     tanh_force_N=(261.0, 74.0), tanh_velocity_m_per_s=0.0285)
    split = generate_split([Scenario('C', 20.0, 1.0, 7), Scenario('A', 10.0, 0.63, 8)], 0.6,
                           damper_params=params)
    rng = np.random.default_rng(5)
    arrays = {'W1': rng.normal(size=(4, 3)), 'W2': rng.normal(size=(4, 4)),
              'b_h': rng.normal(size=4), 'W3': rng.normal(size=(1, 4)), 'b_o': np.zeros(1),
              'input_mean': np.zeros(3), 'input_std': np.array([0.01, 0.1, 500.0]),
              'output_mean': np.asarray(0.5 * params.current_max_A),
              'output_std': np.asarray(0.3 * params.current_max_A)}
    network = InverseWeights.from_arrays('elman', arrays, current_max_A=params.current_max_A)
    return params, split, network


def test_compiled_state_model_equals_the_numpy_reference(spencer) -> None:
    from mr_inverse_model import kernels
    from mr_inverse_model.state_model import state_model_for, state_model_step
    params, split, _ = spencer
    model = replace(state_model_for(params), tie_N=60.0)  # wide enough to meet ties here
    vector = model.vector()
    # Along the data, with a request off the data's force in places (beyond the band too).
    rng = np.random.default_rng(1)
    request = split.force_N * rng.choice([1.0, 1.0, 0.5, 3.0], size=split.force_N.shape)
    fallback = 0.37 * params.current_max_A
    state = np.zeros((split.n_runs, 3))
    states_one = np.zeros((split.n_runs, 3))
    seen = set()
    for k in range(split.n_steps):
        x, v, f = (np.ascontiguousarray(a[:, k]) for a in (split.stroke_m,
                                                           split.stroke_rate_m_per_s, request))
        command, how = state_model_step(model, state, x, v, f, np.full(split.n_runs, fallback))
        for r in range(split.n_runs):
            one, how_one = kernels.state_model_current(vector, states_one[r], x[r], v[r], f[r],
                                                       fallback)
            assert how_one == how[r]
            assert abs(one - command[r]) <= 1e-9 * params.current_max_A
            seen.add(int(how_one))
        np.testing.assert_allclose(states_one, state, rtol=1e-10, atol=1e-12)
    assert seen == {0, 1, 2}  # solved, tie and beyond reach all met


def test_state_model_inverse_reproduces_its_dampers_force(spencer, tmp_path) -> None:
    """Through a weight file, batch and one-sample paths: the data's force back (ties aside)."""
    from mr_inverse_model.runtime import DECISION_MODEL, load_inverse
    from mr_inverse_model.state_model import state_model_for
    from mr_inverse_model.training.evaluation import predict_split, produced_force, rms
    from mr_inverse_model.weight_files import load_weights, save_weights
    params, split, network = spencer
    save_weights(tmp_path / 'w', replace(network, state_model=state_model_for(params)))
    assert load_weights(tmp_path / 'w').state_model == state_model_for(params)
    batch = load_inverse(tmp_path / 'w', batch=split.n_runs, enforce_force_band=False)
    current, _, decision = predict_split(batch, split)
    force = produced_force(split, current, params)
    assert rms(force - split.force_N) < 1e-3 * rms(split.force_N)  # ties: < 1 N
    assert np.mean(decision == DECISION_MODEL) > 0.9
    # The network alone, the same weights without the state model, is far off.
    alone = load_inverse(tmp_path / 'w', batch=split.n_runs, enforce_force_band=False)
    alone.arrays = alone.arrays._replace(model=np.zeros(0))
    alone.state_model = None
    off = produced_force(split, predict_split(alone, split)[0], params)
    assert rms(off - split.force_N) > 0.05 * rms(split.force_N)
    # The one-sample (compiled) path gives the batch path's currents; reset goes back to rest.
    one = load_inverse(tmp_path / 'w', batch=1, enforce_force_band=False)
    for _ in range(2):
        one.reset()
        row = [one.predict_one(split.stroke_m[1, k], split.stroke_rate_m_per_s[1, k],
                               split.force_N[1, k]) for k in range(split.n_steps)]
        np.testing.assert_allclose(row, current[1], rtol=0, atol=1e-9 * params.current_max_A)


def test_a_bad_state_model_is_refused_in_one_line(spencer, tmp_path) -> None:
    import json

    from mr_inverse_model.state_model import state_model_for
    from mr_inverse_model.weight_files import InverseModelError, load_weights, save_weights
    params, _, network = spencer
    _, json_path = save_weights(tmp_path / 'w', replace(network,
                                                        state_model=state_model_for(params)))
    meta = json.loads(json_path.read_text())
    for bad in ({'family': 'bouc_wen'}, dict(meta['state_model'], grid=1),
                dict(meta['state_model'], damper={'model': 'spencer'})):
        json_path.write_text(json.dumps(dict(meta, state_model=bad)))
        with pytest.raises(InverseModelError, match='state_model') as info:
            load_weights(tmp_path / 'w')
        assert '\n' not in str(info.value)
