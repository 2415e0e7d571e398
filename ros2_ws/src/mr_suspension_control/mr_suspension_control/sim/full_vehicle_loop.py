# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The full vehicle's closed loop offline (numba).

:func:`run_full_batch` runs many (gains, two-track road) pairs through the loop the
lockstep full-vehicle graph runs - the plant's kernels
(:mod:`mr_damper_plant.full_vehicle_kernels`: measure sample k, step with the four
currents), the modal law (:func:`.modal.modal_forces_kernel`, as the modal controller node
calls it) and each corner's inverse (:func:`mr_inverse_model.kernels.network_current`, as
each inverse node calls it, its own Elman context per corner) - and returns RMS figures
(:data:`FULL_FIGURES`) instead of time histories. It writes no physics, law or inverse
arithmetic of its own; a test holds its final state equal, bit for bit, to the lockstep
graph's. ``passive`` runs 0 A on every corner.

The grey-wolf tuning of the modal law on it is :mod:`mr_suspension_control.tuning.tune_modal`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
import math
from typing import Any, Sequence

from mr_damper_plant.full_vehicle_kernels import fv_measure_one, fv_step_one
from mr_inverse_model.kernels import network_current, NetworkArrays
from numba import njit, prange
import numpy as np

from ..laws.kernels import law_output
from ..laws.modal import modal_forces_kernel

__all__ = ['FULL_FIGURES', 'FullVehicleLoop', 'run_full_batch', 'full_vehicle_roads']

#: Figures per run: RMS heave (m/s^2), pitch, roll (rad/s^2) and seat (m/s^2) acceleration,
#: the worst corner's RMS deflection (m) and dynamic tyre load (N), mean current (A).
FULL_FIGURES = ('rms_heave_accel', 'rms_pitch_accel', 'rms_roll_accel', 'rms_seat_accel',
                'rms_deflection_max_corner', 'rms_tire_load_max_corner', 'mean_current_A')
_PASSIVE, _MODAL, _CORNER = 0, 1, 2


@njit(cache=True, parallel=True)
def run_full_batch(mode, code, force, surface, gains, roads, settle, consts, tables, dt,
                   estimator, spreader, ratio, bands, inverse):
    """
    Closed-loop runs of the full vehicle; run b uses ``gains[b]`` on ``roads[b]``.

    Parameters
    ----------
    mode : int
        0 passive (0 A); 1 the modal law, each request through its corner's inverse; 2 a
        per-corner law (``code``), one per corner as the controller node runs it, a force
        law's request through that corner's inverse.
    code, force, surface
        The per-corner law: its kernel code (:func:`.law_kernels.law_output`), whether it
        outputs a force, the fuzzy surface values it reads.
    gains : ndarray, shape (batch, n_gains)
        Modal gains (:data:`.modal.MODAL_GAINS`) or the per-corner law's, registry order.
    roads : ndarray, shape (batch, 4, n_samples)
        Road heights under each wheel (m), corner order.
    settle : int
        Samples dropped at the start of every figure.
    consts, tables : ndarray
        :func:`mr_damper_plant.full_vehicle_kernels.vehicle_vector` and ``damper_tables``.
    dt : float
        Step (s).
    estimator, spreader, ratio, bands : ndarray
        As :class:`~.modal_controller_node.ModalControllerNode` holds them.
    inverse : NetworkArrays
        The inverse model, one context per corner.

    Returns
    -------
    figures : ndarray, shape (batch, 7)
        The :data:`FULL_FIGURES` of each run.
    final_state : ndarray, shape (batch, 22)
        Each vehicle's state after the last step (``FullVehicle.state``).
    history : ndarray, shape (batch, 4, n_samples)
        Heave (m/s^2), pitch, roll (rad/s^2) and seat (m/s^2) acceleration at every sample.

    """
    batch, _, n_samples = roads.shape
    out = np.zeros((batch, 7))
    final = np.zeros((batch, 22))
    history = np.zeros((batch, 4, n_samples))
    hidden = inverse.w_in.shape[0]
    for b in prange(batch):
        state = np.zeros((22, 1))
        m = np.zeros(47)
        h = np.zeros((4, hidden))
        h_new = np.zeros(hidden)
        v = np.zeros(4)
        x = np.zeros(4)
        r = np.zeros(4)
        request = np.zeros(4)
        command = np.zeros(4)
        road0 = np.zeros(4)
        road1 = np.zeros(4)
        sums = np.zeros(4)
        dfl2 = np.zeros(4)
        tire2 = np.zeros(4)
        cur = 0.0
        count = 0
        for k in range(n_samples):
            for i in range(4):
                road0[i] = roads[b, i, k]
            fv_measure_one(state, 0, road0, consts, tables, m)
            for j in range(4):
                history[b, j, k] = m[43 + j]
            if k >= settle:
                for j in range(3):
                    sums[j] += m[43 + j] * m[43 + j]
                sums[3] += m[46] * m[46]
                for i in range(4):
                    dfl2[i] += m[24 + i] * m[24 + i]
                    tire2[i] += m[28 + i] * m[28 + i]
                count += 1
            if mode == _MODAL:
                for i in range(4):
                    v[i] = m[i]
                    x[i] = m[8 + i]
                    r[i] = m[12 + i]
                modal_forces_kernel(v, x, r, gains[b], estimator, spreader, ratio, bands,
                                    request)
                for i in range(4):
                    current = network_current(inverse, h[i], h_new, x[i], r[i],
                                              request[i])[0]
                    command[i] = min(max(current, 0.0), inverse.current_max)
            elif mode == _CORNER:
                for i in range(4):
                    value = law_output(code, gains[b], surface, bands[i], ratio[i], m[i],
                                       m[8 + i], m[12 + i])
                    if force:
                        value = network_current(inverse, h[i], h_new, m[8 + i], m[12 + i],
                                                value)[0]
                    command[i] = min(max(value, 0.0), consts[8, i])
            if k >= settle:
                for i in range(4):
                    cur += command[i]
            if k + 1 < n_samples:
                for i in range(4):
                    road1[i] = roads[b, i, k + 1]
                fv_step_one(state, 0, command, road0, road1, consts, tables, dt)
        for j in range(4):
            out[b, j] = math.sqrt(sums[j] / count)
        worst_d = 0.0
        worst_t = 0.0
        for i in range(4):
            worst_d = max(worst_d, math.sqrt(dfl2[i] / count))
            worst_t = max(worst_t, math.sqrt(tire2[i] / count))
        out[b, 4] = worst_d
        out[b, 5] = worst_t
        out[b, 6] = cur / (4 * count)
        final[b] = state[:, 0]
    return out, final, history


