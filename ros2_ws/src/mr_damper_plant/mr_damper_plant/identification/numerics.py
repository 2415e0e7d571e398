# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Numerical helpers shared by the identifications: bounded linear solves, polynomial laws, JSON.

Both the constant-current identification
(:mod:`~mr_damper_plant.identification.condition_fit`) and the record
identification (:mod:`~mr_damper_plant.identification.record_fit`) project
the parameters the force is linear in out of their nonlinear least squares;
these are the pieces they share.
"""
from __future__ import annotations

from typing import Any, Callable, Sequence

import numpy as np
from numpy.typing import NDArray
from scipy.linalg import solve_triangular
from scipy.optimize import least_squares, lsq_linear

__all__ = ['bounded_gram_solve', 'bounded_least_squares', 'lagrange', 'quadratic_through',
           'to_jsonable']


def bounded_gram_solve(gram: NDArray[np.float64], rhs: NDArray[np.float64],
                       lower: NDArray[np.float64], upper: NDArray[np.float64]
                       ) -> NDArray[np.float64]:
    """
    Return argmin b^T G b - 2 rhs^T b subject to lower <= b <= upper (G = X^T X).

    Works on the diagonally scaled Gram matrix; the bounded case goes to
    ``lsq_linear`` on its Cholesky factor, a problem the size of b.
    """
    scale = np.sqrt(np.diag(gram)).copy()
    scale[~(scale > 0)] = 1.0
    scaled = gram / np.outer(scale, scale)
    scaled[np.diag_indices_from(scaled)] += 1e-12  # a parameter without data must not break it
    rhs_scaled = rhs / scale
    solution = np.linalg.solve(scaled, rhs_scaled)
    lo, hi = lower * scale, upper * scale
    if np.all(solution >= lo) and np.all(solution <= hi):
        return solution / scale
    factor = np.linalg.cholesky(scaled)
    result = lsq_linear(factor.T, solve_triangular(factor, rhs_scaled, lower=True),
                        bounds=(lo, hi), method='bvls')
    return result.x / scale


def bounded_least_squares(fun: Callable[[NDArray[np.float64]], NDArray[np.float64]],
                          x0: NDArray[np.float64], lower: Sequence[float],
                          upper: Sequence[float], max_nfev: int, tol: float = 1e-10) -> Any:
    """``scipy.optimize.least_squares`` (trf, Jacobian scaling) from x0 moved inside the bounds."""
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    x0 = np.clip(x0, lower + 1e-9, upper - 1e-9)
    return least_squares(fun, x0, bounds=(lower, upper), method='trf', x_scale='jac',
                         max_nfev=max_nfev, xtol=tol, ftol=tol, gtol=tol)


def quadratic_through(nodes: NDArray[np.float64], values: NDArray[np.float64]
                      ) -> NDArray[np.float64]:
    """Coefficients (highest first) of the quadratic through three points."""
    return np.polyfit(nodes, values, 2)


def lagrange(nodes: NDArray[np.float64], x: NDArray[np.float64]) -> NDArray[np.float64]:
    """Lagrange basis of ``nodes`` at ``x``: shape (x.size, nodes.size)."""
    basis = np.ones((x.size, nodes.size))
    for j, node_j in enumerate(nodes):
        for m, node_m in enumerate(nodes):
            if m != j:
                basis[:, j] *= (x - node_m) / (node_j - node_m)
    return basis


def to_jsonable(value: Any) -> Any:
    """Return ``value`` with NumPy arrays and scalars turned into lists and Python numbers."""
    if isinstance(value, dict):
        return {k: to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value
