# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Grey wolf optimiser (Mirjalili, Mirjalili and Lewis 2014), the paper's Eqs. (8)-(11).

The three best wolves found so far (alpha, beta, delta) lead; every wolf
moves to the mean of the three positions

    X_L' = X_L - A |C X_L - X|,   A = 2 a r1 - a,   C = 2 r2,   L in {alpha, beta, delta}

with a falling linearly from 2 to 0 over the iterations (exploration while
|A| > 1, attack once |A| < 1). The whole population is evaluated in one call
of the objective, so a batch simulator scores all wolves at once.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import time
from typing import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['GWOResult', 'grey_wolf_optimize', 'sphere', 'rastrigin', 'rosenbrock']

Objective = Callable[[NDArray[np.float64]], NDArray[np.float64]]


@dataclass
class GWOResult:
    """
    Outcome of a run.

    ``history[t]`` is the alpha wolf's fitness after iteration t (t = 0 is
    the initial population), so it never rises.
    """

    best_position: NDArray[np.float64]
    best_fitness: float
    history: NDArray[np.float64]
    best_positions: NDArray[np.float64]  #: alpha's position after each iteration, (T + 1, D)
    evaluations: int
    wall_s: float
    seed: int
    population: int
    iterations: int
    extra: dict = field(default_factory=dict)


def grey_wolf_optimize(objective: Objective, lower: ArrayLike, upper: ArrayLike,
                       population: int = 30, iterations: int = 200, seed: int = 0,
                       progress: bool = False, description: str = 'GWO',
                       on_iteration: Callable[[int, float], None] | None = None) -> GWOResult:
    """
    Minimise ``objective`` over the box [lower, upper].

    Parameters
    ----------
    objective : callable
        Takes positions of shape (population, D), returns fitness (population,);
        non-finite fitness counts as +inf.
    lower, upper : array_like, shape (D,)
        Bounds; wolves are clipped into them after every move.
    population, iterations : int
        Pack size and number of moves (the paper: 30 and 200).
    seed : int
        Seed of the initial pack and of every r1, r2.
    progress : bool
        Show a tqdm progress bar with the best fitness.
    description : str
        Label of that progress bar.
    on_iteration : callable, optional
        Called after each iteration with (iterations done, alpha's fitness): a caller's
        progress report (:class:`mr_common.progress.Progress`).

    """
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    if lower.shape != upper.shape or lower.ndim != 1 or np.any(~(upper > lower)):
        raise ValueError('lower and upper must be 1-D of equal length with upper > lower')
    if population < 4 or iterations < 1:
        raise ValueError('population must be >= 4 and iterations >= 1')
    rng = np.random.default_rng(seed)
    dim = lower.size
    start = time.perf_counter()
    wolves = lower + (upper - lower) * rng.random((population, dim))

    def evaluate(x: NDArray[np.float64]) -> NDArray[np.float64]:
        f = np.asarray(objective(x), dtype=float).reshape(population)
        return np.where(np.isfinite(f), f, np.inf)

    fitness = evaluate(wolves)
    order = np.argsort(fitness, kind='stable')
    leaders = wolves[order[:3]].copy()
    leader_fitness = fitness[order[:3]].copy()
    history = [leader_fitness[0]]
    positions = [leaders[0].copy()]
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=iterations, desc=description, unit='it', leave=False)
    for t in range(iterations):
        a = 2.0 * (1.0 - t / iterations)
        moved = np.zeros_like(wolves)
        for leader in leaders:
            r1 = rng.random((population, dim))
            r2 = rng.random((population, dim))
            big_a = 2.0 * a * r1 - a
            big_c = 2.0 * r2
            distance = np.abs(big_c * leader - wolves)
            moved += leader - big_a * distance
        wolves = np.clip(moved / 3.0, lower, upper)
        fitness = evaluate(wolves)
        # Leaders are the three best positions seen so far (pack and old leaders together).
        pool = np.concatenate([leaders, wolves])
        pool_fitness = np.concatenate([leader_fitness, fitness])
        order = np.argsort(pool_fitness, kind='stable')
        leaders = pool[order[:3]].copy()
        leader_fitness = pool_fitness[order[:3]].copy()
        history.append(leader_fitness[0])
        positions.append(leaders[0].copy())
        if bar is not None:
            bar.update(1)
            bar.set_postfix(best=f'{leader_fitness[0]:.5g}')
        if on_iteration is not None:
            on_iteration(t + 1, float(leader_fitness[0]))
    if bar is not None:
        bar.close()
    return GWOResult(best_position=leaders[0].copy(), best_fitness=float(leader_fitness[0]),
                     history=np.asarray(history), best_positions=np.asarray(positions),
                     evaluations=population * (iterations + 1),
                     wall_s=time.perf_counter() - start, seed=seed, population=population,
                     iterations=iterations)


def sphere(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Sum of squares; minimum 0 at the origin."""
    return np.sum(np.asarray(x) ** 2, axis=-1)


def rastrigin(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rastrigin; minimum 0 at the origin, many local minima."""
    x = np.asarray(x)
    return 10.0 * x.shape[-1] + np.sum(x * x - 10.0 * np.cos(2 * np.pi * x), axis=-1)


def rosenbrock(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Rosenbrock's valley; minimum 0 at (1, ..., 1)."""
    x = np.asarray(x)
    return np.sum(100.0 * (x[..., 1:] - x[..., :-1] ** 2) ** 2 + (1 - x[..., :-1]) ** 2, axis=-1)
