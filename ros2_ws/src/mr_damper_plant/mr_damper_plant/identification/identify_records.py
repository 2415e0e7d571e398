# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Identification from any bench record: time-varying command, driver lag, two model families.

``identify_damper --data DIR --out damper.yaml --model bouc_wen|spencer|both
--holdout tail:0.3`` (also chosen automatically when a file's command varies
or is a ``voltage_V`` column) reads every CSV in DIR, each a record with the
columns ``time_s, displacement_m, velocity_m_per_s, force_N`` and one command
column, ``current_A`` or ``voltage_V`` (SI units, uniform sampling). The
command may vary in any way within a record (random switching, white noise
through a driver); a record need not start at rest (z = 0, x = 0).

Model
-----
The command v reaches the effective command u through a first-order lag,
``u' = eta (v - u)`` (:func:`~mr_damper_plant.spencer.driver_lag`), whose rate
constant eta (1/s) is fitted. The damper is either

* ``bouc_wen``, the paper's Eq. (1) with the laws of its Table 2 in u
  (c0 linear, A and alpha quadratic, the rest constant), or
* ``spencer``, the modified Bouc-Wen model (:mod:`~mr_damper_plant.spencer`)
  with alpha, c0 and c1 linear in u (Spencer et al. 1997) and A, beta,
  gamma, n, k0, k1, x0 constant.

Both use the gauge A(0) = gamma + beta (z saturates at 1 at u = 0; see
:mod:`~mr_damper_plant.identification.identify`).

Fit (bounded ``least_squares``, variable projection, several starts)
--------------------------------------------------------------------
The optimiser moves only the parameters that shape the internal states; the
force is linear in the rest, solved exactly per trial by bounded linear least
squares:

* ``bouc_wen``: nonlinear log gamma, beta / gamma, n, log A(u_max/2)/A(0),
  log A(u_max)/A(0), log eta; linear c0 at 0 and u_max, alpha at 0, u_max / 2,
  u_max, k0 and the preload (per-sample regressors, since u varies).
* ``spencer``: every law is divided by c1(0), which leaves the states z, w
  unchanged and scales the force; nonlinear are the normalised laws (log
  values at 0 and u_max of c1 / c1(0), c0 / c1(0), alpha / c1(0), log k0 / c1(0)),
  the shape (log gamma, beta / gamma, n) and log eta; linear c1(0), k1 and the
  preload.

Starts: a seeded Latin-hypercube of candidates scored on the record decimated
to about 1 kHz, least squares from the best few there, the winner refined on
all samples. The residual is ``(F_model - F) / (rms_r sqrt(N_r))`` per sample
of record r (rms about the mean), so every record counts the same.

Unknown initial state and held-out by time
------------------------------------------
Every simulated segment starts from z = 0 (w = 0): the first ``burn_in_s``
seconds of each segment are simulated but not scored, long enough for the
hysteresis to forget its start. ``--holdout tail:F`` fits on the first
(1 - F) of each record and scores on the last F, simulated from its own start
with the same burn-in, so the held-out score uses no fitted force sample. The
parameters written are those fitted on the first part (a model fitted on all
data would have no honest score). ``--holdout auto`` on a set of constant-current
conditions uses :func:`~mr_damper_plant.identification.identify.holdout_split` as today; on
records it is ``tail:0.3``.

NRMSE
-----
``nrmse_rms = rms(F_model - F) / rms(F - mean F)`` and
``nrmse_range = rms(F_model - F) / (max F - min F)``, pooled over the scored
samples. With noise a perfect model scores sigma / rms: the report also carries
each family's scores so ``--model both`` compares them on the same held-out data
and writes the better one.

