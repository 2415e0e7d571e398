# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Report of the constant-current identification: the damper YAML, the JSON report, the plots.

:func:`run_identification` fits (:mod:`~mr_damper_plant.identification.condition_fit`)
on every condition and, for the held-out check of the paper's Figure 8, on a
part of them; it writes the YAML the plant loads (:meth:`DamperParams.to_yaml`),
``<stem>_report.json`` beside it and, with a plot directory, the
measured-vs-model loops of the paper's Figures 7 and 8.
"""
from __future__ import annotations

import json
from pathlib import Path
import time as _time
from typing import Any, Sequence

from mr_common.progress import Progress
import numpy as np

from .bench import BenchDataError, BenchRecord
from .bench_plots import plot_force_loops
from .condition_fit import (evaluate, holdout_split, hysteretic_force_N, identify,
                            IDENTIFY_STEPS, load_bench_dir, rescale_gauge, simulate_force)
from .numerics import to_jsonable
from ..damper import M_PER_MM
from ..params import DamperParams

__all__ = ['run_identification']


def _summary(rows: Sequence[dict[str, Any]]) -> dict[str, float]:
    values = np.array([r['nrmse'] for r in rows]) if rows else np.array([np.nan])
    return {'max': float(np.max(values)), 'mean': float(np.mean(values)),
            'median': float(np.median(values))}


def _table(final_rows: Sequence[dict[str, Any]], holdout_rows: dict[str, dict[str, Any]],
           validate_names: set[str]) -> str:
    # Two models: the one written (fitted on every condition) and the held-out check's
    # (fitted on the 'fit' rows only, so its score on 'held-out' rows is a validation).
    lines = [f'{"":<26}{"":>7}{"":>8}{"":>8}{"fit on all":>11}{"held-out check":>18}',
             f'{"condition":<26}{"I (A)":>7}{"a (mm)":>8}{"f (Hz)":>8}{"NRMSE":>11}'
             f'{"role":>10}{"NRMSE":>8}']
    for row in final_rows:
        held = holdout_rows.get(row['name'])
        role = '' if held is None else ('held-out' if row['name'] in validate_names else 'fit')
        held_text = '' if held is None else f'{100 * held["nrmse"]:7.2f}%'
        lines.append(f'{row["name"]:<26}{row["current_A"]:>7.3g}{row["amplitude_mm"]:>8.3g}'
                     f'{row["frequency_hz"]:>8.3g}{100 * row["nrmse"]:>10.2f}%{role:>10}'
                     f'{held_text:>8}')
    return '\n'.join(lines)


def _plots(plot_dir: Path, records: Sequence[BenchRecord], params: DamperParams,
           validate: Sequence[int], holdout_params: DamperParams | None) -> list[str]:
    plot_dir.mkdir(parents=True, exist_ok=True)
    written = []

    # Figure 7: the reference condition (5 mm, 1 Hz if present), every current, final model.
    def key(r: BenchRecord) -> tuple[float, float]:
        return round(r.amplitude_m / M_PER_MM, 3), float(f'{r.frequency_hz:.3g}')
    keys = sorted({key(r) for r in records})
    reference = (5.0, 1.0) if (5.0, 1.0) in keys else keys[0]
    chosen = sorted([r for r in records if key(r) == reference], key=lambda r: r.current_level_A)
    path = plot_dir / 'fig7_identified_loops.png'
    plot_force_loops(chosen, path, f'Identified model vs data (paper Fig. 7): {reference[0]:g} '
                                   f'mm, {reference[1]:g} Hz', simulate_force(params, chosen))
    written.append(str(path))
    if validate and holdout_params is not None:
        # Figure 8: a held-out condition (10 mm, 0.5 Hz, 0.25 A if present), fitted without it.
        held = [records[i] for i in validate]
        pick = [r for r in held if key(r) == (10.0, 0.5) and abs(r.current_level_A - 0.25) < 1e-3]
        record = (pick or held)[0]
        path = plot_dir / 'fig8_holdout_loops.png'
        plot_force_loops([record], path, f'Held-out check (paper Fig. 8): {record.name}, model '
                                         f'fitted without it',
                         simulate_force(holdout_params, [record]))
        written.append(str(path))
    return written


def run_identification(data_dir: str | Path, out_yaml: str | Path,
                       plot_dir: str | Path | None = None, holdout: str = 'auto',
                       quick: bool = False, a0: float | None = None, echo: bool = True,
                       progress: Progress | None = None) -> dict[str, Any]:
    """
    Identify from a directory of bench CSVs; write the YAML, the JSON report, the plots.

    Parameters
    ----------
    data_dir : str or Path
        Directory of bench CSV files.
    out_yaml : str or Path
        Damper YAML to write; the report goes to ``<stem>_report.json`` beside it.
    plot_dir : str or Path, optional
        Directory for ``fig7_identified_loops.png`` and ``fig8_holdout_loops.png``.
    holdout : {'auto', 'amplitude', 'frequency', 'none'}
        Held-out check, see :func:`holdout_split`.
    quick : bool
        Fewer starts and evaluations.
    a0 : float, optional
        Express the result with A(0) = a0 (same force; see :func:`rescale_gauge`).
    echo : bool
        Print the NRMSE table.
    progress : Progress, optional
        Counts each stage of each fit (:mod:`mr_common.progress`).

    Returns
    -------
    dict
        The report written to JSON.

    """
    started = _time.perf_counter()
    records = load_bench_dir(data_dir)
    fit_idx, validate_idx, split = holdout_split(records, holdout)
    if progress is not None:
        progress.add_total(IDENTIFY_STEPS * (2 if validate_idx else 1))
    result = identify(records, quick=quick, progress=progress)
    params = result.params if a0 is None else rescale_gauge(result.params, a0)
    final_rows = evaluate(params, records)

    holdout_rows: dict[str, dict[str, Any]] = {}
    holdout_report: dict[str, Any] = {'split': split}
    holdout_params = None
    if validate_idx:
        fit_records = [records[i] for i in fit_idx]
        try:
            holdout_result = identify(fit_records, quick=quick, progress=progress,
                                      label='held-out fit')
        except BenchDataError as exc:
            holdout_report['skipped'] = str(exc)
        else:
            holdout_params = holdout_result.params
            rows = evaluate(holdout_params, records)
            holdout_rows = {row['name']: row for row in rows}
            validate_rows = [rows[i] for i in validate_idx]
            holdout_report.update({
                'fit_on': [records[i].name for i in fit_idx],
                'validate_on': [records[i].name for i in validate_idx],
                'fit_nrmse': {rows[i]['name']: rows[i]['nrmse'] for i in fit_idx},
                'heldout_nrmse': {row['name']: row['nrmse'] for row in validate_rows},
                'heldout_summary': _summary(validate_rows),
                'parameters': holdout_params.to_mapping(),
            })

    if progress is not None:
        progress.close()  # the fits are done: the table below is printed after the bar
    out_yaml = Path(out_yaml)
    out_yaml.parent.mkdir(parents=True, exist_ok=True)
    summary = _summary(final_rows)
    header = (f'Bouc-Wen damper identified by identify_damper from {len(records)} bench '
              f'conditions in {data_dir}\n'
              f'current levels (A): {", ".join(f"{v:g}" for v in result.levels_A)}\n'
              f'force NRMSE (RMS error / measured range): max {100 * summary["max"]:.2f} %, '
              f'mean {100 * summary["mean"]:.2f} %\n'
              f'gauge: A(0) = {np.polyval(params.A, 0.0):.6g} (z and alpha scale together; '
              f'the force does not depend on it)')
    if 'heldout_summary' in holdout_report:
        header += (f'\nheld-out check ({split}): max NRMSE '
                   f'{100 * holdout_report["heldout_summary"]["max"]:.2f} %')
    params.to_yaml(out_yaml, header=header)

    plots = _plots(Path(plot_dir), records, params, validate_idx, holdout_params) \
        if plot_dir is not None else []
    levels = result.levels_A
    report = {
        'data_dir': str(data_dir), 'damper_yaml': str(out_yaml),
        'nrmse_definition': 'sqrt(mean((F_model - F_measured)^2)) / (max(F_measured) - '
                            'min(F_measured)) over all samples of a condition; the model is '
                            'driven by the measured displacement and velocity from z = 0',
        'parameters': params.to_mapping(),
        'gauge_free': {
            'current_levels_A': levels,
            'c0_N_s_per_mm': np.polyval(params.c0_N_s_per_mm, levels),
            'hysteretic_force_N': hysteretic_force_N(params, levels),
            'k0_N_per_mm': params.k0_N_per_mm[0],
            'preload_N': -params.k0_N_per_mm[0] * params.x0_mm[0],
            'gamma_plus_beta_per_mm': params.gamma[0] + params.beta[0],
            'gamma_minus_beta_per_mm': params.gamma[0] - params.beta[0],
            'n': params.n[0],
        },
        'conditions': final_rows, 'summary': summary, 'holdout': holdout_report,
        'stages': {
            'per_current': dict(result.stage1.items()),
            'current_laws': {k: v for k, v in result.stage2.items()
                             if k not in ('g_mid', 'g_max')},
            'joint': result.stage3,
        },
        'plots': plots, 'quick': quick,
        'identification_wall_time_s': result.wall_time_s,
        'total_wall_time_s': _time.perf_counter() - started,
    }
    report_path = out_yaml.with_name(out_yaml.stem + '_report.json')
    report_path.write_text(json.dumps(to_jsonable(report), indent=2) + '\n')
    report['report_json'] = str(report_path)
    if echo:
        validate_names = {records[i].name for i in validate_idx}
        print(_table(final_rows, holdout_rows, validate_names))
        line = (f'all data: NRMSE max {100 * summary["max"]:.2f} %, mean '
                f'{100 * summary["mean"]:.2f} %')
        if 'heldout_summary' in holdout_report:
            held = holdout_report['heldout_summary']
            line += (f'; held-out ({split}): max {100 * held["max"]:.2f} %, mean '
                     f'{100 * held["mean"]:.2f} %')
        print(line)
        print(f'wrote {out_yaml} and {report_path} in {report["total_wall_time_s"]:.1f} s')
    return report
