# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The grey wolf optimiser against test functions with known optima."""
from mr_suspension_control.tuning.gwo import grey_wolf_optimize, rastrigin, rosenbrock, sphere
import numpy as np
import pytest


@pytest.mark.parametrize('dim', [2, 5])
def test_sphere_reaches_the_origin(dim):
    result = grey_wolf_optimize(sphere, [-100] * dim, [100] * dim, population=20,
                                iterations=200, seed=3)
    assert result.best_fitness < 1e-20
    np.testing.assert_allclose(result.best_position, 0.0, atol=1e-10)


def test_rastrigin_finds_the_global_minimum_among_local_ones():
    result = grey_wolf_optimize(rastrigin, [-5.12] * 3, [5.12] * 3, population=30,
                                iterations=300, seed=1)
    assert result.best_fitness < 1e-8
    np.testing.assert_allclose(result.best_position, 0.0, atol=1e-5)


def test_rosenbrock_valley_in_two_dimensions():
    result = grey_wolf_optimize(rosenbrock, [-2, -2], [2, 2], population=30, iterations=500,
                                seed=0)
    assert result.best_fitness < 1e-2
    np.testing.assert_allclose(result.best_position, [1.0, 1.0], atol=0.15)


def test_history_never_rises_and_counts_evaluations():
    calls = []

    def objective(x):
        calls.append(len(x))
        return sphere(x - 0.3)
    result = grey_wolf_optimize(objective, [-1, -1, -1], [1, 1, 1], population=7,
                                iterations=15, seed=5)
    assert result.history.shape == (16,)
    assert np.all(np.diff(result.history) <= 0)
    assert calls == [7] * 16 and result.evaluations == 7 * 16
    assert result.best_fitness == result.history[-1]


def test_same_seed_same_result_and_bounds_respected():
    seen = []

    def objective(x):
        seen.append(x.copy())
        return rastrigin(x)
    a = grey_wolf_optimize(objective, [1, 1, 1], [10, 10, 10], population=10, iterations=20,
                           seed=9)
    b = grey_wolf_optimize(rastrigin, [1, 1, 1], [10, 10, 10], population=10, iterations=20,
                           seed=9)
    c = grey_wolf_optimize(rastrigin, [1, 1, 1], [10, 10, 10], population=10, iterations=20,
                           seed=10)
    np.testing.assert_array_equal(a.history, b.history)
    np.testing.assert_array_equal(a.best_position, b.best_position)
    assert not np.array_equal(a.history, c.history)
    positions = np.concatenate(seen)
    assert positions.min() >= 1 and positions.max() <= 10


def test_non_finite_fitness_is_treated_as_worst():
    def objective(x):
        f = sphere(x)
        return np.where(x[:, 0] > 0, np.nan, f)
    result = grey_wolf_optimize(objective, [-1, -1], [1, 1], population=10, iterations=30,
                                seed=2)
    assert np.isfinite(result.best_fitness)
    assert result.best_position[0] <= 0


def test_bad_bounds_are_refused():
    with pytest.raises(ValueError, match='upper > lower'):
        grey_wolf_optimize(sphere, [1, 1], [1, 2])
    with pytest.raises(ValueError, match='population'):
        grey_wolf_optimize(sphere, [0], [1], population=2)
