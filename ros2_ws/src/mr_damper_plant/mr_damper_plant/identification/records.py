# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Bench records as they come: reading, sample rate, gaps, command clipping.

A record is a CSV (or ``.csv.gz``) with the columns ``time_s,
displacement_m, velocity_m_per_s, force_N`` and one drive column,
``current_A`` (the coil current) or ``voltage_V`` (the command to the
current driver): SI units, named in the header, so the unit of every column
and the drive quantity stay explicit. The drive may vary in any way.

Time as exported
----------------
The time column is taken as printed
(:func:`~mr_damper_plant.identification.sampling.estimate_rate`): a column
consistent with one constant rate within its printed precision is that rate
(one line says so), jitter up to a quarter step is accepted and reported,
``rate_hz`` (``--rate-hz``) states the rate, and only a really irregular
column is refused, naming the file line. The record is then put on
the exact grid t_0 + k / rate; up to
:data:`~mr_damper_plant.identification.sampling.MAX_GAP_SAMPLES` consecutive
missing samples are filled by linear interpolation (counted in
``filled_samples``), a longer gap is refused (split the record there).

Drive readings below 0 (sensor noise around 0 V or 0 A) are clipped to 0 and
counted (``clipped``); a record whose drive is mostly negative is refused.
"""
from __future__ import annotations

from dataclasses import dataclass
import gzip
from pathlib import Path
from typing import Sequence

import numpy as np
from numpy.typing import NDArray

from .bench import BenchDataError, read_columns
from .sampling import estimate_rate, MAX_GAP_SAMPLES, SamplingError

__all__ = ['COMMAND_COLUMNS', 'COMMAND_UNITS', 'RECORD_COLUMNS', 'Record', 'read_record_csv',
           'load_records', 'clip_command', 'is_condition_set', 'parse_holdout',
           'write_record_csv', 'record_paths']

#: Columns every record needs (SI), and the command column, one of these.
RECORD_COLUMNS = ('time_s', 'displacement_m', 'velocity_m_per_s', 'force_N')
COMMAND_COLUMNS = ('current_A', 'voltage_V')
#: Unit of each drive column, for messages and reports.
COMMAND_UNITS = {'current_A': 'A (coil current)', 'voltage_V': 'V (command to the driver)'}
_CSV_FORMAT = '%.10g'


@dataclass
class Record:
    """
    One bench record on a uniform grid, every array shape (n_samples,), SI units.

    ``command`` is the recorded drive (A or V, see ``command_kind``) with
    negative readings clipped to 0; ``clipped`` counts them. ``rate_message``
    says how the rate was found; ``filled_samples`` counts the missing samples
    filled by interpolation.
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
    rate_message: str = ''
    filled_samples: int = 0

    @property
    def dt_s(self) -> float:
        """Return the sample period (s)."""
        return float((self.time_s[-1] - self.time_s[0]) / max(self.time_s.size - 1, 1))

    @property
    def constant_command(self) -> bool:
        """Whether the drive is one level throughout (a constant-current condition)."""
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


def _header(path: Path) -> list[str]:
    opener = gzip.open if path.suffix == '.gz' else open
    try:
        with opener(path, 'rt') as handle:
            line = handle.readline()
    except (OSError, UnicodeDecodeError, EOFError) as exc:
        raise BenchDataError(f'{path}: cannot read it as text ({exc})') from None
    return [name.strip() for name in line.strip().split(',')]


def _on_grid(path: Path, table: NDArray[np.float64], rate_hz: float | None
             ) -> tuple[NDArray[np.float64], str, int]:
    """Put the rows on the constant-rate grid; fill short gaps; return table, message, filled."""
    try:
        rate = estimate_rate(table[:, 0], rate_hz, where=str(path))
    except SamplingError as exc:
        raise BenchDataError(str(exc)) from None
    size = int(rate.grid_index[-1]) + 1
    grid_time = rate.t0_s + np.arange(size) * rate.dt_s
    if rate.missing.size:
        runs = np.split(rate.missing, np.flatnonzero(np.diff(rate.missing) > 1) + 1)
        longest = max(runs, key=len)
        if longest.size > MAX_GAP_SAMPLES:
            raise BenchDataError(f'{path}: {longest.size} samples missing after '
                                 f'{grid_time[longest[0] - 1]:.6g} s (more than '
                                 f'{MAX_GAP_SAMPLES}); split the record there')
    out = np.empty((size, table.shape[1]))
    out[:, 0] = grid_time
    for j in range(1, table.shape[1]):
        out[:, j] = np.interp(grid_time, grid_time[rate.grid_index], table[:, j])
    return out, rate.message, int(rate.missing.size)


