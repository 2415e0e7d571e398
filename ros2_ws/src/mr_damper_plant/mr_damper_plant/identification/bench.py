# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Virtual damper test bench: the paper's 30 working conditions (section 2.1).

The paper mounted its damper on an Instron E10000 and drove it with a
sinusoidal displacement ``x = a sin(2 pi f t)`` at five coil currents
(0, 0.25, 0.5, 0.75, 1 A), two amplitudes (5, 10 mm) and three frequencies
(0.5, 1, 2 Hz): 30 working conditions. This module does the same on a
simulated damper (:class:`~mr_damper_plant.damper.BoucWenDamper`, the plant's
own model and z update), so the identification in
:mod:`~mr_damper_plant.identification.identify` can be checked against a known truth.

Protocol of one condition
-------------------------
* displacement ``x(t) = a sin(2 pi f t)`` and its exact derivative, sampled
  at ``sample_rate_hz`` (default 1 kHz) for ``cycles`` full periods
  (default 3), both end points included (``round(cycles fs / f) + 1`` samples);
* the hysteretic variable starts at z = 0 at t = 0, as for a damper at rest;
* the force is what a test machine's load cell reads: the gas-spring preload
  ``-k0 x0`` is included (``include_preload=True``);
* optional Gaussian force noise of standard deviation ``noise_N`` (N), drawn
  from a generator seeded by :func:`condition_seed` (the bench seed and the
  condition's current, amplitude and frequency), so the same seed gives the
  same files byte for byte and a condition's noise does not depend on which
  other conditions were run. With ``noise_N = 0`` the seed has no effect.

Files written by :func:`write_bench` (``damper_bench --out DIR``)
----------------------------------------------------------------
* one CSV per condition, e.g. ``I0.50A_a05mm_f1.0Hz.csv``, header exactly
  ``time_s,displacement_m,velocity_m_per_s,current_A,force_N`` (SI units);
* ``fig4_force_loops.png``: force-displacement and force-velocity loops of the
  last cycle at 5 mm, 1 Hz for every current (the paper's Figure 4);
* ``bench_manifest.json``: the protocol, the damper parameters and the files.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, field
import json
import math
from pathlib import Path
import sys
from typing import Iterable, Sequence
import warnings

from mr_common.outputs import check_output_dir
import numpy as np
from numpy.typing import NDArray

from .bench_plots import last_cycle, plot_force_loops
from ..damper import BoucWenDamper, M_PER_MM
from ..params import DamperParams, load_damper, ParameterError
from ..spencer import damper_for

__all__ = [
    'BENCH_COLUMNS', 'BENCH_LIMITS', 'check_bench_ranges', 'read_columns', 'PAPER_CURRENTS_A',
    'PAPER_AMPLITUDES_MM', 'PAPER_FREQUENCIES_HZ',
    'DEFAULT_SAMPLE_RATE_HZ', 'DEFAULT_CYCLES', 'FIG4_PNG', 'MANIFEST_JSON',
    'BenchDataError', 'BenchCondition', 'BenchRecord', 'bench_conditions', 'condition_name',
    'condition_seed', 'sine_stroke', 'run_condition', 'run_bench', 'write_bench_csv',
    'read_bench_csv', 'last_cycle', 'plot_force_loops', 'write_bench', 'main',
]

#: Exact CSV header, SI units, in this order.
BENCH_COLUMNS = ('time_s', 'displacement_m', 'velocity_m_per_s', 'current_A', 'force_N')

#: Magnitude beyond which a bench column is not a measurement of an MR damper but a
#: corrupt or mis-scaled file (a force of 1e308 N, a stroke in millimetres under a metre header):
#: an order of magnitude or more above any automotive damper bench, so that no real record
#: is refused, yet far below where the identification's sums overflow.
BENCH_LIMITS = {'time_s': 1e6, 'displacement_m': 1.0, 'velocity_m_per_s': 20.0,
                'current_A': 50.0, 'voltage_V': 1000.0, 'force_N': 1e6}

#: The paper's working conditions (section 2.1).
PAPER_CURRENTS_A = (0.0, 0.25, 0.5, 0.75, 1.0)
PAPER_AMPLITUDES_MM = (5.0, 10.0)
PAPER_FREQUENCIES_HZ = (0.5, 1.0, 2.0)
DEFAULT_SAMPLE_RATE_HZ = 1000.0
#: Cycles per condition: the first carries the start from z = 0, the last is plotted.
DEFAULT_CYCLES = 3
#: The condition of the paper's Figure 4.
FIG4_AMPLITUDE_MM = 5.0
FIG4_FREQUENCY_HZ = 1.0
FIG4_PNG = 'fig4_force_loops.png'
MANIFEST_JSON = 'bench_manifest.json'
#: Significant digits written to the CSV files (well below the force noise of a load cell).
_CSV_FORMAT = '%.10g'


class BenchDataError(ValueError):
    """Bench data (a CSV file or a directory of them) is unusable; the message says why."""


def _label(value: float, decimals: int) -> str:
    """Fixed-decimal label when that is exact, else the shortest exact form."""
    fixed = f'{value:.{decimals}f}'
    return fixed if math.isclose(float(fixed), value, abs_tol=1e-12) else f'{value:g}'


def condition_name(current_A: float, amplitude_m: float, frequency_hz: float) -> str:
    """File stem of a condition, e.g. ``I0.50A_a05mm_f1.0Hz``."""
    amplitude_mm = amplitude_m / M_PER_MM
    amp = f'{amplitude_mm:02.0f}' if math.isclose(amplitude_mm, round(amplitude_mm),
                                                  abs_tol=1e-9) else f'{amplitude_mm:g}'
    return f'I{_label(current_A, 2)}A_a{amp}mm_f{_label(frequency_hz, 1)}Hz'


@dataclass(frozen=True)
class BenchCondition:
    """
    One working condition: a DC coil current and a sinusoidal stroke.

    Attributes
    ----------
    current_A : float
        Coil current (A).
    amplitude_m : float
        Displacement amplitude a (m).
    frequency_hz : float
        Excitation frequency f (Hz).

    """

    current_A: float
    amplitude_m: float
    frequency_hz: float

    @property
    def name(self) -> str:
        """File stem, e.g. ``I0.50A_a05mm_f1.0Hz``."""
        return condition_name(self.current_A, self.amplitude_m, self.frequency_hz)


@dataclass
class BenchRecord:
    """
    Sampled record of one condition, the columns of a bench CSV.

    Every array has shape (n_samples,), SI units. ``name`` is the file stem;
    ``amplitude_m`` and ``frequency_hz`` are the commanded values when the
    record comes from :func:`run_condition`, and estimates from the signals
    when it was read back (:func:`read_bench_csv`).
    """

    time_s: NDArray[np.float64]
    displacement_m: NDArray[np.float64]
    velocity_m_per_s: NDArray[np.float64]
    current_A: NDArray[np.float64]
    force_N: NDArray[np.float64]
    name: str = ''
    amplitude_m: float = float('nan')
    frequency_hz: float = float('nan')
    source: str = field(default='', compare=False)

    @property
    def current_level_A(self) -> float:
        """Return the condition's (constant) coil current, the median of the column (A)."""
        return float(np.median(self.current_A))

    def columns(self) -> NDArray[np.float64]:
        """Stack of the CSV columns, shape (n_samples, 5), in :data:`BENCH_COLUMNS` order."""
        return np.column_stack([getattr(self, name) for name in BENCH_COLUMNS])


def bench_conditions(currents_A: Iterable[float] = PAPER_CURRENTS_A,
                     amplitudes_mm: Iterable[float] = PAPER_AMPLITUDES_MM,
                     frequencies_hz: Iterable[float] = PAPER_FREQUENCIES_HZ
                     ) -> list[BenchCondition]:
    """
    All combinations of currents (A), amplitudes (mm) and frequencies (Hz).

    The default is the paper's 5 x 2 x 3 = 30 working conditions, ordered by
    amplitude, then frequency, then current.
    """
    return [BenchCondition(float(i), float(a) * M_PER_MM, float(f))
            for a in amplitudes_mm for f in frequencies_hz for i in currents_A]


def condition_seed(seed: int, condition: BenchCondition) -> np.random.SeedSequence:
    """
    Deterministic sub-seed of one condition, from the bench seed and its set point.

    Keyed on the condition's values (mA, micrometres, mHz) rather than its
    position in the list, so a subset of conditions gets the same noise.
    """
    key = (round(condition.current_A * 1e3), round(condition.amplitude_m * 1e6),
           round(condition.frequency_hz * 1e3))
    return np.random.SeedSequence([int(seed), *(int(k) for k in key)])


def sine_stroke(amplitude_m: float, frequency_hz: float,
                sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ, cycles: float = DEFAULT_CYCLES
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """
    Sample the sinusoidal stroke ``a sin(2 pi f t)`` and its exact rate.

    Returns
    -------
    time_s, displacement_m, velocity_m_per_s : ndarray, shape (round(cycles fs / f) + 1,)

    """
    if not (amplitude_m > 0 and frequency_hz > 0 and sample_rate_hz > 0 and cycles > 0):
        raise ValueError('amplitude, frequency, sample rate and cycles must all be > 0; got '
                         f'{amplitude_m}, {frequency_hz}, {sample_rate_hz}, {cycles}')
    n_samples = int(round(cycles * sample_rate_hz / frequency_hz)) + 1
    time = np.arange(n_samples) / sample_rate_hz
    omega = 2.0 * np.pi * frequency_hz
    return time, amplitude_m * np.sin(omega * time), amplitude_m * omega * np.cos(omega * time)


def _noise(noise_N: float, seed: int, condition: BenchCondition, n_samples: int
           ) -> NDArray[np.float64]:
    if noise_N < 0 or not math.isfinite(noise_N):
        raise ValueError(f'noise_N must be a finite standard deviation >= 0 N, got {noise_N}')
    if noise_N == 0:
        return np.zeros(n_samples)
    rng = np.random.default_rng(condition_seed(seed, condition))
    return rng.normal(0.0, noise_N, n_samples)


def run_condition(damper: BoucWenDamper, current_A: float, amplitude_m: float,
                  frequency_hz: float, sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ,
                  cycles: float = DEFAULT_CYCLES, noise_N: float = 0.0, seed: int = 0
                  ) -> BenchRecord:
    """
    Run one working condition on ``damper`` and return its record.

    Parameters
    ----------
    damper : BoucWenDamper
        The damper under test.
    current_A : float
        Coil current (A), held for the whole record.
    amplitude_m, frequency_hz : float
        Sinusoidal stroke amplitude (m) and frequency (Hz).
    sample_rate_hz : float
        Sampling rate (Hz).
    cycles : float
        Number of periods recorded.
    noise_N : float
        Standard deviation of Gaussian force noise (N); 0 = none.
    seed : int
        Bench seed; the condition's generator is :func:`condition_seed`.

    Returns
    -------
    BenchRecord
        Arrays of shape (round(cycles fs / f) + 1,).

    """
    return run_bench(damper, [BenchCondition(float(current_A), float(amplitude_m),
                                             float(frequency_hz))],
                     sample_rate_hz, cycles, noise_N, seed)[0]


def run_bench(damper: BoucWenDamper, conditions: Sequence[BenchCondition],
              sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ, cycles: float = DEFAULT_CYCLES,
              noise_N: float = 0.0, seed: int = 0) -> list[BenchRecord]:
    """
    Run every condition; records come back in the order of ``conditions``.

    Conditions that share amplitude and frequency share the stroke history,
    so they are simulated together as one batch (one row per current).
    """
    groups: dict[tuple[float, float], list[int]] = {}
    for index, cond in enumerate(conditions):
        groups.setdefault((cond.amplitude_m, cond.frequency_hz), []).append(index)
    records: list[BenchRecord | None] = [None] * len(conditions)
    for (amplitude, frequency), indices in groups.items():
        time, stroke, rate = sine_stroke(amplitude, frequency, sample_rate_hz, cycles)
        currents = np.array([conditions[i].current_A for i in indices])[:, None]
        strokes = np.broadcast_to(stroke, (len(indices), stroke.size))
        rates = np.broadcast_to(rate, (len(indices), stroke.size))
        if getattr(damper.params, 'model', 'bouc_wen') == 'spencer':  # SpencerDamper: needs dt
            force = damper.simulate(strokes, rates, currents, 1.0 / sample_rate_hz, z0=0.0,
                                    include_preload=True)[0]
        else:
            force, _ = damper.simulate(strokes, rates, currents, z0=0.0, include_preload=True)
        for row, index in enumerate(indices):
            cond = conditions[index]
            records[index] = BenchRecord(
                time_s=time.copy(), displacement_m=stroke.copy(), velocity_m_per_s=rate.copy(),
                current_A=np.full(time.size, cond.current_A),
                force_N=force[row] + _noise(noise_N, seed, cond, time.size),
                name=cond.name, amplitude_m=cond.amplitude_m, frequency_hz=cond.frequency_hz)
    return [r for r in records if r is not None]


def write_bench_csv(path: str | Path, record: BenchRecord) -> Path:
    """Write one record as a CSV with the header :data:`BENCH_COLUMNS`."""
    path = Path(path)
    np.savetxt(path, record.columns(), fmt=_CSV_FORMAT, delimiter=',',
               header=','.join(BENCH_COLUMNS), comments='')
    return path


def check_bench_ranges(path: str | Path, names: Sequence[str], table: NDArray[np.float64]
                       ) -> None:
    """
    Refuse a column whose magnitude exceeds :data:`BENCH_LIMITS`.

    Parameters
    ----------
    path : str or Path
        The file, for the message.
    names : sequence of str
        Column names of ``table``, in order.
    table : ndarray, shape (n_rows, len(names))
        Finite values read from ``path``.

    Raises
    ------
    BenchDataError
        Naming the file, the column, the first offending file line and its value.

    """
    for j, name in enumerate(names):
        limit = BENCH_LIMITS.get(name)
        if limit is None:
            continue
        bad = np.flatnonzero(np.abs(table[:, j]) > limit)
        if bad.size:
            raise BenchDataError(
                f'{path}: {name} = {table[bad[0], j]:.4g} at file line {bad[0] + 2} is beyond '
                f'±{limit:g}, not a damper bench measurement ({bad.size} row(s)); check the '
                f'units and repair the file')


def read_columns(path: Path, header: Sequence[str], names: Sequence[str]
                 ) -> NDArray[np.float64]:
    """
    Read the columns ``names`` of a bench or record CSV whose header is ``header``.

    Checks shared by every bench reader: numbers only, finite, at least 10 rows,
    magnitudes within :data:`BENCH_LIMITS`, ``time_s`` strictly increasing.

    Returns
    -------
    ndarray, shape (n_rows, len(names))
        In the order of ``names``.

    Raises
    ------
    BenchDataError
        Naming the file, the problem and the first offending file line.

    """
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', UserWarning)  # "no data": reported below instead
            table = np.loadtxt(path, delimiter=',', skiprows=1, ndmin=2,
                               usecols=[header.index(name) for name in names])
    except ValueError as exc:
        raise BenchDataError(f'{path}: a row is not {len(header)} comma-separated numbers '
                             f'({exc})') from None
    bad_rows = np.flatnonzero(~np.all(np.isfinite(table), axis=1))
    if bad_rows.size:
        rows = ', '.join(str(r + 2) for r in bad_rows[:5])  # +2: 1-based, after the header
        raise BenchDataError(f'{path}: {bad_rows.size} row(s) hold NaN or infinite values '
                             f'(file line(s) {rows}{", ..." if bad_rows.size > 5 else ""}); '
                             f'remove or repair them')
    if table.shape[0] < 10:
        raise BenchDataError(f'{path}: only {table.shape[0]} data row(s); need at least 10')
    check_bench_ranges(path, names, table)
    time = table[:, names.index('time_s')]
    steps = np.diff(time)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0))
        raise BenchDataError(f'{path}: time_s is not strictly increasing (file line {k + 3}: '
                             f'{time[k + 1]:.6g} s after {time[k]:.6g} s)')
    return table


def read_bench_csv(path: str | Path) -> BenchRecord:
    """
    Read and validate one bench CSV.

    The header must name every column of :data:`BENCH_COLUMNS` (any order;
    extra columns are ignored). Rejected, with :class:`BenchDataError`
    naming the file and the problem: a missing column, text that is not a
    number, NaN or infinite values, a magnitude beyond :data:`BENCH_LIMITS`,
    fewer than 10 rows, time that is not
    strictly increasing, a stroke that does not move, a current that is not
    constant (one file is one working condition) or negative.

    Returns
    -------
    BenchRecord
        ``amplitude_m`` and ``frequency_hz`` estimated from the displacement
        and velocity by :func:`_sine_fit` (exact for a sampled sine).

    """
    path = Path(path)
    if not path.is_file():
        raise BenchDataError(f'{path}: no such file')
    with path.open() as handle:
        header_line = handle.readline()
    header = [name.strip() for name in header_line.strip().split(',')]
    missing = [name for name in BENCH_COLUMNS if name not in header]
    if missing:
        raise BenchDataError(
            f'{path}: missing column(s) {", ".join(missing)}; the header must name '
            f'{",".join(BENCH_COLUMNS)} (found {",".join(header) or "an empty line"})')
    table = read_columns(path, header, BENCH_COLUMNS)
    time, stroke, rate, current, force = table.T
    if not np.ptp(stroke) > 0:
        raise BenchDataError(f'{path}: displacement_m does not change; nothing to identify')
    level = float(np.median(current))
    if np.ptp(current) > 1e-3 + 1e-2 * abs(level):
        raise BenchDataError(
            f'{path}: current_A varies from {current.min():.4g} to {current.max():.4g} A; each '
            f'file must be one working condition at a constant current')
    if level < 0:
        raise BenchDataError(f'{path}: current_A is negative ({level:.4g} A)')
    frequency, amplitude = _sine_fit(time, stroke, rate)
    return BenchRecord(time_s=time, displacement_m=stroke, velocity_m_per_s=rate,
                       current_A=current, force_N=force, name=path.stem, amplitude_m=amplitude,
                       frequency_hz=frequency, source=str(path))


def _sine_fit(time: NDArray[np.float64], stroke: NDArray[np.float64],
              rate: NDArray[np.float64]) -> tuple[float, float]:
    """
    Frequency (Hz) and amplitude (m) of a sampled sinusoidal stroke.

    A uniformly sampled sine obeys x[k+1] + x[k-1] = 2 cos(omega h) x[k]
    exactly, whatever the phase and the number of cycles, so omega follows
    from a one-parameter least-squares fit; then a = sqrt(x^2 + (v / omega)^2)
    at every sample. (Half the range of the samples would under-read a
    sine sampled 50 times a cycle by 0.2 %.) For other signals these are the
    equivalent sine's values.
    """
    step = float(np.median(np.diff(time)))
    centred = stroke - 0.5 * (stroke.max() + stroke.min())
    inner = centred[1:-1]
    cos_wh = float(np.dot(centred[2:] + centred[:-2], inner) / (2.0 * np.dot(inner, inner)))
    omega = float(np.arccos(np.clip(cos_wh, -1.0, 1.0))) / step
    if not omega > 0:
        return float('nan'), 0.5 * float(np.ptp(stroke))
    amplitude = float(np.median(np.sqrt(centred ** 2 + (rate / omega) ** 2)))
    return omega / (2.0 * np.pi), amplitude


def _figure4_records(records: Sequence[BenchRecord]) -> list[BenchRecord]:
    """Select the records at 5 mm, 1 Hz (or else the first amplitude and frequency), by current."""
    def at(amplitude_m: float, frequency_hz: float) -> list[BenchRecord]:
        return [r for r in records if math.isclose(r.amplitude_m, amplitude_m, rel_tol=1e-6)
                and math.isclose(r.frequency_hz, frequency_hz, rel_tol=1e-6)]
    chosen = at(FIG4_AMPLITUDE_MM * M_PER_MM, FIG4_FREQUENCY_HZ)
    if not chosen and records:
        chosen = at(records[0].amplitude_m, records[0].frequency_hz)
    return sorted(chosen, key=lambda r: r.current_level_A)


def write_bench(out_dir: str | Path, damper: BoucWenDamper | DamperParams | None = None,
                noise_N: float = 0.0, seed: int = 0,
                sample_rate_hz: float = DEFAULT_SAMPLE_RATE_HZ, cycles: float = DEFAULT_CYCLES,
                conditions: Sequence[BenchCondition] | None = None, plot: bool = True
                ) -> list[Path]:
    """
    Run the bench and write its CSV files, the Figure 4 PNG and a manifest.

    Parameters
    ----------
    out_dir : str or Path
        Directory, created if needed; existing files of the same names are replaced.
    damper : BoucWenDamper or DamperParams, optional
        Damper under test (default: the paper's Table 2).
    noise_N, seed, sample_rate_hz, cycles
        As in :func:`run_condition`.
    conditions : sequence of BenchCondition, optional
        Default :func:`bench_conditions` (the paper's 30).
    plot : bool
        Write :data:`FIG4_PNG`.

    Returns
    -------
    list of Path
        The CSV files, in the order of ``conditions``.

    """
    if damper is None:
        damper = BoucWenDamper()
    elif isinstance(damper, DamperParams):
        damper = damper_for(damper)
    conditions = bench_conditions() if conditions is None else list(conditions)
    names = [c.name for c in conditions]
    if len(set(names)) != len(names):
        raise ValueError('two conditions share a file name; make their set points distinct')
    i_max = float(damper.current_max_A)
    beyond = sorted({c.current_A for c in conditions if not 0.0 <= c.current_A <= i_max})
    if beyond:  # the model clamps, so the files would lie about the current they name
        raise ValueError(f'current(s) {beyond} A outside [0, {i_max:g}] A, the range of this '
                         'damper (current_max_A); give currents within it')
    bad = [c.name for c in conditions
           if not (c.amplitude_m > 0 and c.frequency_hz > 0)]
    if bad:
        raise ValueError(f'amplitude and frequency must be > 0 (conditions {bad[:3]})')
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    records = run_bench(damper, conditions, sample_rate_hz, cycles, noise_N, seed)
    paths = [write_bench_csv(out_dir / f'{r.name}.csv', r) for r in records]
    if plot:
        fig4 = _figure4_records(records)
        plot_force_loops(fig4, out_dir / FIG4_PNG,
                         f'Virtual bench (paper Fig. 4): last cycle at '
                         f'{fig4[0].amplitude_m / M_PER_MM:g} mm, {fig4[0].frequency_hz:g} Hz')
    manifest = {
        'protocol': 'x = a sin(2 pi f t), z(0) = 0, force includes the preload -k0 x0',
        'columns': list(BENCH_COLUMNS),
        'sample_rate_hz': sample_rate_hz, 'cycles': cycles, 'noise_N': noise_N, 'seed': seed,
        'damper': damper.params.to_mapping(),
        'conditions': [{'file': p.name, 'current_A': c.current_A,
                        'amplitude_mm': c.amplitude_m / M_PER_MM,
                        'frequency_hz': c.frequency_hz} for p, c in zip(paths, conditions)],
    }
    (out_dir / MANIFEST_JSON).write_text(json.dumps(manifest, indent=2) + '\n')
    return paths


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='damper_bench',
        description="Virtual MR damper test bench: the paper's 30 working conditions "
                    '(5 currents x 2 amplitudes x 3 frequencies), one CSV each, and the '
                    'Figure 4 loops.')
    parser.add_argument('--out', required=True, type=Path, help='output directory')
    parser.add_argument('--force', action='store_true',
                        help='overwrite the files of an earlier run in --out')
    parser.add_argument('--noise-N', type=float, default=0.0,
                        help='standard deviation of Gaussian force noise, N (default 0)')
    parser.add_argument('--seed', type=int, default=0, help='noise seed (default 0)')
    parser.add_argument('--damper', type=Path, default=None,
                        help="damper YAML (default: the paper's Table 2)")
    parser.add_argument('--rate-hz', type=float, default=DEFAULT_SAMPLE_RATE_HZ,
                        help='sampling rate, Hz (default 1000)')
    parser.add_argument('--cycles', type=float, default=DEFAULT_CYCLES,
                        help='periods recorded per condition (default 3)')
    parser.add_argument('--currents-A', type=float, nargs='+', default=list(PAPER_CURRENTS_A),
                        help='coil currents, A (default 0 0.25 0.5 0.75 1)')
    parser.add_argument('--amplitudes-mm', type=float, nargs='+',
                        default=list(PAPER_AMPLITUDES_MM),
                        help='stroke amplitudes, mm (default 5 10)')
    parser.add_argument('--frequencies-hz', type=float, nargs='+',
                        default=list(PAPER_FREQUENCIES_HZ),
                        help='excitation frequencies, Hz (default 0.5 1 2)')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Command line: ``damper_bench --out DIR [--noise-N 0] [--seed 0] [--damper YAML]``."""
    args = _parser().parse_args(argv)
    try:
        params = load_damper(args.damper)
        conditions = bench_conditions(args.currents_A, args.amplitudes_mm, args.frequencies_hz)
        check_output_dir(args.out, args.force, [f'{c.name}.csv' for c in conditions]
                         + [FIG4_PNG, MANIFEST_JSON])
        paths = write_bench(args.out, params, noise_N=args.noise_N, seed=args.seed,
                            sample_rate_hz=args.rate_hz, cycles=args.cycles,
                            conditions=conditions)
    except (ParameterError, ValueError, OSError) as exc:
        print(f'damper_bench: error: {" ".join(str(exc).split())[:500]}', file=sys.stderr)
        return 2
    print(f'damper_bench: wrote {len(paths)} conditions, {FIG4_PNG} and {MANIFEST_JSON} '
          f'to {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
