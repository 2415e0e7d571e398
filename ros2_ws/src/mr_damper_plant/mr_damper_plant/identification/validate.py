# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``validate_damper --damper FILE --data DIR_OR_FILE --out report.json [--plot DIR]``.

Scores a damper YAML (either family) on records it was not fitted on, with
the held-out keys and plots of ``identify_damper``
(:func:`~mr_damper_plant.identification.record_report.run_validation`). Bad
input exits 2 with one line on stderr.
"""
from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Sequence

from mr_common.outputs import check_output_dir, check_output_file

from .bench import BenchDataError
from .record_report import DEFAULT_BURN_IN_S, run_validation
from ..params import load_damper, ParameterError

__all__ = ['main']


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog='validate_damper',
        description='Score a damper YAML on bench records it was not fitted on (NRMSE of RMS '
                    'force, per drive level and velocity band, screened segments, plots).')
    parser.add_argument('--damper', required=True, type=Path, help='damper YAML to check')
    parser.add_argument('--data', required=True, type=Path,
                        help='a record CSV (.csv or .csv.gz) or a folder of them')
    parser.add_argument('--out', required=True, type=Path, help='JSON report to write')
    parser.add_argument('--plot', type=Path, default=None, help='directory for the PNG plot')
    parser.add_argument('--force', action='store_true',
                        help='overwrite --out and the plot if they exist')
    parser.add_argument('--burn-in', type=float, default=DEFAULT_BURN_IN_S, dest='burn_in',
                        help='seconds at the start of each record simulated but not scored '
                             f'(unknown initial state; default {DEFAULT_BURN_IN_S:g})')
    parser.add_argument('--rate-hz', type=float, default=None, dest='rate_hz',
                        help='the bench sample rate (default: estimated from time_s)')
    parser.add_argument('--no-screening', action='store_false', dest='screening',
                        help='score every sample (no force-rail or residual-outlier screening)')
    parser.add_argument('--file-offset', action='store_false', dest='own_zero',
                        help="use the file's force_offset_N as it is (default: each record's "
                             'own load-cell zero, reported, the file-offset figure beside)')
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Command line; returns 0, or 2 with a message on stderr for unusable input."""
    args = _parser().parse_args(argv)
    try:
        check_output_file(args.out, args.force)
        if args.plot is not None:
            check_output_dir(args.plot, args.force, ('heldout_*.png',))
        damper = load_damper(args.damper)
        run_validation(damper, args.damper, args.data, args.out, args.plot, args.burn_in,
                       args.rate_hz, args.screening, own_zero=args.own_zero)
    except (BenchDataError, ParameterError, ValueError, OSError) as exc:
        print(f'validate_damper: {exc}', file=sys.stderr)
        return 2
    return 0


if __name__ == '__main__':
    sys.exit(main())