def read_record_csv(path: str | Path, rate_hz: float | None = None) -> Record:
    """
    Read and validate one record CSV (``.csv`` or ``.csv.gz``, any drive history).

    Parameters
    ----------
    path : str or Path
        The file.
    rate_hz : float, optional
        The bench's sample rate; default: estimated from the time column.

    Raises
    ------
    BenchDataError
        Missing file or column, both or neither drive column, text that is
        not a number, NaN or infinite values, a magnitude beyond
        :data:`~mr_damper_plant.identification.bench.BENCH_LIMITS`, fewer than 10 rows, time
        not strictly increasing or not one constant rate, a long gap, a stroke that does
        not move, a drive that is mostly negative.

    """
    path = Path(path)
    if not path.is_file():
        raise BenchDataError(f'{path}: no such file')
    header = _header(path)
    missing = [name for name in RECORD_COLUMNS if name not in header]
    commands = [name for name in COMMAND_COLUMNS if name in header]
    if not commands:
        missing.insert(3, 'current_A')
    if missing:
        raise BenchDataError(f'{path}: missing column(s) {", ".join(missing)}; the header must '
                             f'name {",".join(RECORD_COLUMNS[:3])},current_A,force_N (or '
                             f'voltage_V in place of current_A), SI units; found '
                             f'{",".join(header) or "an empty line"}')
    if len(commands) != 1:
        raise BenchDataError(f'{path}: needs exactly one drive column, current_A or '
                             f'voltage_V; found both')
    kind = commands[0]
    names = RECORD_COLUMNS + (kind,)
    table, message, filled = _on_grid(path, read_columns(path, header, names), rate_hz)
    time, stroke, rate, force, command = table.T
    if not np.ptp(stroke) > 0:
        raise BenchDataError(f'{path}: displacement_m does not change; nothing to identify')
    negative = command < 0
    if np.mean(negative) > 0.5:
        raise BenchDataError(f'{path}: {kind} is negative in {np.mean(negative):.0%} of the '
                             f'samples (median {np.median(command):.4g}); an MR damper drive '
                             f'is >= 0 (flip the sign or fix the channel)')
    name = path.name.split('.')[0]
    return Record(time_s=time, displacement_m=stroke, velocity_m_per_s=rate,
                  command=np.where(negative, 0.0, command), force_N=force, command_kind=kind,
                  clipped=int(np.count_nonzero(negative)), command_min=float(command.min()),
                  name=name, source=str(path), rate_message=message, filled_samples=filled)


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
                  name=record.name, source=record.source, rate_message=record.rate_message,
                  filled_samples=record.filled_samples)


def record_paths(data: str | Path) -> list[Path]:
    """Return the record files of ``data``: the file itself, or a folder's ``*.csv[.gz]``."""
    data = Path(data)
    if data.is_file():
        return [data]
    if not data.is_dir():
        raise BenchDataError(f'{data}: directory not found; pass the folder of bench CSVs or '
                             f'one record file')
    paths = sorted(list(data.glob('*.csv')) + list(data.glob('*.csv.gz')))
    if not paths:
        raise BenchDataError(f'{data}: empty, no *.csv bench files found (nor *.csv.gz)')
    return paths


def load_records(data: str | Path, rate_hz: float | None = None) -> list[Record]:
    """Every record of ``data`` (a file or a folder, sorted), validated; one drive kind for all."""
    records = [read_record_csv(p, rate_hz) for p in record_paths(data)]
    kinds = sorted({r.command_kind for r in records})
    if len(kinds) > 1:
        raise BenchDataError(f'{data}: the files mix drive columns ({", ".join(kinds)}); '
                             f'one damper YAML takes one kind of drive')
    return records


def is_condition_set(records: Sequence[Record]) -> bool:
    """Constant-current records (the paper's protocol), which the condition fit takes."""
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
