# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Compiled closed loop for the optimiser and the study (numba).

:func:`run_batch` runs many (law parameters, road) pairs through the same
loop as :func:`~mr_suspension_control.sim.closed_loop.simulate_closed_loop` and
returns RMS figures instead of time histories. It writes none of the
physics, control or inverse arithmetic itself: it calls the plant's kernels
(:mod:`mr_damper_plant.kernels`), the compiled laws (:func:`.law_kernels.law_output`,
dispatched by the registry's kernel code) and the inverse's one-sample
step (:func:`mr_inverse_model.kernels.inverse_current`: the network, and the damper's
state model where the weights carry one). The NumPy path stays
the reference; a test holds the two equal.

Skipping scikit-fuzzy per step is what makes the grey wolf search possible:
the fuzzy law reads the compiled surface of :mod:`.fuzzy` here too.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, NamedTuple

from mr_damper_plant import kernels
from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import QuarterCarParams
from mr_damper_plant.spencer import SpencerDamper
from mr_damper_plant.spencer_car import SpencerQuarterCar
from mr_damper_plant.spencer_kernels import spencer_measure_one, spencer_step_one, spencer_table
from mr_inverse_model.kernels import inverse_current, NetworkArrays
from numba import njit, prange
import numpy as np

from ..laws.fuzzy import default_surface, FuzzySurface
from ..laws.kernels import band_vector, law_output
from ..laws.registry import get_law

__all__ = ['PlantArrays', 'plant_arrays', 'BOUC_WEN', 'SPENCER', 'LawArrays', 'LoopModel',
           'run_batch', 'evaluate', 'FIGURES',
           'accumulate_sample', 'write_figures', 'gain_rows']

#: Figures returned per run: RMS body acceleration, deflection, tyre load; mean current.
FIGURES = ('rms_body_accel', 'rms_deflection', 'rms_tire_load', 'mean_current_A')
#: Running sums of a run: acceleration^2, deflection^2, tyre load^2, current, samples.
N_SUMS = 5


@njit(cache=True)
def accumulate_sample(sums, state, body_acc, tire, current):
    """
    Add one counted sample to ``sums`` (:data:`N_SUMS`,): the one definition of the figures.

    ``state`` is the quarter car's (6, 1) state before the step (deflection = x_b - x_w).
    Every compiled loop of the study (this module's, the references') calls it.
    """
    deflection = state[0, 0] - state[2, 0]
    sums[0] += body_acc * body_acc
    sums[1] += deflection * deflection
    sums[2] += tire * tire
    sums[3] += current
    sums[4] += 1.0


@njit(cache=True)
def write_figures(sums, out_row):
    """Turn the running sums into :data:`FIGURES` in ``out_row`` (4,)."""
    count = sums[4]
    out_row[0] = math.sqrt(sums[0] / count)
    out_row[1] = math.sqrt(sums[1] / count)
    out_row[2] = math.sqrt(sums[2] / count)
    out_row[3] = sums[3] / count


#: :attr:`PlantArrays.family` codes: the paper's Bouc-Wen damper, the Spencer damper.
BOUC_WEN, SPENCER = 0, 1


class PlantArrays(NamedTuple):
    """The quarter car as the plant's kernels take it (either damper family)."""

    car: np.ndarray         #: :func:`mr_damper_plant.kernels.car_vector`
    table: np.ndarray       #: ``damper_table`` (Bouc-Wen) or ``spencer_table`` (Spencer)
    current_max: float      #: A (or V: the damper's command unit)
    dt: float               #: s
    family: int = BOUC_WEN  #: :data:`BOUC_WEN` or :data:`SPENCER`
    tanh_velocity: float = 0.0  #: Spencer: v_t of the tanh element (m/s)
    lag: float = 0.0        #: Spencer: per-step decay of the command lag, rising
    fall_lag: float = 0.0   #: Spencer: the same, falling


def plant_arrays(car_params: QuarterCarParams, damper: Any, dt_s: float) -> PlantArrays:
    """Return the :class:`PlantArrays` of a quarter car with ``damper`` (either family)."""
    if isinstance(damper, SpencerDamper):
        lag, fall_lag = SpencerQuarterCar(car_params, damper, 1, dt_s).lag_factors
        return PlantArrays(kernels.car_vector(car_params, dt_s), spencer_table(damper.params),
                           float(damper.current_max_A), float(dt_s), SPENCER,
                           float(damper.params.tanh_velocity_m_per_s), float(lag),
                           float(fall_lag))
    return PlantArrays(kernels.car_vector(car_params, dt_s), kernels.damper_table(damper.params),
                       float(damper.current_max_A), float(dt_s))


@njit(cache=True)
def _measure(plant, state, w, road):
    if plant.family == SPENCER:
        return spencer_measure_one(state, w, 0, road, plant.car, plant.table,
                                   plant.tanh_velocity)
    return kernels.measure_one(state, 0, road, plant.car, plant.table)


@njit(cache=True)
def _step(plant, state, w, current, road0, road1):
    if plant.family == SPENCER:
        spencer_step_one(state, w, 0, current, road0, road1, plant.car, plant.table,
                         plant.tanh_velocity, plant.lag, plant.fall_lag, plant.current_max,
                         plant.dt)
    else:
        kernels.step_one(state, 0, current, road0, road1, plant.car, plant.table,
                         plant.current_max, plant.dt)


class LawArrays(NamedTuple):
    """A compiled law: its kernel code and what the kernels read besides the gains."""

    code: int               #: registry kernel code (:func:`.law_kernels.law_output`)
    force: bool             #: output is a force request (goes through the inverse)
    band: np.ndarray        #: (7,) band vector of :mod:`.law_kernels`
    surface: np.ndarray     #: (G, G) fuzzy surface values


@njit(cache=True, parallel=True)
def run_batch(law, params, roads, settle, plant, inverse):
    """
    Closed-loop runs of one law; run b uses ``params[b]`` on ``roads[b]``.

    Parameters
    ----------
    law : LawArrays
        The law to run.
    params : ndarray, shape (batch, n_params)
        Gains in the registry's order.
    roads : ndarray, shape (batch, n_samples)
        Road heights (m).
    settle : int
        Samples dropped at the start of every figure.
    plant : PlantArrays
        The quarter car and its damper.
    inverse : NetworkArrays
        The inverse model (force laws).

    Returns
    -------
    ndarray, shape (batch, 4)
        The :data:`FIGURES` of each run.

    """
    batch, n_samples = roads.shape
    out = np.zeros((batch, 4))
    hidden = inverse.w_in.shape[0]
    ratio = plant.car[4]
    for b in prange(batch):
        state = np.zeros((6, 1))
        w = np.zeros(1)
        state[0, 0] = roads[b, 0]
        state[2, 0] = roads[b, 0]
        h = np.zeros(hidden)
        h_new = np.zeros(hidden)
        s = np.zeros(3)  # the inverse's state model: z, w (mm), previous stroke (m)
        p = params[b]
        sums = np.zeros(N_SUMS)
        for k in range(n_samples):
            stroke, rate, force, body_acc, tire = _measure(plant, state, w, roads[b, k])
            v_s = state[1, 0]
            value = law_output(law.code, p, law.surface, law.band, ratio, v_s, stroke, rate)
            if law.force:
                current = inverse_current(inverse, h, h_new, s, stroke, rate, value)[0]
            else:
                current = value
            if k >= settle:
                accumulate_sample(sums, state, body_acc, tire, current)
            if k + 1 < n_samples:
                _step(plant, state, w, current, roads[b, k], roads[b, k + 1])
        write_figures(sums, out[b])
    return out


def gain_rows(entry: Any, params: np.ndarray, n_roads: int) -> np.ndarray:
    """
    Return ``params`` as the contiguous (batch, n_gains) rows a compiled loop reads.

    A law without gains gets a column of zeros per road (its kernel reads none);
    a law with gains must get exactly one column per registry gain, since a
    compiled kernel reads its gains by position, unchecked.
    """
    if not entry.gains:
        return np.zeros((n_roads, 1))
    params = np.ascontiguousarray(np.atleast_2d(params), dtype=float)
    if params.shape[1] != len(entry.gains):
        raise ValueError(f'{entry.name} takes {len(entry.gains)} gains per row '
                         f'({", ".join(entry.gain_names)}), got {params.shape[1]}')
    return params


@dataclass
class LoopModel:
    """
    Everything :func:`run_batch` needs but the law: plant, surface and inverse arrays.

    ``inverse`` is a run-time inverse (:class:`mr_inverse_model.runtime.NetworkInverse`)
    or its :class:`~mr_inverse_model.kernels.NetworkArrays`.
    """

    car_params: QuarterCarParams
    damper: BoucWenDamper | SpencerDamper
    inverse: Any
    dt_s: float = 1e-3
    surface: FuzzySurface | None = None
    plant: PlantArrays = field(init=False)

    def __post_init__(self) -> None:
        if self.surface is None:
            self.surface = default_surface()
        self.plant = plant_arrays(self.car_params, self.damper, self.dt_s)
        self._band = band_vector(self.damper)
        self._inverse = (self.inverse if isinstance(self.inverse, NetworkArrays)
                         else self.inverse.arrays)

    def law_arrays(self, law: str) -> LawArrays:
        entry = get_law(law)
        if entry.kernel is None:
            raise ValueError(f'law {entry.name!r} has no compiled kernel')
        surface = self.surface if entry.surface is None else entry.surface()
        return LawArrays(entry.kernel, entry.force, self._band,
                         np.ascontiguousarray(surface.values))

    def run(self, law: str, params: np.ndarray, roads: np.ndarray, settle_s: float = 0.0
            ) -> np.ndarray:
        """
        Return the figures (batch, 4) of ``law`` with ``params[b]`` on ``roads[b]``.

        The gains in ``params[b]`` are in registry order.
        """
        roads = np.ascontiguousarray(np.atleast_2d(roads), dtype=float)
        params = gain_rows(get_law(law), params, roads.shape[0])
        if params.shape[0] != roads.shape[0]:
            raise ValueError(f'params has {params.shape[0]} rows for {roads.shape[0]} roads')
        settle = int(round(settle_s / self.dt_s))
        return run_batch(self.law_arrays(law), params, roads, settle, self.plant, self._inverse)


def evaluate(model: LoopModel, law: str, candidates: np.ndarray, roads: np.ndarray,
             settle_s: float = 0.0) -> np.ndarray:
    """
    Figures averaged over roads for each candidate: shape (n_candidates, 4).

    Every candidate runs on every road (the same roads for all), all in one batch.
    """
    candidates = np.atleast_2d(np.asarray(candidates, dtype=float))
    roads = np.atleast_2d(roads)
    n_c, n_r = candidates.shape[0], roads.shape[0]
    params = np.repeat(candidates, n_r, axis=0)
    tiled = np.tile(roads, (n_c, 1))
    figures = model.run(law, params, tiled, settle_s)
    return figures.reshape(n_c, n_r, -1).mean(axis=1)
