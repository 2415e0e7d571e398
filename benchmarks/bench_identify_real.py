# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Identification on a real record: the held-out figure over seeds, and other splits of it.

    python benchmarks/bench_identify_real.py [--record ../shared/data/real/dyke_ransim_u.csv.gz]
        [--out results/identify_real] [--seeds 0 1 2] [--splits]

For each seed: ``identify_damper --data RECORD --holdout tail:0.3 --model both`` (timed;
the worst held-out NRMSE over the seeds is the figure, min/median/max beside it). With
``--splits`` the written damper file is also fitted and scored on other parts of the same
record, as a stand-in for a record it has not seen: fit on the first 50 % and score the
last 50 %, and fit on the last 70 % and score the first 30 % (``fit_family`` / ``score``
with the same screening). Writes ``summary.json`` under ``--out``.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import time

import numpy as np

DEFAULT_RECORD = Path(__file__).resolve().parents[2] / 'shared/data/real/dyke_ransim_u.csv.gz'


def _splits(record_path: Path, seed: int) -> dict:
    from mr_damper_plant.identification.record_fit import fit_family
    from mr_damper_plant.identification.record_report import heldout_figures
    from mr_damper_plant.identification.records import clip_command, load_records
    from mr_damper_plant.identification.screening import screen
    records = [clip_command(r) for r in load_records(record_path)]
    n = records[0].time_s.size
    u_max = float(records[0].command.max())
    out = {}
    for name, fit, held in (('first50_last50', (0, 0, n // 2), (0, n // 2, n)),
                            ('last70_first30', (0, int(0.3 * n), n), (0, 0, int(0.3 * n)))):
        usable, segments = screen(records, [fit])
        params, _ = fit_family('spencer', records, [fit], 0.5, u_max, seed=seed, usable=usable)
        figures = heldout_figures(params, records, [held], 0.5, usable, segments)
        out[name] = {'nrmse_rms': figures['nrmse_rms'],
                     'with_screened': figures['with_screened']['nrmse_rms'],
                     'screened_samples': figures['screened_samples']}
        print(f'{name}: held-out NRMSE {100 * figures["nrmse_rms"]:.2f} % '
              f'(with screened: {100 * figures["with_screened"]["nrmse_rms"]:.2f} %)',
              flush=True)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--record', type=Path, default=DEFAULT_RECORD)
    parser.add_argument('--out', type=Path, default=Path('results/identify_real'))
    parser.add_argument('--seeds', type=int, nargs='+', default=[0, 1, 2])
    parser.add_argument('--splits', action='store_true')
    args = parser.parse_args(argv)
    from mr_damper_plant.identification.identify import main as identify
    args.out.mkdir(parents=True, exist_ok=True)
    runs = []
    for seed in args.seeds:
        out = args.out / f'seed{seed}' / 'damper.yaml'
        started = time.perf_counter()
        code = identify(['--data', str(args.record), '--out', str(out), '--holdout', 'tail:0.3',
                         '--model', 'both', '--seed', str(seed), '--force',
                         '--plot', str(out.parent / 'plots')])
        wall = time.perf_counter() - started
        if code != 0:
            return code
        report = json.loads(out.with_name('damper_report.json').read_text())
        runs.append({'seed': seed, 'wall_s': wall, 'model': report['model'],
                     'nrmse_rms': report['holdout']['nrmse_rms'],
                     'with_screened': report['holdout']['with_screened']['nrmse_rms'],
                     'families': {k: v['holdout']['nrmse_rms']
                                  for k, v in report['families'].items()}})
    values = np.array([r['nrmse_rms'] for r in runs])
    walls = np.array([r['wall_s'] for r in runs])
    summary = {'record': str(args.record), 'runs': runs,
               'heldout_nrmse_rms': {'worst': float(values.max()), 'min': float(values.min()),
                                     'median': float(np.median(values))},
               'wall_s': {'worst': float(walls.max()), 'min': float(walls.min()),
                          'median': float(np.median(walls))}}
    if args.splits:
        summary['splits'] = _splits(args.record, args.seeds[0])
    (args.out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    print(f'held-out NRMSE over seeds {args.seeds}: worst {100 * values.max():.2f} % (min '
          f'{100 * values.min():.2f}, median {100 * np.median(values):.2f}); wall worst '
          f'{walls.max():.1f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
