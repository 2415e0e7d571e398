# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The fuzzy skyhook inference system of the paper's section 4.2, and its lookup surface.

Inputs (both scaled into the universe [-1, 1]): the sprung-mass velocity
times K_a and the relative (stroke) velocity times K_v, five triangular sets
each (NB, NS, ZE, PS, PB). Output on [0, 1], four triangular sets (ZE, S, M,
B). Mamdani min/max inference with the 5 x 5 rules of Table 3 and centroid
defuzzification.

The system is defined once with scikit-fuzzy (:func:`build_skfuzzy_system`)
and evaluated there on a regular grid; the loop then reads that surface with
bilinear interpolation (:class:`FuzzySurface`), which differs from
scikit-fuzzy's own centroid by well under 0.01 (a test bounds it) and costs
nanoseconds instead of the 0.7-19 ms of one ``compute()``.

The paper's output sets have a defect: the centroid of ZE alone is 1/9 =
0.11, so the output never falls below 0.11 and the law always adds damping.
``full_range=True`` builds the repaired variant: the same rules and input
sets, the output sets symmetric triangles centred on 0, 1/3, 2/3 and 1 on the
extended universe [-1/3, 4/3] (shouldered sets), so ZE alone defuzzifies to
0 (no added force) and B alone to 1.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
import hashlib
import os
from pathlib import Path
import warnings

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['INPUT_SETS', 'OUTPUT_SETS', 'RULE_TABLE', 'build_skfuzzy_system', 'skfuzzy_output',
           'FuzzySurface', 'default_surface', 'full_range_surface', 'SURFACE_POINTS']

INPUT_SETS = ('NB', 'NS', 'ZE', 'PS', 'PB')
OUTPUT_SETS = ('ZE', 'S', 'M', 'B')
#: Triangles (a, b, c) of the input sets on [-1, 1].
_INPUT_TRIANGLES = ((-1.0, -1.0, -0.5), (-1.0, -0.5, 0.0), (-0.5, 0.0, 0.5), (0.0, 0.5, 1.0),
                    (0.5, 1.0, 1.0))
#: Triangles of the output sets on [0, 1].
_OUTPUT_TRIANGLES = ((0.0, 0.0, 1 / 3), (0.0, 1 / 3, 2 / 3), (1 / 3, 2 / 3, 1.0),
                     (2 / 3, 1.0, 1.0))
#: Full-range variant: symmetric triangles on [-1/3, 4/3], so ZE means no added force.
_FULL_RANGE_UNIVERSE = (-1 / 3, 4 / 3)
_FULL_RANGE_TRIANGLES = ((-1 / 3, 0.0, 1 / 3), (0.0, 1 / 3, 2 / 3), (1 / 3, 2 / 3, 1.0),
                         (2 / 3, 1.0, 4 / 3))
#: Table 3: RULE_TABLE[i][j] is the output set for V_s = INPUT_SETS[i], V_rel = INPUT_SETS[j].
RULE_TABLE = (
    ('B', 'M', 'S', 'ZE', 'ZE'),
    ('M', 'S', 'ZE', 'ZE', 'ZE'),
    ('S', 'ZE', 'ZE', 'ZE', 'S'),
    ('ZE', 'ZE', 'ZE', 'S', 'M'),
    ('ZE', 'ZE', 'S', 'M', 'B'),
)
#: Grid points per axis of the compiled surface.
SURFACE_POINTS = 101
_UNIVERSE_POINTS = 201  # resolution of scikit-fuzzy's universes


