# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The two model families fitted to records, as variable projections on stacked segments.

The drive v reaches the effective command u through the driver/coil lag
(:func:`~mr_damper_plant.spencer.driver_lag`): rate eta while u rises and
eta_f while it falls (a driver that lets the coil current decay more slowly
than it drives it up), both fitted. Then either

* ``bouc_wen``, the paper's Eq. (1) with the laws of its Table 2 in u
  (c0 linear, A and alpha quadratic, the rest constant), or
* ``spencer``, the modified Bouc-Wen model (:mod:`~mr_damper_plant.spencer`)
  with alpha, c0 and c1 linear in u (Spencer et al. 1997), A, beta, gamma,
  n, k0, k1 constant, and in parallel the smooth viscoplastic element
  F_t(u) tanh(x' / v_t) with F_t linear in u: the yield force of the fluid
  outside the hysteresis loop, whose rounding at the yield velocity v_t and
  curvature after it the Bouc-Wen element alone does not give (on the record of
  Spencer's damper the held-out NRMSE goes from 13.7 % to about 8 % with it, see
  the package README).

Both use the gauge A(0) = gamma + beta (z saturates at 1 at u = 0; see
:mod:`~mr_damper_plant.identification.condition_fit`) and carry a constant force
offset (the load cell's zero and any preload) as a parameter of its own,
``force_offset_N``, not hidden in x0.

The optimiser moves only the parameters that shape the internal states; the
force is linear in the rest, solved exactly per trial by bounded linear least
squares:

* ``bouc_wen``: nonlinear log gamma, beta / gamma, n, log A(u_max/2)/A(0),
  log A(u_max)/A(0), log eta, log eta_f; linear c0 at 0 and u_max, alpha at
  0, u_max / 2, u_max, k0 and the offset (per-sample regressors, since u varies).
* ``spencer``: every law of the Bouc-Wen branch is divided by c1(0), which
  leaves the states z, w unchanged and scales the force; nonlinear are the
  normalised laws (log values at 0 and u_max of c1 / c1(0), c0 / c1(0),
  alpha / c1(0), log k0 / c1(0)), the shape (log gamma, beta / gamma, n), log
  eta, log eta_f and log v_t; linear c1(0), k1, the offset and F_t at 0 and
  u_max.
"""
from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Sequence

from numba import njit
import numpy as np
from numpy.typing import NDArray

from .numerics import bounded_gram_solve, lagrange, quadratic_through
from .records import Record
from ..damper import M_PER_MM
from ..params import DamperParams
from ..spencer import bouc_wen_z, spencer_run

__all__ = ['FAMILIES', 'Segments', 'segments', 'family']

FAMILIES = ('bouc_wen', 'spencer')
#: Weight of the prior that pins the BW A law where the data are blind to it (n = 1).
_A_LAW_PRIOR_WEIGHT = 1e-3
#: Bounds of the lag rate constants (1/s): from a slow coil to practically none at kHz rates.
_LAG_BOUNDS = (1.0, 1e4)
#: Bounds of the tanh element's velocity scale (m/s).
_TANH_VELOCITY_BOUNDS = (1e-3, 1.0)


@njit(cache=False)
def _lag_records(command, record_starts, decay, fall_decay, out):  # pragma: no cover - numba
    # spencer.driver_lag's update, restarted at each record's start in steady state
    for r in range(record_starts.size - 1):
        u = command[record_starts[r]]
        for k in range(record_starts[r], record_starts[r + 1]):
            u = command[k] + (u - command[k]) * (fall_decay if command[k] < u else decay)
            out[k] = u


@dataclass
class Segments:
    """Segments of records end to end (samples ``index`` of the records' concatenation)."""

    command_all: NDArray[np.float64]     # every record's command, concatenated
    record_starts: NDArray[np.int64]
    index: NDArray[np.int64]             # (N,) samples taken, into command_all
    starts: NDArray[np.int64]            # (n_seg + 1,) segment bounds in 0..N
    x_m: NDArray[np.float64]
    x_mm: NDArray[np.float64]
    v_mm: NDArray[np.float64]
    force: NDArray[np.float64]
    w: NDArray[np.float64]               # residual weight (0 in the burn-in)
    dt: float                            # step of the (decimated) samples
    dt_record: float
    u_max: float

    def effective_command(self, eta: float, eta_fall: float) -> NDArray[np.float64]:
        """Return u through the lag (per record, from steady state) at taken samples, clamped."""
        out = np.empty_like(self.command_all)
        decay = math.exp(-eta * self.dt_record) if eta > 0 else 0.0
        fall = math.exp(-eta_fall * self.dt_record) if eta_fall > 0 else decay
        _lag_records(self.command_all, self.record_starts, decay, fall, out)
        return np.clip(out[self.index], 0.0, self.u_max)


def segments(records: Sequence[Record], parts: Sequence[tuple[int, int, int]], burn_in_s: float,
             u_max: float, step: int = 1, usable: Sequence[NDArray[np.bool_]] | None = None
             ) -> Segments:
    """
    Build segments from (record, first, stop) sample ranges, every ``step``-th sample.

    ``usable`` (one boolean array per record, True = scored) leaves screened samples
    out of the residual (weight 0); they are still simulated, so the states carry on.
    """
    lengths = [r.time_s.size for r in records]
    record_starts = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    dt_record = float(np.median([r.dt_s for r in records]))
    index, starts, weights = [], [0], []
    for r, first, stop in parts:
        take = np.arange(first, stop, step)
        seg_time = records[r].time_s[take] - records[r].time_s[first]
        force = records[r].force_N[take]
        scored = seg_time >= burn_in_s - 1e-12
        if usable is not None:
            scored &= usable[r][take]
        spread = max(float(np.std(force[scored])), 1e-9) if scored.any() else 1.0
        weights.append(np.where(scored, 1.0 / (spread * math.sqrt(max(scored.sum(), 1))), 0.0))
        index.append(record_starts[r] + take)
        starts.append(starts[-1] + take.size)
    index_arr = np.concatenate(index)
    cat = lambda name: np.concatenate([getattr(r, name) for r in records])[index_arr]  # noqa
    x_m = cat('displacement_m')
    return Segments(command_all=np.concatenate([r.command for r in records]),
                    record_starts=record_starts, index=index_arr,
                    starts=np.asarray(starts, dtype=np.int64), x_m=np.ascontiguousarray(x_m),
                    x_mm=x_m / M_PER_MM, v_mm=cat('velocity_m_per_s') / M_PER_MM,
                    force=cat('force_N'), w=np.concatenate(weights), dt=dt_record * step,
                    dt_record=dt_record, u_max=u_max)


def _weighted_solve(columns: NDArray[np.float64], data: Segments, lower: NDArray[np.float64]
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bounded linear least squares of the weighted force on the (N, p) regressors."""
    xw = columns * data.w[:, None]
    fw = data.force * data.w
    theta = bounded_gram_solve(xw.T @ xw, xw.T @ fw, lower, np.full(lower.size, np.inf))
    return theta, xw @ theta - fw


# --------------------------------------------------------------------------------------------
# Families
# --------------------------------------------------------------------------------------------

_SHAPE_LOWER = [math.log(1e-2), -0.9, 1.0]
# beta / gamma < 1: at gamma = beta the unloading rate gamma - beta vanishes and the exact z
# update divides by it.
_SHAPE_UPPER = [math.log(1e4), 0.999, 5.0]


def _shape(p: NDArray[np.float64]) -> tuple[float, float, float]:
    gamma = float(np.exp(p[0]))
    return gamma, float(p[1]) * gamma, float(p[2])


class _BoucWenFamily:
    """The paper's Eq. (1) with Table 2's laws in the effective command u."""

    name = 'bouc_wen'
    lower = np.array(_SHAPE_LOWER + [math.log(0.05)] * 2 + [math.log(_LAG_BOUNDS[0])] * 2)
    upper = np.array(_SHAPE_UPPER + [math.log(20.0)] * 2 + [math.log(_LAG_BOUNDS[1])] * 2)
    # Candidate box of the multi-start (a subset of the bounds: plausible dampers).
    box_lower = np.array([math.log(0.1), -0.5, 1.0, math.log(0.5), math.log(0.5),
                          math.log(20.0), math.log(5.0)])
    box_upper = np.array([math.log(300.0), 0.9, 2.5, math.log(3.0), math.log(6.0),
                          math.log(2000.0), math.log(2000.0)])

    def __init__(self, u_max: float) -> None:
        self.u_max = u_max
        self.c0_nodes = np.array([0.0, u_max])
        self.alpha_nodes = np.array([0.0, 0.5 * u_max, u_max])

    def a_law(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        gamma, beta, _ = _shape(p)
        values = (gamma + beta) * np.array([1.0, math.exp(p[3]), math.exp(p[4])])
        return quadratic_through(self.alpha_nodes, values)

    def prior(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        # Pins the A-law direction the force is nearly blind to (n = 1) towards A constant.
        return _A_LAW_PRIOR_WEIGHT * p[3:5]

    def solve(self, p: NDArray[np.float64], data: Segments
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        gamma, beta, n = _shape(p)
        u = data.effective_command(math.exp(p[5]), math.exp(p[6]))
        size = u.size
        z = np.empty(size)
        bouc_wen_z(data.x_m, data.starts, np.polyval(self.a_law(p), u), np.full(size, beta),
                   np.full(size, gamma), np.full(size, n), 0.0, z)
        columns = np.column_stack([lagrange(self.c0_nodes, u) * data.v_mm[:, None],
                                   lagrange(self.alpha_nodes, u) * z[:, None],
                                   data.x_mm, np.ones(size)])
        lower = np.zeros(7)
        lower[-1] = -np.inf
        return _weighted_solve(columns, data, lower)

    def params(self, p: NDArray[np.float64], theta: NDArray[np.float64], command: str
               ) -> DamperParams:
        gamma, beta, n = _shape(p)
        k0, preload = float(theta[5]), float(theta[6])
        return DamperParams(
            c0_N_s_per_mm=tuple(float(c) for c in np.polyfit(self.c0_nodes, theta[0:2], 1)),
            A=tuple(float(c) for c in self.a_law(p)),
            alpha_N=tuple(float(c) for c in quadratic_through(self.alpha_nodes, theta[2:5])),
            beta=(beta,), gamma=(gamma,), n=(n,), k0_N_per_mm=(k0,), x0_mm=(0.0,),
            current_max_A=self.u_max, command=command, lag_rate_per_s=math.exp(p[5]),
            lag_fall_rate_per_s=math.exp(p[6]), force_offset_N=preload)


class _SpencerFamily:
    """Modified Bouc-Wen, every law divided by c1(0) (states unchanged, force scaled)."""

    name = 'spencer'
    # log c1(u_max)/c1(0), log c0(0)/c1(0), log c0(u_max)/c1(0), log alpha(0)/c1(0),
    # log alpha(u_max)/c1(0), log k0/c1(0), shape (3), log eta, log eta_f, log v_t.
    lower = np.array([-5.0, -12.0, -12.0, -8.0, -8.0, -12.0] + _SHAPE_LOWER
                     + [math.log(_LAG_BOUNDS[0])] * 2 + [math.log(_TANH_VELOCITY_BOUNDS[0])])
    upper = np.array([5.0, 5.0, 5.0, 12.0, 12.0, 8.0] + _SHAPE_UPPER
                     + [math.log(_LAG_BOUNDS[1])] * 2 + [math.log(_TANH_VELOCITY_BOUNDS[1])])
    box_lower = np.array([-0.5, -5.0, -5.0, -1.0, 0.0, -4.0, math.log(1.0), -0.5, 1.0,
                          math.log(20.0), math.log(5.0), math.log(0.005)])
    box_upper = np.array([0.5, 0.0, 0.0, 4.0, 6.0, 2.0, math.log(300.0), 0.9, 3.0,
                          math.log(2000.0), math.log(2000.0), math.log(0.2)])

    def __init__(self, u_max: float) -> None:
        self.u_max = u_max

    def prior(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.zeros(0)

    def laws(self, p: NDArray[np.float64]) -> dict[str, NDArray[np.float64]]:
        """Return the normalised laws, highest power first: linear through values at 0, u_max."""
        def line(at0: float, at_max: float) -> NDArray[np.float64]:
            return np.array([(at_max - at0) / self.u_max, at0])
        e = np.exp(p)
        return {'c1': line(1.0, e[0]), 'c0': line(e[1], e[2]), 'alpha': line(e[3], e[4]),
                'k0': np.array([e[5]])}

    def states(self, p: NDArray[np.float64], data: Segments):
        gamma, beta, n = _shape(p[6:9])
        u = data.effective_command(math.exp(p[9]), math.exp(p[10]))
        laws = self.laws(p)
        size = u.size
        c1 = np.polyval(laws['c1'], u)
        c0 = np.polyval(laws['c0'], u)
        alpha = np.polyval(laws['alpha'], u)
        k0 = np.full(size, laws['k0'][0])
        z = np.empty(size)
        w = np.empty(size)
        spencer_run(data.x_mm, data.dt, data.starts, c0, c1, k0, alpha,
                    np.full(size, gamma + beta), np.full(size, beta), np.full(size, gamma),
                    np.full(size, n), 0.0, 0.0, z, w)
        return c0, c1, k0, alpha, z, w, u

    def solve(self, p: NDArray[np.float64], data: Segments
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        c0, c1, k0, alpha, z, w, u = self.states(p, data)
        g = c1 * (alpha * z + c0 * data.v_mm + k0 * w) / (c0 + c1)
        shape = np.tanh(data.v_mm * M_PER_MM / math.exp(p[11]))
        columns = np.column_stack([g, data.x_mm, np.ones(g.size),
                                   lagrange(np.array([0.0, self.u_max]), u) * shape[:, None]])
        return _weighted_solve(columns, data, np.array([0.0, 0.0, -np.inf, 0.0, 0.0]))

    def params(self, p: NDArray[np.float64], theta: NDArray[np.float64], command: str
               ) -> DamperParams:
        gamma, beta, n = _shape(p[6:9])
        laws = self.laws(p)
        scale, k1, offset, tanh0, tanh1 = (float(t) for t in theta)
        tup = lambda a: tuple(float(c) for c in scale * a)  # noqa: E731
        # Bounded at 0 by the solve; a rounding below it must not make the law negative.
        tanh0, tanh1 = max(tanh0, 0.0), max(tanh1, 0.0)
        tanh_law = np.array([(tanh1 - tanh0) / self.u_max, tanh0])
        return DamperParams(
            c0_N_s_per_mm=tup(laws['c0']), A=(gamma + beta,), alpha_N=tup(laws['alpha']),
            beta=(beta,), gamma=(gamma,), n=(n,), k0_N_per_mm=tup(laws['k0']), x0_mm=(0.0,),
            current_max_A=self.u_max, command=command, lag_rate_per_s=math.exp(p[9]),
            lag_fall_rate_per_s=math.exp(p[10]), model='spencer',
            c1_N_s_per_mm=tup(laws['c1']), k1_N_per_mm=(k1,),
            tanh_force_N=tuple(float(c) for c in tanh_law),
            tanh_velocity_m_per_s=math.exp(p[11]), force_offset_N=offset)


def family(name: str, u_max: float) -> _BoucWenFamily | _SpencerFamily:
    """Return the family ``name`` (one of :data:`FAMILIES`) for drives in [0, u_max]."""
    return {'bouc_wen': _BoucWenFamily, 'spencer': _SpencerFamily}[name](u_max)
