# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``identify_damper``, the command line of both identifications.

``identify_damper --data DIR --out damper.yaml [--plot DIR]`` reads every
bench CSV in DIR (:data:`~mr_damper_plant.identification.bench.BENCH_COLUMNS`; any current
levels, amplitudes and frequencies, at least three current levels), fits the
model of the paper's Eq. (1) with the current laws of its Table 2, and writes
the YAML the plant loads (:meth:`DamperParams.to_yaml`), a JSON report beside
it (``<stem>_report.json``) and, with ``--plot``, the measured-vs-model loops
of the paper's Figures 7 and 8.

Records whose command varies (one long broadband record, a switching or
random drive, a ``voltage_V`` column), ``--model spencer|both`` or
``--holdout tail:F`` go to :mod:`~mr_damper_plant.identification.record_report`
(driver lag, the modified Bouc-Wen family, held-out by time, screened
segments); constant-current condition sets with the paper's model go to
:mod:`~mr_damper_plant.identification.condition_report`. Bad input exits 2
with one line on stderr.
"""
from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Sequence

from mr_common import progress
from mr_common.outputs import check_output_dir, check_output_file
from mr_common.progress import Progress

from . import record_report
from .bench import BenchDataError
from .condition_report import run_identification
from .records import is_condition_set, load_records, parse_holdout
from ..params import ParameterError

__all__ = ['main']


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='identify_damper',
        description='Identify the Bouc-Wen MR damper (paper Eq. 1 with the current laws of '
                    'Table 2), or the modified (Spencer) Bouc-Wen model, from a directory of '
                    'bench CSV files: constant-current conditions or records with any '
                    'current_A or voltage_V history, one record file or a folder (see '
                    'mr_damper_plant.identification.record_report).')
    parser.add_argument('--data', required=True, type=Path,
                        help='directory of bench CSVs, or one record file (.csv or .csv.gz)')
    parser.add_argument('--out', required=True, type=Path, help='damper YAML to write')
    parser.add_argument('--plot', type=Path, default=None, help='directory for the PNG plots')
    parser.add_argument('--force', action='store_true',
                        help='overwrite --out, its report and the plots if they exist')
    parser.add_argument('--holdout', default='auto',
                        help='held-out check: auto (condition sets: largest amplitude; records: '
                             'tail:0.3), amplitude, frequency, none, or tail:F (fit on the first '
                             '1-F of each record, score on the rest)')
    parser.add_argument('--model', choices=('bouc_wen', 'spencer', 'both'), default=None,
                        help='model family (default: bouc_wen for constant-current condition '
                             'sets, both for records); both writes the better on held-out data')
    parser.add_argument('--burn-in', type=float, default=None, dest='burn_in',
                        help='seconds of each simulated part left unscored for the unknown '
                             'initial state (records; default 0.5)')
    parser.add_argument('--seed', type=int, default=0,
                        help='seed of the multi-start candidates (records)')
    parser.add_argument('--quick', action='store_true',
                        help='fewer starts and evaluations (previews, tests)')
    parser.add_argument('--rate-hz', type=float, default=None, dest='rate_hz',
                        help='the bench sample rate of the records (default: estimated from '
                             'time_s, rounded or jittered as exported)')
    parser.add_argument('--no-screening', action='store_false', dest='screening',
                        help='records: fit and score every sample (no segment screening)')
    parser.add_argument('--A0', type=float, default=None, dest='a0',
                        help='express the result with this A(0) (same force), e.g. 41.96')
    progress.add_argument(parser)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Command line; returns 0, or 2 with a message on stderr for unusable input."""
    args = _parser().parse_args(argv)
    try:
        mode, _ = parse_holdout(args.holdout)
        check_output_file(args.out, args.force)
        check_output_file(args.out.with_name(args.out.stem + '_report.json'), args.force)
        if args.plot is not None:
            check_output_dir(args.plot, args.force, ('fig7_identified_loops.png',
                                                     'fig8_holdout_loops.png', 'heldout_*.png'))
        records = load_records(args.data, args.rate_hz)
        with Progress('identify_damper', f'{len(records)} record(s) read', 0, 'steps',
                      enabled=not args.no_progress) as shown:
            # The paper's path for what it was built for: constant-current conditions,
            # Bouc-Wen.
            if (is_condition_set(records) and args.model in (None, 'bouc_wen')
                    and mode != 'tail' and args.burn_in is None and Path(args.data).is_dir()):
                run_identification(args.data, args.out, args.plot, args.holdout, args.quick,
                                   args.a0, progress=shown)
            else:
                if args.a0 is not None:
                    raise ValueError('--A0 applies to constant-current condition sets with '
                                     'the bouc_wen model only')
                record_report.run_record_identification(
                    args.data, args.out, args.plot, args.holdout, args.model or 'both',
                    args.quick,
                    record_report.DEFAULT_BURN_IN_S if args.burn_in is None else args.burn_in,
                    args.seed, records=records, screening=args.screening, progress=shown)
    except BenchDataError as exc:
        print(f'identify_damper: {exc}', file=sys.stderr)
        return 2
    except (ParameterError, ValueError, OSError) as exc:
        print(f'identify_damper: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