def build_skfuzzy_system(full_range: bool = False):
    """
    Build the controller as a scikit-fuzzy ``ControlSystemSimulation``.

    Antecedents ``body_velocity`` and ``relative_velocity`` (scaled, on
    [-1, 1]), consequent ``damping_factor`` on [0, 1] (the paper's sets) or,
    with ``full_range``, on [-1/3, 4/3] with the shouldered sets (output in [0, 1]).
    """
    import skfuzzy as fuzz
    from skfuzzy import control as ctrl

    universe = np.linspace(-1.0, 1.0, _UNIVERSE_POINTS)
    body = ctrl.Antecedent(universe, 'body_velocity')
    relative = ctrl.Antecedent(universe, 'relative_velocity')
    lo, hi = _FULL_RANGE_UNIVERSE if full_range else (0.0, 1.0)
    points = _UNIVERSE_POINTS if not full_range else 2 * (_UNIVERSE_POINTS - 1) * 5 // 6 + 1
    factor = ctrl.Consequent(np.linspace(lo, hi, points), 'damping_factor',
                             defuzzify_method='centroid')
    triangles = _FULL_RANGE_TRIANGLES if full_range else _OUTPUT_TRIANGLES
    for variable in (body, relative):
        for name, tri in zip(INPUT_SETS, _INPUT_TRIANGLES):
            variable[name] = fuzz.trimf(variable.universe, list(tri))
    for name, tri in zip(OUTPUT_SETS, triangles):
        factor[name] = fuzz.trimf(factor.universe, list(tri))
    rules = [ctrl.Rule(body[INPUT_SETS[i]] & relative[INPUT_SETS[j]], factor[RULE_TABLE[i][j]])
             for i in range(5) for j in range(5)]
    return ctrl.ControlSystemSimulation(ctrl.ControlSystem(rules))


def skfuzzy_output(scaled_body_velocity: ArrayLike, scaled_relative_velocity: ArrayLike,
                   full_range: bool = False) -> NDArray[np.float64]:
    """scikit-fuzzy's own centroid output for inputs already scaled into [-1, 1]."""
    body = np.clip(np.asarray(scaled_body_velocity, dtype=float), -1.0, 1.0)
    relative = np.clip(np.asarray(scaled_relative_velocity, dtype=float), -1.0, 1.0)
    shape = np.broadcast_shapes(body.shape, relative.shape)
    sim = build_skfuzzy_system(full_range)
    with warnings.catch_warnings():
        # scikit-fuzzy 0.5.0 calls np.maximum with three positional arguments (numpy 2.4).
        warnings.simplefilter('ignore', DeprecationWarning)
        sim.input['body_velocity'] = np.broadcast_to(body, shape).ravel()
        sim.input['relative_velocity'] = np.broadcast_to(relative, shape).ravel()
        sim.compute()
        return np.asarray(sim.output['damping_factor'], dtype=float).reshape(shape)


@dataclass(frozen=True)
class FuzzySurface:
    """
    The fuzzy controller compiled to a regular grid on [-1, 1]^2.

    ``values[i, j]`` is the output at body-velocity input ``grid[i]`` and
    relative-velocity input ``grid[j]``.
    """

    grid: NDArray[np.float64]
    values: NDArray[np.float64]

    def __call__(self, scaled_body_velocity: ArrayLike, scaled_relative_velocity: ArrayLike
                 ) -> NDArray[np.float64]:
        """Bilinear interpolation; inputs are clipped to the universe [-1, 1]."""
        n = self.grid.size - 1
        u = (np.clip(np.asarray(scaled_body_velocity, dtype=float), -1.0, 1.0) + 1.0) * 0.5 * n
        v = (np.clip(np.asarray(scaled_relative_velocity, dtype=float), -1.0, 1.0) + 1.0) * 0.5 * n
        i = np.minimum(u.astype(np.intp), n - 1)
        j = np.minimum(v.astype(np.intp), n - 1)
        fu = u - i
        fv = v - j
        t = self.values
        return ((1 - fu) * (1 - fv) * t[i, j] + fu * (1 - fv) * t[i + 1, j]
                + (1 - fu) * fv * t[i, j + 1] + fu * fv * t[i + 1, j + 1])


def _definition_key(points: int, full_range: bool = False) -> str:
    """Hash of everything the surface depends on, so a cached copy is never stale."""
    import skfuzzy
    sets = (_FULL_RANGE_UNIVERSE, _FULL_RANGE_TRIANGLES) if full_range else _OUTPUT_TRIANGLES
    text = repr((_INPUT_TRIANGLES, sets, RULE_TABLE, _UNIVERSE_POINTS, points,
                 skfuzzy.__version__))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _cache_dir() -> Path:
    return Path(os.environ.get('XDG_CACHE_HOME', Path.home() / '.cache')) / 'mrsus'