Command readings below 0 (sensor noise around 0 V or 0 A) are clipped to 0 and
their number reported (``command_clipped_samples``); a record whose command is
mostly negative is refused.
"""
from __future__ import annotations

from dataclasses import dataclass, replace
import json
import math
from pathlib import Path
import time as _time
from typing import Any, Sequence

from numba import njit
import numpy as np
from numpy.typing import NDArray
from scipy.optimize import least_squares
from scipy.stats import qmc

from .bench import BenchDataError, read_columns
from .identify import _bounded_gram_solve, _lagrange, _quadratic_through, _to_jsonable
from ..damper import M_PER_MM
from ..kernels import z_step
from ..params import DamperParams, ParameterError
from ..spencer import driver_lag, simulate_record_force, spencer_run

__all__ = ['COMMAND_COLUMNS', 'RECORD_COLUMNS', 'Record', 'read_record_csv', 'load_records',
           'clip_command', 'is_condition_set', 'bouc_wen_z', 'fit_family', 'score',
           'parse_holdout', 'run_record_identification', 'FAMILIES', 'write_record_csv']

#: Columns every record needs (SI), and the command column, one of these.
RECORD_COLUMNS = ('time_s', 'displacement_m', 'velocity_m_per_s', 'force_N')
COMMAND_COLUMNS = ('current_A', 'voltage_V')
FAMILIES = ('bouc_wen', 'spencer')
#: Default burn-in (s) for the unknown initial state of each segment.
DEFAULT_BURN_IN_S = 0.5
#: Sample rate the multi-start stage decimates to (Hz).
_COARSE_RATE_HZ = 1000.0
#: Allowed jitter of the sampling step (relative).
_DT_TOLERANCE = 1e-2
_CSV_FORMAT = '%.10g'
#: Weight of the prior that pins the BW A law where the data are blind to it (n = 1).
_A_LAW_PRIOR_WEIGHT = 1e-3
#: Bounds of the lag rate constant (1/s): from a slow coil to practically none at kHz rates.
_LAG_BOUNDS = (1.0, 1e4)


# --------------------------------------------------------------------------------------------
# Records
# --------------------------------------------------------------------------------------------

@dataclass
class Record:
    """
    One bench record, every array shape (n_samples,), SI units.

    ``command`` is the recorded command (A or V, see ``command_kind``) with
    negative readings clipped to 0; ``clipped`` counts them.
    """

    time_s: NDArray[np.float64]
    displacement_m: NDArray[np.float64]
    velocity_m_per_s: NDArray[np.float64]
    command: NDArray[np.float64]
    force_N: NDArray[np.float64]
    command_kind: str = 'current_A'
    clipped: int = 0
    command_min: float = 0.0
    name: str = ''
    source: str = ''

    @property
    def dt_s(self) -> float:
        return float(np.median(np.diff(self.time_s)))

    @property
    def constant_command(self) -> bool:
        level = float(np.median(self.command))
        return bool(np.ptp(self.command) <= 1e-3 + 1e-2 * abs(level))


def write_record_csv(path: str | Path, record: Record) -> Path:
    """Write a record with the header time_s,displacement_m,velocity_m_per_s,<command>,force_N."""
    path = Path(path)
    columns = np.column_stack([record.time_s, record.displacement_m, record.velocity_m_per_s,
                               record.command, record.force_N])
    header = ','.join(RECORD_COLUMNS[:3] + (record.command_kind, 'force_N'))
    np.savetxt(path, columns, fmt=_CSV_FORMAT, delimiter=',', header=header, comments='')
    return path


def read_record_csv(path: str | Path) -> Record:
    """
    Read and validate one record CSV (any command history).

    Raises
    ------
    BenchDataError
        Missing file or column, both or neither command column, text that is
        not a number, NaN or infinite values, a magnitude beyond
        :data:`~mr_damper_plant.identification.bench.BENCH_LIMITS`, fewer than 10 rows, time not
        strictly increasing or not uniformly sampled, a stroke that does not
        move, a command that is mostly negative.

    """
    path = Path(path)
    if not path.is_file():
        raise BenchDataError(f'{path}: no such file')
    with path.open() as handle:
        header = [name.strip() for name in handle.readline().strip().split(',')]
    missing = [name for name in RECORD_COLUMNS if name not in header]
    commands = [name for name in COMMAND_COLUMNS if name in header]
    if not commands:
        missing.insert(3, 'current_A')
    if missing:
        raise BenchDataError(f'{path}: missing column(s) {", ".join(missing)}; the header must '
                             f'name {",".join(RECORD_COLUMNS[:3])},current_A,force_N (or '
                             f'voltage_V in place of current_A; found '
                             f'{",".join(header) or "an empty line"})')
    if len(commands) != 1:
        raise BenchDataError(f'{path}: needs exactly one command column, current_A or '
                             f'voltage_V; found both')
    kind = commands[0]
    names = RECORD_COLUMNS + (kind,)
    table = read_columns(path, header, names)
    time, stroke, rate, force, command = table.T
    steps = np.diff(time)
    dt = float(np.median(steps))
    if np.max(np.abs(steps - dt)) > _DT_TOLERANCE * dt:
        raise BenchDataError(f'{path}: time_s is not uniformly sampled (steps '
                             f'{steps.min():.6g} to {steps.max():.6g} s); resample the record '
                             f'to a constant rate')
    if not np.ptp(stroke) > 0:
        raise BenchDataError(f'{path}: displacement_m does not change; nothing to identify')
    negative = command < 0
    if np.mean(negative) > 0.5:
        raise BenchDataError(f'{path}: {kind} is negative in {np.mean(negative):.0%} of the '
                             f'samples (median {np.median(command):.4g}); an MR damper command '
                             f'is >= 0 (flip the sign or fix the channel)')
    return Record(time_s=time, displacement_m=stroke, velocity_m_per_s=rate,
                  command=np.where(negative, 0.0, command), force_N=force, command_kind=kind,
                  clipped=int(np.count_nonzero(negative)), command_min=float(command.min()),
                  name=path.stem, source=str(path))


def clip_command(record: Record) -> Record:
    """Return the record with negative command readings set to 0 and counted (idempotent)."""
    negative = record.command < 0
    if not negative.any():
        return record
    return Record(time_s=record.time_s, displacement_m=record.displacement_m,
                  velocity_m_per_s=record.velocity_m_per_s,
                  command=np.where(negative, 0.0, record.command), force_N=record.force_N,
                  command_kind=record.command_kind,
                  clipped=record.clipped + int(negative.sum()),
                  command_min=min(record.command_min, float(record.command.min())),
                  name=record.name, source=record.source)


def load_records(data_dir: str | Path) -> list[Record]:
    """Every ``*.csv`` of ``data_dir`` (sorted), validated; one command kind for all."""
    data_dir = Path(data_dir)
    if not data_dir.is_dir():
        raise BenchDataError(f'{data_dir}: directory not found; pass the folder of bench CSVs')
    paths = sorted(data_dir.glob('*.csv'))
    if not paths:
        raise BenchDataError(f'{data_dir}: empty, no *.csv bench files found')
    records = [read_record_csv(p) for p in paths]
    kinds = sorted({r.command_kind for r in records})
    if len(kinds) > 1:
        raise BenchDataError(f'{data_dir}: the files mix command columns ({", ".join(kinds)}); '
                             f'one damper YAML takes one kind of command')
    return records


def is_condition_set(records: Sequence[Record]) -> bool:
    """Constant-current records (the paper's protocol), which today's identification takes."""
    return all(r.command_kind == 'current_A' and r.constant_command for r in records)


def parse_holdout(text: str) -> tuple[str, float]:
    """``'auto'``, ``'none'``, ``'amplitude'``, ``'frequency'`` or ``'tail:F'`` (0 < F < 1)."""
    if text in ('auto', 'none', 'amplitude', 'frequency'):
        return text, 0.0
    if text.startswith('tail:'):
        try:
            fraction = float(text[5:])
        except ValueError:
            fraction = float('nan')
        if 0.0 < fraction < 1.0:
            return 'tail', fraction
    raise ValueError(f'--holdout must be auto, none, amplitude, frequency or tail:F with '
                     f'0 < F < 1 (e.g. tail:0.3); got {text!r}')


# --------------------------------------------------------------------------------------------
# Stacked segments
# --------------------------------------------------------------------------------------------

@njit(cache=False)
def bouc_wen_z(disp_m, starts, amplitude, beta, gamma, n, z0, z_out):  # pragma: no cover
    """Compute z of Eq. (1) along segments, per-sample coefficients (N,), each segment from z0."""
    for seg in range(starts.size - 1):
        z = z0
        z_out[starts[seg]] = z
        for k in range(starts[seg] + 1, starts[seg + 1]):
            z = z_step(z, disp_m[k] - disp_m[k - 1], gamma[k], beta[k], amplitude[k], n[k])
            z_out[k] = z


@njit(cache=False)
def _lag_records(command, record_starts, decay, out):  # pragma: no cover - numba
    for r in range(record_starts.size - 1):
        u = command[record_starts[r]]
        for k in range(record_starts[r], record_starts[r + 1]):
            u = command[k] + (u - command[k]) * decay
            out[k] = u


@dataclass
class _Segments:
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

    def effective_command(self, eta: float) -> NDArray[np.float64]:
        """Return u through the lag (per record, from steady state) at taken samples, clamped."""
        out = np.empty_like(self.command_all)
        decay = math.exp(-eta * self.dt_record) if eta > 0 else 0.0
        _lag_records(self.command_all, self.record_starts, decay, out)
        return np.clip(out[self.index], 0.0, self.u_max)


def _segments(records: Sequence[Record], parts: Sequence[tuple[int, int, int]], burn_in_s: float,
              u_max: float, step: int = 1) -> _Segments:
    """Build segments from (record, first, stop) sample ranges, every ``step``-th sample."""
    lengths = [r.time_s.size for r in records]
    record_starts = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    dt_record = float(np.median([r.dt_s for r in records]))
    index, starts, weights = [], [0], []
    for r, first, stop in parts:
        take = np.arange(first, stop, step)
        seg_time = records[r].time_s[take] - records[r].time_s[first]
        force = records[r].force_N[take]
        scored = seg_time >= burn_in_s - 1e-12
        spread = max(float(np.std(force[scored])), 1e-9) if scored.any() else 1.0
        weights.append(np.where(scored, 1.0 / (spread * math.sqrt(max(scored.sum(), 1))), 0.0))
        index.append(record_starts[r] + take)
        starts.append(starts[-1] + take.size)
    index_arr = np.concatenate(index)
    cat = lambda name: np.concatenate([getattr(r, name) for r in records])[index_arr]  # noqa
    x_m = cat('displacement_m')
    return _Segments(command_all=np.concatenate([r.command for r in records]),
                     record_starts=record_starts, index=index_arr,
                     starts=np.asarray(starts, dtype=np.int64), x_m=np.ascontiguousarray(x_m),
                     x_mm=x_m / M_PER_MM, v_mm=cat('velocity_m_per_s') / M_PER_MM,
                     force=cat('force_N'), w=np.concatenate(weights), dt=dt_record * step,
                     dt_record=dt_record, u_max=u_max)


def _weighted_solve(columns: NDArray[np.float64], data: _Segments, lower: NDArray[np.float64]
                    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bounded linear least squares of the weighted force on the (N, p) regressors."""
    xw = columns * data.w[:, None]
    fw = data.force * data.w
    theta = _bounded_gram_solve(xw.T @ xw, xw.T @ fw, lower, np.full(lower.size, np.inf))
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
    lower = np.array(_SHAPE_LOWER + [math.log(0.05)] * 2 + [math.log(_LAG_BOUNDS[0])])
    upper = np.array(_SHAPE_UPPER + [math.log(20.0)] * 2 + [math.log(_LAG_BOUNDS[1])])
    # Candidate box of the multi-start (a subset of the bounds: plausible dampers).
    box_lower = np.array([math.log(0.1), -0.5, 1.0, math.log(0.5), math.log(0.5),
                          math.log(20.0)])
    box_upper = np.array([math.log(300.0), 0.9, 2.5, math.log(3.0), math.log(6.0),
                          math.log(2000.0)])

    def __init__(self, u_max: float) -> None:
        self.u_max = u_max
        self.c0_nodes = np.array([0.0, u_max])
        self.alpha_nodes = np.array([0.0, 0.5 * u_max, u_max])

    def a_law(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        gamma, beta, _ = _shape(p)
        values = (gamma + beta) * np.array([1.0, math.exp(p[3]), math.exp(p[4])])
        return _quadratic_through(self.alpha_nodes, values)

    def prior(self, p: NDArray[np.float64]) -> NDArray[np.float64]:
        # Pins the A-law direction the force is nearly blind to (n = 1) towards A constant.
        return _A_LAW_PRIOR_WEIGHT * p[3:5]

    def solve(self, p: NDArray[np.float64], data: _Segments
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        gamma, beta, n = _shape(p)
        u = data.effective_command(math.exp(p[5]))
        size = u.size
        z = np.empty(size)
        bouc_wen_z(data.x_m, data.starts, np.polyval(self.a_law(p), u), np.full(size, beta),
                   np.full(size, gamma), np.full(size, n), 0.0, z)
        columns = np.column_stack([_lagrange(self.c0_nodes, u) * data.v_mm[:, None],
                                   _lagrange(self.alpha_nodes, u) * z[:, None],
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
            alpha_N=tuple(float(c) for c in _quadratic_through(self.alpha_nodes, theta[2:5])),
            beta=(beta,), gamma=(gamma,), n=(n,), k0_N_per_mm=(k0,),
            x0_mm=(-preload / k0 if k0 > 1e-9 else 0.0,), current_max_A=self.u_max,
            command=command, lag_rate_per_s=math.exp(p[5]))


class _SpencerFamily:
    """Modified Bouc-Wen, every law divided by c1(0) (states unchanged, force scaled)."""

    name = 'spencer'
    # log c1(u_max)/c1(0), log c0(0)/c1(0), log c0(u_max)/c1(0), log alpha(0)/c1(0),
    # log alpha(u_max)/c1(0), log k0/c1(0), shape (3), log eta.
    lower = np.array([-5.0, -12.0, -12.0, -8.0, -8.0, -12.0] + _SHAPE_LOWER
                     + [math.log(_LAG_BOUNDS[0])])
    upper = np.array([5.0, 5.0, 5.0, 12.0, 12.0, 8.0] + _SHAPE_UPPER
                     + [math.log(_LAG_BOUNDS[1])])
    box_lower = np.array([-0.5, -5.0, -5.0, -1.0, 0.0, -4.0, math.log(1.0), -0.5, 1.0,
                          math.log(20.0)])
    box_upper = np.array([0.5, 0.0, 0.0, 4.0, 6.0, 2.0, math.log(300.0), 0.9, 3.0,
                          math.log(2000.0)])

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

    def states(self, p: NDArray[np.float64], data: _Segments):
        gamma, beta, n = _shape(p[6:9])
        u = data.effective_command(math.exp(p[9]))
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
        return c0, c1, k0, alpha, z, w

    def solve(self, p: NDArray[np.float64], data: _Segments
              ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        c0, c1, k0, alpha, z, w = self.states(p, data)
        g = c1 * (alpha * z + c0 * data.v_mm + k0 * w) / (c0 + c1)
        columns = np.column_stack([g, data.x_mm, np.ones(g.size)])
        return _weighted_solve(columns, data, np.array([0.0, 0.0, -np.inf]))

    def params(self, p: NDArray[np.float64], theta: NDArray[np.float64], command: str
               ) -> DamperParams:
        gamma, beta, n = _shape(p[6:9])
        laws = self.laws(p)
        scale, k1, preload = (float(t) for t in theta)
        tup = lambda a: tuple(float(c) for c in scale * a)  # noqa: E731
        return DamperParams(
            c0_N_s_per_mm=tup(laws['c0']), A=(gamma + beta,), alpha_N=tup(laws['alpha']),
            beta=(beta,), gamma=(gamma,), n=(n,), k0_N_per_mm=tup(laws['k0']),
            x0_mm=(-preload / k1 if k1 > 1e-9 else 0.0,), current_max_A=self.u_max,
            command=command, lag_rate_per_s=math.exp(p[9]), model='spencer',
            c1_N_s_per_mm=tup(laws['c1']), k1_N_per_mm=(k1,))


def _family(name: str, u_max: float):
    return {'bouc_wen': _BoucWenFamily, 'spencer': _SpencerFamily}[name](u_max)


def _least_squares(fun, x0, lower, upper, max_nfev: int, tol: float):
    x0 = np.clip(x0, lower + 1e-9, upper - 1e-9)
    return least_squares(fun, x0, bounds=(lower, upper), method='trf', x_scale='jac',
                         max_nfev=max_nfev, xtol=tol, ftol=tol, gtol=tol)


def fit_family(name: str, records: Sequence[Record], parts: Sequence[tuple[int, int, int]],
               burn_in_s: float, u_max: float, quick: bool = False, seed: int = 0
               ) -> tuple[DamperParams, dict[str, Any]]:
    """
    Fit one family on the given (record, first, stop) parts.

    Returns
    -------
    params : DamperParams
    info : dict
        cost (sum over records of NRMSE_rms^2 on the fitted part), starts, evaluations.

    """
    started = _time.perf_counter()
    family = _family(name, u_max)
    dt = float(np.median([r.dt_s for r in records]))
    step = max(1, int(round(1.0 / (_COARSE_RATE_HZ * dt))))
    full = _segments(records, parts, burn_in_s, u_max)
    coarse = _segments(records, parts, burn_in_s, u_max, step) if step > 1 else full

    def residual(p, data):
        return np.concatenate([family.solve(p, data)[1], family.prior(p)])

    n_candidates, n_refine = (16, 2) if quick else (48, 4)
    sampler = qmc.LatinHypercube(d=family.lower.size, seed=seed)
    candidates = qmc.scale(sampler.random(n_candidates), family.box_lower, family.box_upper)
    costs = []
    for c in candidates:
        r = residual(c, coarse)
        costs.append(float(np.dot(r, r)) if np.all(np.isfinite(r)) else np.inf)
    best_idx = np.argsort(costs)[:n_refine]
    fits = [_least_squares(lambda p: residual(p, coarse), candidates[i], family.lower,
                           family.upper, 30 if quick else 80, 1e-8) for i in best_idx]
    best = min(fits, key=lambda f: f.cost)
    final = _least_squares(lambda p: residual(p, full), best.x, family.lower, family.upper,
                           15 if quick else 40, 1e-10)
    theta, res = family.solve(final.x, full)
    command = records[0].command_kind
    try:
        params = family.params(final.x, theta, command)
        if all(r.constant_command for r in records):
            # A constant command leaves the lag unseen (each record starts in steady state).
            params = replace(params, lag_rate_per_s=0.0)
    except ParameterError as exc:
        raise BenchDataError(f'the identified {name} laws are not physical ({exc}); the data do '
                             f'not determine a valid damper') from None
    return params, {'cost': float(np.dot(res, res)), 'starts': int(n_refine),
                    'candidates': int(n_candidates), 'coarse_step': step,
                    'nfev': int(sum(f.nfev for f in fits) + final.nfev + n_candidates),
                    'wall_time_s': _time.perf_counter() - started}


def score(params: DamperParams, records: Sequence[Record], parts: Sequence[tuple[int, int, int]],
          burn_in_s: float) -> dict[str, Any]:
    """
    NRMSE of ``params`` on the parts, each simulated from z = 0 (w = 0), burn-in unscored.

    The lag runs over each record's whole command (an input, known throughout),
    so the effective command at the start of a part is exact.

    Returns
    -------
    dict
        ``nrmse_rms``, ``nrmse_range`` pooled, ``per_record`` list, ``samples`` scored,
        and ``model_N`` / ``measured_N`` / ``mask`` lists per part (for plots; not JSON).

    """
    errors, measured, rows, traces = [], [], [], []
    for r, first, stop in parts:
        rec = records[r]
        u = driver_lag(rec.command, rec.dt_s, params.lag_rate_per_s)[first:stop]
        sl = slice(first, stop)
        model = simulate_record_force(params, rec.time_s[sl], rec.displacement_m[sl],
                                      rec.velocity_m_per_s[sl], u, apply_lag=False)
        mask = rec.time_s[sl] - rec.time_s[first] >= burn_in_s - 1e-12
        err = (model - rec.force_N[sl])[mask]
        meas = rec.force_N[sl][mask]
        errors.append(err)
        measured.append(meas)
        rows.append({'name': rec.name, 'samples': int(mask.sum()),
                     'nrmse_rms': _ratio(err, np.std(meas)),
                     'nrmse_range': _ratio(err, np.ptp(meas) if meas.size else 0.0)})
        traces.append((r, first, stop, model, mask))
    err_all = np.concatenate(errors)
    meas_all = np.concatenate(measured)
    return {'nrmse_rms': _ratio(err_all, np.std(meas_all)),
            'nrmse_range': _ratio(err_all, np.ptp(meas_all) if meas_all.size else 0.0),
            'samples': int(err_all.size), 'per_record': rows, '_traces': traces}


def _ratio(err: NDArray[np.float64], scale: float) -> float:
    if err.size == 0:
        return float('nan')
    return float(np.sqrt(np.mean(err ** 2)) / max(float(scale), 1e-12))


# --------------------------------------------------------------------------------------------
# Driver: files -> YAML, report, plots
# --------------------------------------------------------------------------------------------

def _holdout_parts(records: Sequence[Record], mode: str, fraction: float
                   ) -> tuple[list[tuple[int, int, int]], list[tuple[int, int, int]], str]:
    if mode == 'tail':
        fit, held = [], []
        for i, r in enumerate(records):
            cut = int(round((1.0 - fraction) * r.time_s.size))
            fit.append((i, 0, cut))
            held.append((i, cut, r.time_s.size))
        return fit, held, f'tail:{fraction:g} (fit on the first {1 - fraction:.0%} of each ' \
                          f'record, score on the last {fraction:.0%})'
    # Condition sets: today's split by amplitude/frequency, whole records.
    from .bench import BenchRecord, _sine_fit
    from .identify import holdout_split
    proxies = []
    for r in records:
        frequency, amplitude = _sine_fit(r.time_s, r.displacement_m, r.velocity_m_per_s)
        proxies.append(BenchRecord(r.time_s, r.displacement_m, r.velocity_m_per_s, r.command,
                                   r.force_N, r.name, amplitude, frequency))
    fit_idx, held_idx, text = holdout_split(proxies, mode)
    whole = [(i, 0, r.time_s.size) for i, r in enumerate(records)]
    if not held_idx:
        return whole, [], text
    return [whole[i] for i in fit_idx], [whole[i] for i in held_idx], text


def _plot(path: Path, records: Sequence[Record], traces, title: str, window_s: float = 2.0
          ) -> str:
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    r, first, stop, model, mask = traces[0]
    rec = records[r]
    sl = slice(first, stop)
    t = rec.time_s[sl][mask]
    f_meas, f_model = rec.force_N[sl][mask], model[mask]
    x_mm, v = rec.displacement_m[sl][mask] / M_PER_MM, rec.velocity_m_per_s[sl][mask]
    win = t <= t[0] + window_s
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    axes[0].plot(t[win], f_meas[win], 'k', lw=0.8, label='measured')
    axes[0].plot(t[win], f_model[win], 'r', lw=0.8, label='model')
    axes[0].set(xlabel='time (s)', ylabel='force (N)', title='force-time (held-out)')
    axes[0].legend()
    for ax, sig, label in ((axes[1], x_mm, 'displacement (mm)'),
                           (axes[2], v, 'velocity (m/s)')):
        ax.plot(sig[win], f_meas[win], 'k.', ms=1, label='measured')
        ax.plot(sig[win], f_model[win], 'r.', ms=1, label='model')
        ax.set(xlabel=label, ylabel='force (N)')
    axes[1].set_title('force-displacement')
    axes[2].set_title('force-velocity')
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def run_record_identification(data_dir: str | Path, out_yaml: str | Path,
                              plot_dir: str | Path | None = None, holdout: str = 'tail:0.3',
                              model: str = 'both', quick: bool = False,
                              burn_in_s: float = DEFAULT_BURN_IN_S, seed: int = 0,
                              echo: bool = True, records: Sequence[Record] | None = None
                              ) -> dict[str, Any]:
    """
    Identify from records; write the YAML (the better family), the report, the plots.

    Parameters
    ----------
    data_dir : str or Path
        Directory of record CSVs (ignored when ``records`` is given).
    out_yaml : str or Path
        YAML to write; the report goes to ``<stem>_report.json`` beside it.
    plot_dir : str or Path or None
        Directory for the held-out plots (one PNG per family); None: no plots.
    holdout : str
        ``tail:F``, ``auto`` (condition sets: as :func:`identify.holdout_split`;
        records: ``tail:0.3``), ``amplitude``, ``frequency`` or ``none`` (fit and
        score on everything).
    model : {'bouc_wen', 'spencer', 'both'}
        Family to fit; ``both`` fits each and writes the one with the lower
        held-out NRMSE.
    quick : bool
        Fewer optimiser iterations and starts (a fast, coarser fit).
    burn_in_s : float
        Seconds at the start of each segment simulated but not scored (unknown z).
    seed : int
        Seed of the multi-start candidates.
    echo : bool
        Print a summary of each family and the files written.
    records : sequence of Record or None
        Records to use instead of reading ``data_dir``.

    Returns
    -------
    dict
        The report written to JSON.

    """
    started = _time.perf_counter()
    mode, fraction = parse_holdout(holdout)
    if model not in FAMILIES + ('both',):
        raise ValueError(f'--model must be bouc_wen, spencer or both; got {model!r}')
    if not (math.isfinite(burn_in_s) and burn_in_s >= 0):
        raise ValueError(f'--burn-in must be >= 0 s, got {burn_in_s}')
    records = [clip_command(r) for r in (load_records(data_dir) if records is None
                                         else records)]
    conditions = is_condition_set(records)
    if mode == 'auto' and not conditions:
        mode, fraction = 'tail', 0.3
    if mode in ('auto', 'amplitude', 'frequency') and conditions:
        burn_in_s = 0.0  # the bench protocol: each condition starts at rest, z = 0
    if mode == 'none':
        fit_parts = [(i, 0, r.time_s.size) for i, r in enumerate(records)]
        held_parts, split = fit_parts, 'none (scored on the fitted data)'
    else:
        fit_parts, held_parts, split = _holdout_parts(records, mode, fraction)
        if not held_parts:
            held_parts = fit_parts
            split += '; scored on the fitted data'
    for r, first, stop in held_parts + fit_parts:
        if (records[r].time_s[stop - 1] - records[r].time_s[first]) <= burn_in_s:
            raise BenchDataError(f'{records[r].source or records[r].name}: a part of '
                                 f'{records[r].time_s[stop - 1] - records[r].time_s[first]:.3g} '
                                 f's is not longer than the burn-in ({burn_in_s:g} s); use a '
                                 f'longer record, a larger tail or a shorter --burn-in')
    u_max = float(max(r.command.max() for r in records))
    if not u_max > 0:
        raise BenchDataError('the command is 0 throughout; the laws in the command need it '
                             'to vary')
    names = FAMILIES if model == 'both' else (model,)
    families: dict[str, Any] = {}
    fitted: dict[str, tuple[DamperParams, dict[str, Any]]] = {}
    for name in names:
        params, info = fit_family(name, records, fit_parts, burn_in_s, u_max, quick, seed)
        held = score(params, records, held_parts, burn_in_s)
        fit_score = score(params, records, fit_parts, burn_in_s)
        fitted[name] = (params, held)
        families[name] = {
            'model': name, 'lag_rate_per_s': params.lag_rate_per_s,
            'holdout': {k: v for k, v in held.items() if not k.startswith('_')},
            'fit': {'nrmse_rms': fit_score['nrmse_rms'],
                    'nrmse_range': fit_score['nrmse_range']},
            'parameters': params.to_mapping(), 'optimiser': info}
    best = min(names, key=lambda n: fitted[n][1]['nrmse_rms'])
    params, held = fitted[best]
    out_yaml = Path(out_yaml)
    out_yaml.parent.mkdir(parents=True, exist_ok=True)
    clipped = int(sum(r.clipped for r in records))
    header = (f'{best} damper identified by identify_damper from {len(records)} record(s) in '
              f'{data_dir}\ncommand: {records[0].command_kind} (max {u_max:.4g}); driver lag '
              f'rate {params.lag_rate_per_s:.4g} 1/s; {clipped} negative command sample(s) '
              f'clipped to 0\nheld-out ({split}): NRMSE {100 * held["nrmse_rms"]:.2f} % of RMS '
              f'force, {100 * held["nrmse_range"]:.2f} % of range')
    for name in names:
        header += (f'\n  {name}: held-out NRMSE {100 * fitted[name][1]["nrmse_rms"]:.2f} % '
                   f'(rms), {100 * fitted[name][1]["nrmse_range"]:.2f} % (range)')
    params.to_yaml(out_yaml, header=header)
    plots = []
    if plot_dir is not None:
        plot_dir = Path(plot_dir)
        plot_dir.mkdir(parents=True, exist_ok=True)
        for name in names:
            plots.append(_plot(plot_dir / f'heldout_{name}.png', records,
                               fitted[name][1]['_traces'],
                               f'{name}: held-out, measured vs model (NRMSE '
                               f'{100 * fitted[name][1]["nrmse_rms"]:.2f} % of RMS force)'))
    report = {
        'data_dir': str(data_dir), 'damper_yaml': str(out_yaml), 'model': best,
        'command': records[0].command_kind, 'command_max': u_max,
        'lag_rate_per_s': params.lag_rate_per_s,
        'command_clipped_samples': clipped,
        'command_clipped_per_record': {r.name: {'samples': r.clipped, 'min': r.command_min}
                                       for r in records},
        'records': [{'name': r.name, 'samples': int(r.time_s.size), 'rate_hz': 1.0 / r.dt_s,
                     'duration_s': float(r.time_s[-1] - r.time_s[0])} for r in records],
        'burn_in_s': burn_in_s, 'split': split,
        'nrmse_definition': 'nrmse_rms = rms(F_model - F) / rms(F - mean(F)); nrmse_range = '
                            'rms(F_model - F) / (max F - min F); pooled over the scored samples; '
                            'each part simulated from z = 0 (w = 0), the first burn_in_s '
                            'seconds unscored',
        'holdout': families[best]['holdout'], 'parameters': params.to_mapping(),
        'families': families, 'plots': plots, 'quick': quick, 'seed': seed,
        'total_wall_time_s': _time.perf_counter() - started,
    }
    report_path = out_yaml.with_name(out_yaml.stem + '_report.json')
    report_path.write_text(json.dumps(_to_jsonable(report), indent=2) + '\n')
    report['report_json'] = str(report_path)
    if echo:
        for name in names:
            h = fitted[name][1]
            print(f'{name:>9}: held-out NRMSE {100 * h["nrmse_rms"]:.2f} % (rms), '
                  f'{100 * h["nrmse_range"]:.2f} % (range); lag rate '
                  f'{fitted[name][0].lag_rate_per_s:.4g} 1/s; '
                  f'{families[name]["optimiser"]["wall_time_s"]:.1f} s')
        print(f'{clipped} negative command sample(s) clipped to 0; wrote {best} to {out_yaml} '
              f'and {report_path} in {report["total_wall_time_s"]:.1f} s')
    return report
