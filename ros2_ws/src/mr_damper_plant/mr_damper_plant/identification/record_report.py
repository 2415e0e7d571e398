# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Identification from records, and validation of a damper file on a record: YAML, report, plots.

``identify_damper --data DIR_OR_FILE --out damper.yaml --model bouc_wen|spencer|both
--holdout tail:0.3`` (also chosen automatically when a file's drive varies or
is a ``voltage_V`` column) reads the records
(:mod:`~mr_damper_plant.identification.records`), screens the segments no
model should be judged on (:mod:`~mr_damper_plant.identification.screening`),
fits each family on the first (1 - F) of each record
(:mod:`~mr_damper_plant.identification.record_fit`), scores it on the last F
and writes the better one. ``validate_damper --damper FILE --data DIR_OR_FILE``
(:func:`run_validation`) scores a damper file on any record with the same
report keys and plots.

Held-out figures (:func:`heldout_figures`, the same in both reports): the
NRMSE on the scored samples (``nrmse_rms``, ``nrmse_range``), the same with
the screened samples in (``with_screened``), the screened segments and why,
and the errors per drive level and per velocity band (``per_segment``).
"""
from __future__ import annotations

from dataclasses import replace
import json
import math
from pathlib import Path
import time as _time
from typing import Any, Sequence

from mr_common.progress import Progress
import numpy as np
from numpy.typing import NDArray

from .bench import BenchDataError
from .numerics import to_jsonable
from .record_families import FAMILIES
from .record_fit import fit_family, fit_steps, holdout_parts, Part, score
from .record_plots import plot_heldout
from .records import clip_command, COMMAND_UNITS, is_condition_set, load_records, parse_holdout
from .records import Record
from .screening import residual_outliers, screen
from ..params import DamperParams

__all__ = ['DEFAULT_BURN_IN_S', 'heldout_figures', 'run_record_identification',
           'run_validation', 'VELOCITY_BANDS_M_PER_S']

#: Default burn-in (s) for the unknown initial state of each segment.
DEFAULT_BURN_IN_S = 0.5
#: Edges of the velocity bands of the per-segment errors (m/s).
VELOCITY_BANDS_M_PER_S = (0.0, 0.01, 0.03, 0.1, 0.3, math.inf)
#: Edges of the drive-level bands, as fractions of the record's high drive level (the 99th
#: percentile of the recorded drive, so that a switching spike does not set it).
DRIVE_BANDS = (0.0, 0.1, 0.9, math.inf)

NRMSE_DEFINITION = ('nrmse_rms = rms(F_model - F) / rms(F - mean(F)); nrmse_range = '
                    'rms(F_model - F) / (max F - min F); pooled over the scored samples; each '
                    'part simulated from z = 0 (w = 0), the first burn_in_s seconds unscored; '
                    'screened segments (outside the fitting envelope, force at a rail, '
                    'residual outliers) unscored; with_screened: every sample scored')


def _bands(records: Sequence[Record], traces: Sequence[Any]) -> dict[str, list[dict[str, Any]]]:
    errors, force, speed, drive = [], [], [], []
    for r, first, stop, model, mask in traces:
        rec = records[r]
        errors.append((model - rec.force_N[first:stop])[mask])
        force.append(rec.force_N[first:stop][mask])
        speed.append(np.abs(rec.velocity_m_per_s[first:stop])[mask])
        drive.append(rec.command[first:stop][mask])
    err, meas, spd, lvl = (np.concatenate(a) for a in (errors, force, speed, drive))
    high = float(np.percentile(np.concatenate([r.command for r in records]), 99.0))
    unit = records[0].command_kind.rsplit('_', 1)[-1]
    scale = max(float(np.std(meas)), 1e-12) if meas.size else 1.0
    total = max(float(np.sum(err ** 2)), 1e-300)

    def rows(values: NDArray[np.float64], edges: Sequence[float], unit: str, factor: float):
        out = []
        for lo, hi in zip(edges[:-1], edges[1:]):
            sel = (values >= lo) & (values < hi)
            n = int(sel.sum())
            rms = float(np.sqrt(np.mean(err[sel] ** 2))) if n else float('nan')
            out.append({'band': f'{lo * factor:.3g}..{hi * factor:.3g} {unit}', 'samples': n,
                        'rms_error_N': rms, 'rms_error_over_rms_force': rms / scale,
                        'share_of_squared_error': float(np.sum(err[sel] ** 2)) / total})
        return out
    return {'by_velocity': rows(spd, VELOCITY_BANDS_M_PER_S, 'm/s', 1.0),
            'by_drive_level': rows(lvl / max(high, 1e-12), DRIVE_BANDS,
                                   f'{unit} (recorded drive)', high)}


def heldout_figures(params: DamperParams, records: Sequence[Record], parts: Sequence[Part],
                    burn_in_s: float, usable: Sequence[NDArray[np.bool_]],
                    segments: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """
    Held-out figures of ``params`` on ``parts``: screened, with screened in, per segment.

    ``usable`` and ``segments`` come from :func:`~mr_damper_plant.identification.screening.screen`;
    the residual outliers of the parts are screened here, after it.

    Returns
    -------
    dict
        ``nrmse_rms``, ``nrmse_range``, ``samples``, ``per_record`` (screened
        samples unscored), ``with_screened`` (the same with them scored),
        ``screened`` (the segments in the parts and why), ``screened_samples``,
        ``residual_outlier_samples``, ``per_segment``, and ``_traces`` and
        ``_usable`` (for the plots; not JSON).

    """
    first = score(params, records, parts, burn_in_s, usable)
    usable, outliers = residual_outliers(records, first['_traces'], usable)
    held = score(params, records, parts, burn_in_s, usable) if outliers else first
    everything = score(params, records, parts, burn_in_s)
    segments = sorted(list(segments) + outliers, key=lambda s: (s['record'], s['start_s']))
    inside = [s for s in segments if any(
        records[r].name == s['record'] and records[r].time_s[a] <= s['stop_s']
        and s['start_s'] <= records[r].time_s[b - 1] for r, a, b in parts)]
    out = dict(held)
    out['with_screened'] = {k: v for k, v in everything.items() if not k.startswith('_')}
    out['screened'] = inside
    out['screened_samples'] = int(everything['samples'] - held['samples'])
    out['residual_outlier_samples'] = int(first['samples'] - held['samples'])
    out['_usable'] = usable
    out['per_segment'] = _bands(records, held['_traces'])
    return out


def _print_figures(name: str, held: dict[str, Any], bands: bool = False) -> None:
    print(f'{name:>9}: held-out NRMSE {100 * held["nrmse_rms"]:.2f} % of RMS force '
          f'({100 * held["nrmse_range"]:.2f} % of range) on {held["samples"]} samples; '
          f'with the {held["screened_samples"]} screened samples in: '
          f'{100 * held["with_screened"]["nrmse_rms"]:.2f} %')
    for seg in held['screened']:
        if seg['reasons'][0].startswith('model residual'):
            print(f'{"":>11}scored without {seg["record"]} {seg["start_s"]:.4g}..'
                  f'{seg["stop_s"]:.4g} s ({seg["samples"]} samples): {seg["reasons"][0]}')
    if bands:
        for key, title in (('by_drive_level', 'drive'), ('by_velocity', '|velocity|')):
            cells = [f'{b["band"].split(" ")[0]}: {100 * b["rms_error_over_rms_force"]:.1f} % '
                     f'({100 * b["share_of_squared_error"]:.0f} % of the error)'
                     for b in held['per_segment'][key] if b['samples']]
            unit = held['per_segment'][key][0]['band'].split(' ', 1)[1]
            print(f'{"":>11}by {title} ({unit}): ' + ', '.join(cells))


def _public(held: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in held.items() if not k.startswith('_')}


def _record_summary(records: Sequence[Record]) -> list[dict[str, Any]]:
    return [{'name': r.name, 'source': r.source, 'samples': int(r.time_s.size),
             'rate_hz': 1.0 / r.dt_s, 'rate': r.rate_message, 'filled_samples': r.filled_samples,
             'duration_s': float(r.time_s[-1] - r.time_s[0]),
             'drive': f'{r.command_kind}: {COMMAND_UNITS[r.command_kind]}',
             'drive_clipped_samples': r.clipped, 'drive_min': r.command_min}
            for r in records]


def _check_parts(records: Sequence[Record], parts: Sequence[Part], burn_in_s: float) -> None:
    for r, first, stop in parts:
        length = records[r].time_s[stop - 1] - records[r].time_s[first]
        if length <= burn_in_s:
            raise BenchDataError(f'{records[r].source or records[r].name}: a part of '
                                 f'{length:.3g} s is not longer than the burn-in '
                                 f'({burn_in_s:g} s); use a longer record, a larger tail or a '
                                 f'shorter --burn-in')


def _split(records: Sequence[Record], holdout: str) -> tuple[list[Part], list[Part], str, bool]:
    mode, fraction = parse_holdout(holdout)
    conditions = is_condition_set(records)
    if mode == 'auto' and not conditions:
        mode, fraction = 'tail', 0.3
    if mode == 'none':
        fit_parts = [(i, 0, r.time_s.size) for i, r in enumerate(records)]
        return fit_parts, fit_parts, 'none (scored on the fitted data)', conditions
    fit_parts, held_parts, split = holdout_parts(records, mode, fraction)
    if not held_parts:
        held_parts = fit_parts
        split += '; scored on the fitted data'
    return fit_parts, held_parts, split, conditions and mode in ('auto', 'amplitude',
                                                                 'frequency')


def run_record_identification(data_dir: str | Path, out_yaml: str | Path,
                              plot_dir: str | Path | None = None, holdout: str = 'tail:0.3',
                              model: str = 'both', quick: bool = False,
                              burn_in_s: float = DEFAULT_BURN_IN_S, seed: int = 0,
                              echo: bool = True, records: Sequence[Record] | None = None,
                              rate_hz: float | None = None, screening: bool = True,
                              progress: Progress | None = None) -> dict[str, Any]:
    """
    Identify from records; write the YAML (the better family), the report, the plots.

    Parameters
    ----------
    data_dir : str or Path
        A record file or a directory of them (ignored when ``records`` is given).
    out_yaml : str or Path
        YAML to write; the report goes to ``<stem>_report.json`` beside it.
    plot_dir : str or Path or None
        Directory for the held-out plots (one PNG per family); None: no plots.
    holdout : str
        ``tail:F``, ``auto`` (condition sets: the amplitude split; records:
        ``tail:0.3``), ``amplitude``, ``frequency`` or ``none``.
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
    rate_hz : float or None
        The bench's sample rate (default: estimated from each time column).
    screening : bool
        Screen segments outside the fitting envelope or at a force rail (reported).
    progress : Progress, optional
        Counts each family's fit steps (:func:`~.record_fit.fit_steps`) and its held-out
        scoring (:mod:`mr_common.progress`).

    Returns
    -------
    dict
        The report written to JSON.

    """
    started = _time.perf_counter()
    if model not in FAMILIES + ('both',):
        raise ValueError(f'--model must be bouc_wen, spencer or both; got {model!r}')
    if not (math.isfinite(burn_in_s) and burn_in_s >= 0):
        raise ValueError(f'--burn-in must be >= 0 s, got {burn_in_s}')
    records = [clip_command(r) for r in (load_records(data_dir, rate_hz) if records is None
                                         else records)]
    fit_parts, held_parts, split, condition_split = _split(records, holdout)
    if condition_split:
        burn_in_s = 0.0  # the bench protocol: each condition starts at rest, z = 0
    _check_parts(records, held_parts + fit_parts, burn_in_s)
    u_max = float(max(r.command.max() for r in records))
    if not u_max > 0:
        raise BenchDataError('the drive is 0 throughout; the laws in the drive need it to vary')
    if screening:
        # A condition split holds out the larger amplitude on purpose: no envelope there.
        usable, segments = screen(records, fit_parts, envelope=not condition_split)
    else:
        usable, segments = [np.ones(r.time_s.size, dtype=bool) for r in records], []
    if echo:
        for r in records:
            print(r.rate_message)
        for s in segments:
            print(f'screened out {s["record"]} {s["start_s"]:.4g}..{s["stop_s"]:.4g} s '
                  f'({s["samples"]} samples): {"; ".join(s["reasons"])}')
    names = FAMILIES if model == 'both' else (model,)
    families: dict[str, Any] = {}
    fitted: dict[str, tuple[DamperParams, dict[str, Any]]] = {}
    failed: dict[str, str] = {}
    shown = Progress('', '', enabled=False) if progress is None else progress
    shown.add_total(len(names) * (fit_steps(quick) + 1))
    for name in names:
        try:
            params, info = fit_family(name, records, fit_parts, burn_in_s, u_max, quick, seed,
                                      usable, shown)
        except BenchDataError as exc:
            if len(names) == 1:
                raise
            failed[name] = str(exc)  # the other family may still describe the data
            if echo:
                print(f'{name:>9}: no valid damper ({exc})')
            continue
        shown.stage(f'{name}: held-out scoring')
        held = heldout_figures(params, records, held_parts, burn_in_s, usable, segments)
        fit_score = score(params, records, fit_parts, burn_in_s, usable)
        shown.update(1)
        fitted[name] = (params, held)
        families[name] = {
            'model': name, 'lag_rate_per_s': params.lag_rate_per_s,
            'lag_fall_rate_per_s': params.lag_fall_rate_per_s,
            'force_offset_N': params.force_offset_N, 'holdout': _public(held),
            'fit': {'nrmse_rms': fit_score['nrmse_rms'],
                    'nrmse_range': fit_score['nrmse_range']},
            'parameters': params.to_mapping(), 'optimiser': info}
    shown.close()  # the fits are done: the summary below is printed after the bar
    if not fitted:
        raise BenchDataError('; '.join(f'{k}: {v}' for k, v in failed.items()))
    names = tuple(n for n in names if n in fitted)
    best = min(names, key=lambda n: fitted[n][1]['nrmse_rms'])
    params, held = fitted[best]
    out_yaml = Path(out_yaml)
    out_yaml.parent.mkdir(parents=True, exist_ok=True)
    clipped = int(sum(r.clipped for r in records))
    kind = records[0].command_kind
    header = (f'{best} damper identified by identify_damper from {len(records)} record(s) in '
              f'{data_dir}\ndrive: {kind}, {COMMAND_UNITS[kind]} (max {u_max:.4g}); driver lag '
              f'rate {params.lag_rate_per_s:.4g} 1/s rising, {params.lag_fall_rate_per_s:.4g} '
              f'1/s falling; {clipped} negative drive sample(s) clipped to 0\n'
              f'load-cell force offset {params.force_offset_N:.4g} N\n'
              f'held-out ({split}): NRMSE {100 * held["nrmse_rms"]:.2f} % of RMS force, '
              f'{100 * held["nrmse_range"]:.2f} % of range; {held["screened_samples"]} screened '
              f'sample(s) left out (with them: {100 * held["with_screened"]["nrmse_rms"]:.2f} %)')
    for name in names:
        header += (f'\n  {name}: held-out NRMSE {100 * fitted[name][1]["nrmse_rms"]:.2f} % '
                   f'(rms), {100 * fitted[name][1]["nrmse_range"]:.2f} % (range)')
    params.to_yaml(out_yaml, header=header)
    plots = []
    if plot_dir is not None:
        plot_dir = Path(plot_dir)
        plot_dir.mkdir(parents=True, exist_ok=True)
        for name in names:
            plots.append(plot_heldout(
                plot_dir / f'heldout_{name}.png', records, fitted[name][1]['_traces'],
                fitted[name][1]['_usable'],
                f'{name}: held-out, measured vs model (NRMSE '
                f'{100 * fitted[name][1]["nrmse_rms"]:.2f} % of RMS force)'))
    report = {
        'data_dir': str(data_dir), 'damper_yaml': str(out_yaml), 'model': best,
        'command': kind, 'command_unit': COMMAND_UNITS[kind], 'command_max': u_max,
        'lag_rate_per_s': params.lag_rate_per_s,
        'lag_fall_rate_per_s': params.lag_fall_rate_per_s,
        'force_offset_N': params.force_offset_N,
        'command_clipped_samples': clipped,
        'command_clipped_per_record': {r.name: {'samples': r.clipped, 'min': r.command_min}
                                       for r in records},
        'records': _record_summary(records), 'burn_in_s': burn_in_s, 'split': split,
        'screened_segments': segments, 'nrmse_definition': NRMSE_DEFINITION,
        'holdout': families[best]['holdout'], 'parameters': params.to_mapping(),
        'families': families, 'failed_families': failed, 'plots': plots, 'quick': quick,
        'seed': seed,
        'total_wall_time_s': _time.perf_counter() - started,
    }
    report_path = out_yaml.with_name(out_yaml.stem + '_report.json')
    report_path.write_text(json.dumps(to_jsonable(report), indent=2) + '\n')
    report['report_json'] = str(report_path)
    if echo:
        for name in names:
            _print_figures(name, fitted[name][1], name == best)
        print(f'{clipped} negative drive sample(s) clipped to 0; wrote {best} to {out_yaml} '
              f'and {report_path} in {report["total_wall_time_s"]:.1f} s')
    return report


def _rezeroed(records: Sequence[Record], traces: Sequence[Any]
              ) -> tuple[list[Record], list[float]]:
    """Each record with its load cell's own zero: the mean of measured - model where scored."""
    out, zeros = list(records), [0.0] * len(records)
    for r, first, stop, model, mask in traces:
        rec = records[r]
        zero = float(np.mean((rec.force_N[first:stop] - model)[mask])) if mask.any() else 0.0
        zeros[r] = zero
        out[r] = replace(rec, force_N=rec.force_N - zero)
    return out, zeros