#: Grid points (row, column fractions of the grid) a cached surface is re-evaluated at by
#: scikit-fuzzy before use: corners, centre and interior points (about 0.1 s in all).
_SPOT_CHECK = tuple((a, b) for a in (0.0, 0.13, 0.37, 0.5, 0.71, 1.0)
                    for b in (0.0, 0.29, 0.5, 0.83, 1.0))
_SPOT_TOLERANCE = 1e-9


def _content_sha256(values: NDArray[np.float64]) -> str:
    return hashlib.sha256(np.ascontiguousarray(values, dtype='<f8').tobytes()).hexdigest()


def _verified_cache(path: Path, points: int, full_range: bool,
                    grid: NDArray[np.float64]) -> NDArray[np.float64] | None:
    """
    Return the cached surface at ``path`` if it passes every check, else None (warned).

    Checks, in order: the ``.npy`` loads without pickles with the right shape and
    finite values; its content's SHA-256 equals the one written beside it
    (``.sha256``), so a truncated, corrupted or edited file is refused; and
    scikit-fuzzy itself, re-evaluated at :data:`_SPOT_CHECK` grid points, gives the
    cached values, so a file that is self-consistent but not this system's surface
    is refused too.
    """
    if not path.exists():
        return None
    try:
        cached = np.load(path, allow_pickle=False)
        digest = path.with_suffix('.sha256').read_text(encoding='ascii').strip()
    except (OSError, ValueError, UnicodeDecodeError) as exc:
        problem = f'unreadable ({type(exc).__name__})'
    else:
        if cached.shape != (points, points) or cached.dtype != np.float64:
            problem = f'shape {cached.shape} {cached.dtype}, expected ({points}, {points})'
        elif not np.all(np.isfinite(cached)):
            problem = 'non-finite values'
        elif _content_sha256(cached) != digest:
            problem = 'content does not match its SHA-256'
        else:
            rows = [round(a * (points - 1)) for a, _ in _SPOT_CHECK]
            cols = [round(b * (points - 1)) for _, b in _SPOT_CHECK]
            fresh = skfuzzy_output(grid[rows], grid[cols], full_range)
            error = float(np.max(np.abs(fresh - cached[rows, cols])))
            if error <= _SPOT_TOLERANCE:
                return cached
            problem = f'differs from scikit-fuzzy by {error:.3g} at a checked point'
    warnings.warn(f'fuzzy surface cache {path}: {problem}; rebuilding it', stacklevel=3)
    return None


@lru_cache(maxsize=4)
def default_surface(points: int = SURFACE_POINTS, full_range: bool = False) -> FuzzySurface:
    """
    Return the scikit-fuzzy system evaluated once on a ``points`` x ``points`` grid.

    Building takes 2-9 s, so the values are kept in ``$XDG_CACHE_HOME/mrsus``
    (a plain ``.npy`` and its content's SHA-256 beside it, keyed by a hash of the
    rules, the sets and the scikit-fuzzy version). A cached copy is verified before
    use (:func:`_verified_cache`); a missing, unreadable, mismatched or tampered one is
    rebuilt, with a warning for all but a missing one.
    """
    grid = np.linspace(-1.0, 1.0, points)
    path = _cache_dir() / f'fuzzy_surface_{_definition_key(points, full_range)}.npy'
    values = _verified_cache(path, points, full_range, grid)
    if values is None:
        body, relative = np.meshgrid(grid, grid, indexing='ij')
        values = np.asarray(skfuzzy_output(body, relative, full_range), dtype=np.float64)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            temporary = path.with_suffix(f'.{os.getpid()}.tmp.npy')
            np.save(temporary, values)
            digest = path.with_suffix(f'.{os.getpid()}.tmp.sha256')
            digest.write_text(_content_sha256(values) + '\n', encoding='ascii')
            # The digest lands first: a reader between the two sees a mismatch and rebuilds.
            os.replace(digest, path.with_suffix('.sha256'))
            os.replace(temporary, path)
        except OSError:
            pass  # a read-only home only costs the rebuild next time
    values = np.array(values, dtype=float)
    values.setflags(write=False)
    return FuzzySurface(grid=grid, values=values)


def full_range_surface(points: int = SURFACE_POINTS) -> FuzzySurface:
    """Return the repaired variant's surface (output sets whose ZE means no added force)."""
    return default_surface(points, full_range=True)
