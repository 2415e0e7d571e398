# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Inverse training data from either damper family (Bouc-Wen, Spencer) with the driver lag."""
from __future__ import annotations

from mr_damper_plant.identification.bench_records import paper_damper_in_volts, spencer_1997_params
from mr_damper_plant.spencer import simulate_record_force
import numpy as np


def test_inverse_training_data_from_either_family_carries_the_lag() -> None:
    from mr_inverse_model.training.dataset import Scenario, generate_split
    scenarios = [Scenario('C', 20.0, 1.0, 3), Scenario('D', 15.0, 1.0, 4)]
    for params in (spencer_1997_params(lag_rate_per_s=100.0),
                   paper_damper_in_volts(lag_rate_per_s=100.0)):
        data = generate_split(scenarios, 1.0, damper_params=params)
        force, current = data.force_N, data.current_A
        assert np.all(np.isfinite(force)) and np.ptp(force) > 50
        # With a 10 ms lag at 1 kHz no sample-to-sample move of the current in effect exceeds
        # 1 - exp(-0.1) of the command range (a step command would jump the whole range).
        jumps = np.abs(np.diff(current, axis=1))
        assert 0.01 * params.current_max_A < jumps.max() <= (1 - np.exp(-0.1)) * \
            params.current_max_A + 1e-12
        # The recorded force is that family's model along the recorded stroke (the plant
        # leaves the preload out; the first 0.2 s let the two starts forget each other).
        model = simulate_record_force(params, np.arange(current.shape[1]) * 1e-3,
                                      data.stroke_m[0], data.stroke_rate_m_per_s[0], current[0],
                                      apply_lag=False)
        preload = (-params.k1_N_per_mm[0] if params.model == 'spencer'
                   else -params.k0_N_per_mm[0]) * params.x0_mm[0]
        err = model[200:] - preload - force[0][200:]
        assert np.sqrt(np.mean(err ** 2)) < 0.01 * np.std(force[0])
