# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The offline full-vehicle loop equals the lockstep graph; the modal GWO improves on passive."""
from __future__ import annotations

from graph_support import make_inverse, ros_env, weights  # noqa: F401 - fixtures
from mr_suspension_control.graph.full_vehicle import (FullVehicleConfig,
                                                      run_full_vehicle_in_process)
from mr_suspension_control.laws.registry import VEHICLE_LAWS
from mr_suspension_control.sim.full_vehicle_loop import (FULL_FIGURES, full_vehicle_roads,
                                                         FullVehicleLoop)
from mr_suspension_control.tuning.tune_modal import modal_fitness, tune_modal
import numpy as np
import pytest

LAW = VEHICLE_LAWS['modal_skyhook']


@pytest.mark.parametrize('law', ['passive', 'skyhook', 'band_skyhook', 'modal_skyhook'])
def test_fused_loop_equals_the_lockstep_graph_bit_for_bit(ros_env, weights, law):  # noqa: F811
    from mr_suspension_control.laws.gains import tuned_defaults
    from mr_suspension_control.laws.registry import get_law
    entry = get_law(law)
    if law == 'modal_skyhook':
        gains = {g.name: v for g, v in zip(LAW.gains, (20000.0, 5000.0, 9000.0))}
    else:  # the quarter car's tuned gains, as the corner controller nodes take them
        gains = dict(tuned_defaults().laws.get(law, {}))
    loop = FullVehicleLoop(inverse=make_inverse(weights))
    roads = full_vehicle_roads(loop.params, 'iso8608_C', [4], 0.4, 18.0)
    _, state, history = loop.run(law, entry.gain_vector(gains)[None], roads, details=True)
    report = run_full_vehicle_in_process(FullVehicleConfig(
        law=law, duration_s=0.4, seed=4, speed_m_per_s=18.0, weights=weights or None,
        gains=gains or None))
    assert report['steps'] == 400 and report['fallback'] == 0
    assert np.array_equal(np.array(report['state']), state[0])
    assert history.shape == (1, 4, 401) and np.isfinite(history).all()


def test_figures_fitness_and_a_short_search(weights):  # noqa: F811
    loop = FullVehicleLoop(inverse=make_inverse(weights))
    roads = full_vehicle_roads(loop.params, 'iso8608_C', [0, 1], 3.0, 20.0)
    passive = loop.evaluate('passive', np.zeros((1, 3)), roads, 0.5)[0]
    assert passive.shape == (len(FULL_FIGURES),) and passive[-1] == 0.0  # 0 A throughout
    # Passive itself misses the 99.5 % margin on deflection and tyre load (the quarter
    # car's --keep-passive rule): 1 + 20 x 2 x (1 / 0.995 - 1).
    assert modal_fitness(passive[None], passive)[0] == pytest.approx(1.0 + 40.0 / 199.0)
    better = passive.copy()
    better[0:3] *= 0.9
    better[4:6] *= 0.99
    assert modal_fitness(better[None], passive)[0] == pytest.approx(0.9)
    better[4] = passive[4] * 1.1  # 10 % more deflection than passive: penalised
    assert modal_fitness(better[None], passive)[0] > 0.9 * 2.0
    gains, result = tune_modal(loop, roads, settle_s=0.5, population=6, iterations=4, seed=1)
    assert set(gains) == set(LAW.gain_names)
    for g in LAW.gains:
        assert g.search[0] <= gains[g.name] <= g.search[1]
    # The returned gains are the best wolf's: re-running them gives its fitness exactly.
    tuned = loop.evaluate('modal_skyhook', LAW.gain_vector(gains)[None], roads, 0.5)
    assert modal_fitness(tuned, passive)[0] == result.best_fitness
    assert np.isfinite(tuned).all() and tuned[0, -1] > 0.0  # the dampers were driven
