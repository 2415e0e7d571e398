# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
State-model inverse of a Spencer damper: the command at the reconstructed internal state.

Why
---
The network sees stroke, stroke rate and the request, not the Spencer
model's internal states, the evolutionary variable z and the element
stretch w = x - y. For the Spencer damper identified on the shared bench
record the Elman network tracked force to 14.7 / 9.7 / 6.7 / 5.2 / 7.3 % of
the RMS request on road classes A-E; every request of those test runs lies
inside the force band at the damper's true state *and* at the state the
network's own currents drove it to, so none of that error is a request the
damper cannot give: it is the network not knowing (z, w). An inverse running
beside the plant knows the stroke history and its own command history, so it
can carry (z, w) itself, step by step, with the plant's own update.

Step (one sample of one damper; state s = (z, w mm, previous stroke m))
-----------------------------------------------------------------------
The convention of the data and of the network (sample k: the stroke after
the step, the force there, the command in effect over the step that ended
at k)::

    dx   = stroke - s.x_prev                                   (mm)
    F(u) = SpencerDamper.force(stroke, rate, spencer_update(z, w, dx, dt, u))
    F_g  = F(g u_max / (G - 1)),  g = 0 .. G - 1                (the grid)
    max F_g - min F_g < tie_N    -> the fallback (the network's answer): the
                                    force hardly depends on the command here
    first grid cell whose ends bracket the request
                                 -> Illinois regula falsi in it (to 1e-9 N)
    no cell brackets it          -> the grid command nearest the request (the
                                    damper cannot give it at this state)
    s <- (spencer_update(z, w, dx, dt, u), stroke)

The state is reset to rest (z = 0, w = 0, stroke 0), as the data start.
:func:`state_model_step` is the vectorised NumPy reference;
:func:`mr_inverse_model.kernels.state_model_current` is its compiled
one-sample twin (the ROS node, the fused loop); a test holds them equal.
This module imports the plant's NumPy model (one definition of the physics),
no torch, no ROS.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Mapping

from mr_damper_plant.damper import M_PER_MM
from mr_damper_plant.params import DamperParams, ParameterError
from mr_damper_plant.spencer import spencer_update, SpencerDamper
from mr_damper_plant.spencer_kernels import spencer_table
import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ['StateModel', 'state_model_step', 'state_model_for', 'MODEL_SOLVED', 'MODEL_TIE',
           'MODEL_NEAREST', 'STATE_SIZE', 'DEFAULT_GRID', 'DEFAULT_TIE_N', 'ROOT_TOLERANCE_N',
           'ROOT_ITERATIONS']

#: How :func:`state_model_step` chose a row's command.
MODEL_SOLVED, MODEL_TIE, MODEL_NEAREST = 0, 1, 2
#: Entries of one damper's state: z, w (mm), previous stroke (m).
STATE_SIZE = 3
#: Commands of the bracketing grid (0 .. u_max).
DEFAULT_GRID = 5
#: Below this spread (N) of the grid's forces the command hardly shows: the fallback answers.
DEFAULT_TIE_N = 1.0
#: The root is accepted when its force is this close (N) to the request.
ROOT_TOLERANCE_N = 1e-9
#: Most regula falsi steps per sample (an affine F(u) needs one).
ROOT_ITERATIONS = 60


@dataclass(frozen=True)
class StateModel:
    """
    The damper an inverse carries a state of, and the settings of the root search.

    Attributes
    ----------
    damper : DamperParams
        A ``model: spencer`` damper (the one the network's data came from).
    dt_s : float
        Sample time (s) of the calls (the network's, 1 ms).
    grid : int
        Commands of the bracketing grid, >= 2.
    tie_N : float
        Spread of the grid's forces (N) below which the fallback answers.

    """

    damper: DamperParams
    dt_s: float = 1e-3
    grid: int = DEFAULT_GRID
    tie_N: float = DEFAULT_TIE_N

    def __post_init__(self) -> None:
        if self.damper.model != 'spencer':
            raise ValueError(f"a state model needs a 'spencer' damper, got {self.damper.model!r}")
        if not (math.isfinite(self.dt_s) and self.dt_s > 0):
            raise ValueError(f'dt_s must be > 0 s, got {self.dt_s}')
        if int(self.grid) != self.grid or self.grid < 2:
            raise ValueError(f'grid must be an integer >= 2, got {self.grid}')
        if not (math.isfinite(self.tie_N) and self.tie_N >= 0):
            raise ValueError(f'tie_N must be >= 0 N, got {self.tie_N}')

    @property
    def plant(self) -> SpencerDamper:
        """Return the damper object (NumPy model)."""
        return SpencerDamper(self.damper)

    @property
    def current_max(self) -> float:
        """Largest command (A or V, the damper's unit)."""
        return float(self.damper.current_max_A)

    def to_mapping(self) -> dict[str, Any]:
        """Plain JSON-able form (the weight file's ``state_model``)."""
        return {'family': 'spencer', 'dt_s': float(self.dt_s), 'grid': int(self.grid),
                'tie_N': float(self.tie_N), 'damper': self.damper.to_mapping()}

    @classmethod
    def from_mapping(cls, data: Any, source: str) -> 'StateModel':
        """Parse :meth:`to_mapping`'s form; ValueError naming ``source`` if it is not one."""
        if not isinstance(data, Mapping) or data.get('family') != 'spencer':
            raise ValueError(f"{source}: state_model must be a mapping with family 'spencer', "
                             f'got {data!r:.120}')
        try:
            damper = DamperParams.from_mapping(data.get('damper') or {},
                                               f'{source}: state_model.damper')
            return cls(damper, float(data.get('dt_s', 1e-3)), int(data.get('grid', DEFAULT_GRID)),
                       float(data.get('tie_N', DEFAULT_TIE_N)))
        except (ParameterError, TypeError) as exc:
            raise ValueError(' '.join(str(exc).split())) from None
        except ValueError as exc:
            raise ValueError(f'{source}: state_model: {exc}') from None

    def vector(self) -> NDArray[np.float64]:
        """
        Return the kernel's vector: dt, v_t, u_max, grid, tie, table width, then the table.

        The table is :func:`~mr_damper_plant.spencer_kernels.spencer_table` (11 rows).
        """
        table = spencer_table(self.damper)
        head = [self.dt_s, self.damper.tanh_velocity_m_per_s, self.current_max,
                float(self.grid), self.tie_N, float(table.shape[1])]
        return np.ascontiguousarray(np.concatenate([np.asarray(head, dtype=float),
                                                    table.ravel()]))


def _force_after(plant: SpencerDamper, state: NDArray[np.float64], dx_mm, stroke, rate, dt_s,
                 command):
    """Force (N), z, w after one step from ``state`` at ``command``; all of shape (rows,)."""
    c = plant.coefficients(command)
    z, w = spencer_update(state[:, 0], state[:, 1], dx_mm, dt_s, c)
    return SpencerDamper.force(stroke, rate, z, w, c), z, w


def state_model_step(model: StateModel, state: NDArray[np.float64], stroke_m: ArrayLike,
                     stroke_rate_m_per_s: ArrayLike, force_request_N: ArrayLike,
                     fallback: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.int8]]:
    """
    Command of every row from its reconstructed state; the NumPy reference of the module's step.

    Parameters
    ----------
    model : StateModel
        The damper and the search settings.
    state : ndarray, shape (rows, 3)
        z, w (mm), previous stroke (m) of each row; advanced in place.
    stroke_m, stroke_rate_m_per_s, force_request_N : array_like, shape (rows,)
        Stroke (m), stroke rate (m/s) and request (N) of the sample, all finite.
    fallback : array_like, shape (rows,)
        The command where the force hardly depends on it (the network's, in [0, u_max]).

    Returns
    -------
    command : ndarray, shape (rows,)
        In [0, u_max] (A or V).
    how : ndarray of int8, shape (rows,)
        :data:`MODEL_SOLVED`, :data:`MODEL_TIE` or :data:`MODEL_NEAREST`.

    """
    plant = model.plant
    rows = state.shape[0]
    stroke = np.broadcast_to(np.asarray(stroke_m, dtype=float), (rows,))
    rate = np.broadcast_to(np.asarray(stroke_rate_m_per_s, dtype=float), (rows,))
    request = np.broadcast_to(np.asarray(force_request_N, dtype=float), (rows,))
    fallback = np.broadcast_to(np.asarray(fallback, dtype=float), (rows,))
    dx = (stroke - state[:, 2]) / M_PER_MM
    u_max, grid = model.current_max, int(model.grid)
    levels = u_max * np.arange(grid) / (grid - 1)

    def force(command):
        return _force_after(plant, state, dx, stroke, rate, model.dt_s, command)[0]

    forces = np.stack([force(np.full(rows, u)) for u in levels])  # (grid, rows)
    tie = forces.max(axis=0) - forces.min(axis=0) < model.tie_N
    g = forces - request
    bracket = g[:-1] * g[1:] <= 0.0
    has = bracket.any(axis=0) & ~tie
    cell = np.argmax(bracket, axis=0)
    take = np.arange(rows)
    a, b = levels[cell], levels[cell + 1]
    ga, gb = g[cell, take], g[cell + 1, take]
    # Orient each cell so that h(a) <= 0 <= h(b).
    s = np.where(gb >= ga, 1.0, -1.0)
    ha, hb = s * ga, s * gb
    command = np.where(ha == 0.0, a, b)
    active = has & (ha != 0.0) & (hb != 0.0)
    side = np.zeros(rows)
    for _ in range(ROOT_ITERATIONS):
        if not active.any():
            break
        c = np.where(active, (a * hb - b * ha) / np.where(active, hb - ha, 1.0), a)
        hc = s * (force(c) - request)
        upper = active & (hc > 0.0)
        lower = active & ~(hc > 0.0)
        b, hb = np.where(upper, c, b), np.where(upper, hc, hb)
        ha = np.where(upper & (side == -1.0), 0.5 * ha, ha)
        a, ha = np.where(lower, c, a), np.where(lower, hc, ha)
        hb = np.where(lower & (side == 1.0), 0.5 * hb, hb)
        side = np.where(upper, -1.0, np.where(lower, 1.0, side))
        command = np.where(active, c, command)
        active = active & ~((np.abs(hc) <= ROOT_TOLERANCE_N) | (b - a <= 0.0))
    nearest = levels[np.argmin(np.abs(g), axis=0)]
    command = np.where(tie, fallback, np.where(has, command, nearest))
    command = np.minimum(np.maximum(command, 0.0), u_max)
    how = np.where(tie, MODEL_TIE, np.where(has, MODEL_SOLVED, MODEL_NEAREST)).astype(np.int8)
    _, z, w = _force_after(plant, state, dx, stroke, rate, model.dt_s, command)
    state[:, 0], state[:, 1], state[:, 2] = z, w, stroke
    return command, how


def state_model_for(damper: DamperParams, dt_s: float = 1e-3) -> StateModel | None:
    """Return the state model an inverse trained on ``damper`` carries (None: Bouc-Wen)."""
    return StateModel(damper, float(dt_s)) if damper.model == 'spencer' else None