def run_validation(damper: DamperParams, damper_path: str | Path, data: str | Path,
                   out_json: str | Path, plot_dir: str | Path | None = None,
                   burn_in_s: float = DEFAULT_BURN_IN_S, rate_hz: float | None = None,
                   screening: bool = True, echo: bool = True, own_zero: bool = True
                   ) -> dict[str, Any]:
    """
    Score a damper file on every record of ``data`` (all of each record held out).

    The envelope of the screening is the records' own (a file fitted elsewhere
    has no fitting parts here), so force rails and residual outliers are what
    is screened; the keys of ``holdout`` are those of
    :func:`run_record_identification`'s report.

    A load cell is zeroed for each test, so by default (``own_zero``) each
    record's constant force offset is its own (the mean of measured - model
    over the scored samples, one number per record, reported as
    ``record_force_zero_N``) rather than the file's ``force_offset_N``; the
    figures with the file's offset are reported beside (``with_file_offset``).
    """
    started = _time.perf_counter()
    if not (math.isfinite(burn_in_s) and burn_in_s >= 0):
        raise ValueError(f'--burn-in must be >= 0 s, got {burn_in_s}')
    records = [clip_command(r) for r in load_records(data, rate_hz)]
    kind = records[0].command_kind
    if kind != damper.command:
        raise BenchDataError(f"{data}: the records' drive is {kind} but {damper_path} takes "
                             f'{damper.command}; validate on records of the same drive')
    parts = [(i, 0, r.time_s.size) for i, r in enumerate(records)]
    _check_parts(records, parts, burn_in_s)
    if screening:
        usable, segments = screen(records, parts)
    else:
        usable, segments = [np.ones(r.time_s.size, dtype=bool) for r in records], []
    held = heldout_figures(damper, records, parts, burn_in_s, usable, segments)
    file_offset = {'nrmse_rms': held['nrmse_rms'], 'nrmse_range': held['nrmse_range'],
                   'with_screened': held['with_screened']['nrmse_rms']}
    zeros = [0.0] * len(records)
    if own_zero:
        records, zeros = _rezeroed(records, held['_traces'])
        held = heldout_figures(damper, records, parts, burn_in_s, usable, segments)
    plots = []
    if plot_dir is not None:
        plot_dir = Path(plot_dir)
        plot_dir.mkdir(parents=True, exist_ok=True)
        plots.append(plot_heldout(plot_dir / f'heldout_{damper.model}.png', records,
                                  held['_traces'], held['_usable'],
                                  f'{Path(damper_path).name} on {Path(data).name}: NRMSE '
                                  f'{100 * held["nrmse_rms"]:.2f} % of RMS force'))
    report = {
        'data_dir': str(data), 'damper_yaml': str(damper_path), 'model': damper.model,
        'command': kind, 'command_unit': COMMAND_UNITS[kind], 'command_max': damper.current_max_A,
        'records': _record_summary(records), 'burn_in_s': burn_in_s,
        'split': 'validation (every record scored whole, fitted elsewhere)',
        'screened_segments': segments, 'nrmse_definition': NRMSE_DEFINITION,
        'holdout': _public(held), 'parameters': damper.to_mapping(), 'plots': plots,
        'own_zero': own_zero,
        'record_force_zero_N': {r.name: z for r, z in zip(records, zeros)},
        'with_file_offset': file_offset,
        'total_wall_time_s': _time.perf_counter() - started,
    }
    out_json = Path(out_json)
    out_json.parent.mkdir(parents=True, exist_ok=True)
    out_json.write_text(json.dumps(to_jsonable(report), indent=2) + '\n')
    if echo:
        for r in records:
            print(r.rate_message)
        _print_figures(damper.model, held, True)
        if own_zero:
            print(f'{"":>11}each record\'s load-cell zero (N, added to the file\'s '
                  f'{damper.force_offset_N:.4g} N): '
                  + ', '.join(f'{r.name} {z:+.4g}' for r, z in zip(records, zeros))
                  + f'; with the file\'s offset: {100 * file_offset["nrmse_rms"]:.2f} %')
        print(f'wrote {out_json} in {report["total_wall_time_s"]:.1f} s')
    return report