@dataclass
class FullVehicleLoop:
    """
    Everything :func:`run_full_batch` needs but the gains and roads.

    ``params`` a :class:`~mr_damper_plant.full_vehicle.FullVehicleParams` (default the
    shipped file), ``inverse`` a run-time inverse or its ``NetworkArrays`` (default the
    shipped weights).
    """

    params: Any = None
    inverse: Any = None
    dt_s: float = 1e-3
    arrays: dict[str, Any] = field(init=False)

    def __post_init__(self) -> None:
        from mr_damper_plant import full_vehicle_kernels as fk
        from mr_damper_plant.full_vehicle import FullVehicle, load_full_vehicle

        from ..laws import kernels as lk
        from ..laws.modal import modal_matrices
        if self.params is None:
            self.params = load_full_vehicle()
        if self.inverse is None:
            from mr_inverse_model.runtime import load_inverse
            self.inverse = load_inverse()
        car = FullVehicle(self.params, dt_s=self.dt_s)
        _, estimator, spreader = modal_matrices(self.params.lever_x(), self.params.lever_y())
        self.arrays = {
            'consts': fk.vehicle_vector(car), 'tables': fk.damper_tables(car.dampers),
            'estimator': np.ascontiguousarray(estimator),
            'spreader': np.ascontiguousarray(spreader),
            'ratio': np.array(self.params.installation_ratio, dtype=float),
            'bands': np.stack([lk.band_vector(d) for d in car.dampers]),
            'inverse': (self.inverse if isinstance(self.inverse, NetworkArrays)
                        else self.inverse.arrays)}

    def run(self, law: str, gains: np.ndarray, roads: np.ndarray, settle_s: float = 0.0,
            details: bool = False) -> Any:
        """
        Return the figures (batch, 7) of ``law``, ``gains[b]`` on ``roads[b]`` (4, n).

        ``law``: passive, modal_skyhook or a per-corner law of the fused loop (every
        corner runs it, with the gains ``gains[b]`` in registry order). ``details``:
        return (figures, final states (batch, 22), histories (batch, 4, n)) instead.
        """
        from .fast_loop import gain_rows
        from ..laws.fuzzy import default_surface
        from ..laws.registry import FUSED_LAWS, get_law
        if law not in FUSED_LAWS and law != 'modal_skyhook':
            raise ValueError(f'the offline full-vehicle loop runs modal_skyhook and '
                             f'{list(FUSED_LAWS)}, not {law!r}')
        entry = get_law(law)
        roads = np.ascontiguousarray(roads, dtype=float)
        if roads.ndim == 2:
            roads = roads[None]
        gains = gain_rows(entry, gains, roads.shape[0])
        if gains.shape[0] != roads.shape[0]:
            raise ValueError(f'gains has {gains.shape[0]} rows for {roads.shape[0]} roads')
        if entry.name == 'modal_skyhook':
            mode, code = _MODAL, 0
        else:
            mode, code = (_PASSIVE if entry.name == 'passive' else _CORNER), entry.kernel
        surface = (default_surface() if entry.surface is None else entry.surface()).values
        a = self.arrays
        figures, state, history = run_full_batch(
            mode, code, entry.force, np.ascontiguousarray(surface), gains, roads,
            int(round(settle_s / self.dt_s)), a['consts'], a['tables'], self.dt_s,
            a['estimator'], a['spreader'], a['ratio'], a['bands'], a['inverse'])
        return (figures, state, history) if details else figures

    def evaluate(self, law: str, candidates: np.ndarray, roads: np.ndarray,
                 settle_s: float = 0.0) -> np.ndarray:
        """Figures averaged over ``roads`` (R, 4, n) for each candidate: (n_candidates, 7)."""
        candidates = np.atleast_2d(np.asarray(candidates, dtype=float))
        n_c, n_r = candidates.shape[0], roads.shape[0]
        params = np.repeat(candidates, n_r, axis=0)
        tiled = np.tile(roads, (n_c, 1, 1))
        return self.run(law, params, tiled, settle_s).reshape(n_c, n_r, -1).mean(axis=1)


def full_vehicle_roads(params: Any, road: str, seeds: Sequence[int], duration_s: float,
                       speed_m_per_s: float, dt_s: float = 1e-3) -> np.ndarray:
    """Two-track roads (len(seeds), 4, n) as the full-vehicle plant node makes them."""
    from mr_damper_plant.two_track import make_two_track_road
    return np.stack([make_two_track_road(road, speed_m_per_s, duration_s, dt_s, seed,
                                         0.5 * (params.track_front_m + params.track_rear_m),
                                         params.wheelbase_m) for seed in seeds])
