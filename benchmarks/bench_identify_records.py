"""Issue 17's full-size check: identification from long broadband records, both families.

    python benchmarks/bench_identify_records.py [--out results/identify_records] [--cases ...]

Each case draws a synthetic record (:func:`mr_damper_plant.identification.bench_records.synthetic_record`:
broadband displacement, a randomly switching 0-2.25 V command through a first-order
driver lag, 3 kHz, 1 % force noise, a random initial z), writes it as a CSV, runs the
command line ``identify_damper --model both --holdout tail:0.3`` on it (timed), and
compares the held-out NRMSE with the hidden truth's own score on the same noisy data
(the same scoring: the last 30 % simulated from z = 0, 0.5 s burn-in). ``--paper``
also runs today's 30-condition check (1 kHz, 2 % noise, seed 5, as tests/test_identify.py)
so its figures can be compared before/after. Writes ``summary.json`` and each case's
report and held-out plots under ``--out``.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import sys
import tempfile
import time

import numpy as np

CASES = {
    # name: truth, duration (s), amplitude (mm), lag rate (1/s), hold times (s), z0 fraction, seed
    'bouc_wen_40s': ('bouc_wen', 40.0, 8.0, 150.0, (0.02, 0.4), 0.5, 11),
    'spencer_40s': ('spencer', 40.0, 8.0, 190.0, (0.02, 0.4), 0.5, 12),
    'spencer_60s_5mm': ('spencer', 60.0, 5.0, 120.0, (0.05, 0.5), 0.5, 15),
    'bouc_wen_20s_harsh': ('bouc_wen', 20.0, 10.0, 280.0, (0.01, 0.1), 1.0, 14),
    'spencer_20s_harsh': ('spencer', 20.0, 10.0, 280.0, (0.01, 0.1), 1.0, 13),
}


def run_case(name: str, out_dir: Path) -> dict:
    from mr_damper_plant.identification.bench_records import (paper_damper_in_volts,
                                                              spencer_1997_params,
                                                              synthetic_record)
    from mr_damper_plant.identification.identify import main
    from mr_damper_plant.identification.record_fit import score
    from mr_damper_plant.identification.records import clip_command, write_record_csv
    family, duration, amplitude, lag, hold, z0_fraction, seed = CASES[name]
    truth = (spencer_1997_params(lag) if family == 'spencer'
             else paper_damper_in_volts(lag_rate_per_s=lag))
    record, _ = synthetic_record(truth, duration_s=duration, rate_hz=3000.0,
                                 amplitude_mm=amplitude, v_max_m_per_s=1.0, noise_fraction=0.01,
                                 hold_s=hold, z0_fraction=z0_fraction, seed=seed, name=name)
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / 'data'
        data.mkdir()
        write_record_csv(data / f'{name}.csv', record)
        case_dir = out_dir / name
        started = time.perf_counter()
        code = main(['--data', str(data), '--out', str(case_dir / 'damper.yaml'), '--model',
                     'both', '--holdout', 'tail:0.3', '--plot', str(case_dir), '--seed', '0',
                     '--force'])  # the bench's own folder: a rerun replaces its result
        wall = time.perf_counter() - started
    if code != 0:
        raise SystemExit(f'{name}: identify_damper exited {code}')
    report = json.loads((case_dir / 'damper_report.json').read_text())
    rec = clip_command(record)
    n = rec.time_s.size
    own = score(truth, [rec], [(0, int(round(0.7 * n)), n)], report['burn_in_s'])
    chosen = report['holdout']
    row = {
        'truth': family, 'duration_s': duration, 'rate_hz': 3000.0, 'amplitude_mm': amplitude,
        'peak_velocity_m_per_s': float(np.max(np.abs(record.velocity_m_per_s))),
        'hold_s': list(hold), 'seed': seed, 'samples': int(n),
        'true_lag_rate_per_s': lag, 'chosen_model': report['model'],
        'truth_heldout': {'nrmse_rms': own['nrmse_rms'], 'nrmse_range': own['nrmse_range']},
        'heldout': {'nrmse_rms': chosen['nrmse_rms'], 'nrmse_range': chosen['nrmse_range']},
        'ratio_to_truth': chosen['nrmse_rms'] / own['nrmse_rms'],
        'lag_rate_per_s': report['lag_rate_per_s'],
        'lag_rate_error': report['lag_rate_per_s'] / lag - 1.0,
        'families': {k: {'nrmse_rms': v['holdout']['nrmse_rms'],
                         'nrmse_range': v['holdout']['nrmse_range'],
                         'ratio_to_truth': v['holdout']['nrmse_rms'] / own['nrmse_rms'],
                         'lag_rate_per_s': v['lag_rate_per_s'],
                         'fit_wall_time_s': v['optimiser']['wall_time_s']}
                     for k, v in report['families'].items()},
        'command_clipped_samples': report['command_clipped_samples'],
        'identification_wall_time_s': wall,
    }
    row['pass'] = {'nrmse_within_1.2x_truth': row['ratio_to_truth'] <= 1.2,
                   'right_family': row['chosen_model'] == family,
                   'lag_within_10pct': abs(row['lag_rate_error']) <= 0.10,
                   'under_2_min': wall < 120.0}
    return row


def run_paper(out_dir: Path) -> dict:
    """Today's check: the paper's 30 conditions, 1 kHz, 2 % noise, held out by amplitude."""
    from mr_damper_plant.damper import BoucWenDamper
    from mr_damper_plant.identification.bench import bench_conditions, run_bench, write_bench
    from mr_damper_plant.identification.identify import main
    from mr_damper_plant.params import load_damper
    truth = load_damper()
    peak = run_bench(BoucWenDamper(truth), bench_conditions([1.0], [5.0], [1.0]))[0]
    preload = -truth.k0_N_per_mm[0] * truth.x0_mm[0]
    noise = 0.02 * float(np.max(np.abs(peak.force_N - preload)))
    with tempfile.TemporaryDirectory() as tmp:
        write_bench(Path(tmp) / 'data', truth, noise_N=noise, seed=5, plot=False)
        started = time.perf_counter()
        code = main(['--data', str(Path(tmp) / 'data'), '--out', str(Path(tmp) / 'd.yaml')])
        wall = time.perf_counter() - started
        report = json.loads((Path(tmp) / 'd_report.json').read_text())
    return {'exit_code': code, 'noise_N': noise, 'split': report['holdout']['split'],
            'heldout_nrmse_max': report['holdout']['heldout_summary']['max'],
            'heldout_nrmse_mean': report['holdout']['heldout_summary']['mean'],
            'all_data_nrmse_max': report['summary']['max'],
            'wall_time_s': wall}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('results/identify_records'))
    parser.add_argument('--cases', nargs='*', default=list(CASES), choices=list(CASES))
    parser.add_argument('--paper', action='store_true', help="also today's 30-condition check")
    parser.add_argument('--paper-only', action='store_true')
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    summary = {'machine': {'cpus': os.cpu_count(), 'python': sys.version.split()[0]}}
    if args.paper or args.paper_only:
        summary['paper_30_conditions'] = run_paper(args.out)
        print('paper 30 conditions:', json.dumps(summary['paper_30_conditions']))
    if not args.paper_only:
        summary['cases'] = {}
        for name in args.cases:
            row = run_case(name, args.out)
            summary['cases'][name] = row
            print(f'{name}: chosen {row["chosen_model"]}, held-out {100 * row["heldout"]["nrmse_rms"]:.3f} % '
                  f'vs truth {100 * row["truth_heldout"]["nrmse_rms"]:.3f} % '
                  f'(x{row["ratio_to_truth"]:.3f}), lag {row["lag_rate_per_s"]:.1f} '
                  f'({100 * row["lag_rate_error"]:+.1f} %), {row["identification_wall_time_s"]:.1f} s; '
                  f'{row["pass"]}', flush=True)
    name = 'summary.json' if not args.paper_only else 'paper_summary.json'
    (args.out / name).write_text(json.dumps(summary, indent=2) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
