# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``train_inverse``: train the Elman and BP inverse models with this stack's control laws.

Command::

    train_inverse --out DIR [--epochs N] [--seed S] [--duration-s T] [--recipe wide|class_c]
                  [--hidden-units H] [--sensitivity-weight W] [--class-duration-s T]
                  [--closed-loop-seeds N] [--no-progress]
    train_inverse --out DIR --evaluate-only

writes ``DIR/elman_default.{npz,json}``, ``DIR/bp_default.{npz,json}``,
``DIR/report.json`` and the figures ``DIR/fig11_current_prediction.png``,
``DIR/fig12_current_error.png`` and ``DIR/force_tracking.png``. Copying DIR
into ``mr_inverse_model``'s ``weights/`` directory ships the result. ``--evaluate-only``
trains nothing: it re-evaluates the weights in DIR (for example a copy of the
package's ``weights/``) and rewrites the figures of their report.

The training itself is :func:`mr_inverse_model.training.pipeline.run_training`; this
command lives here because it hands it what only the control package has: the force
laws that drive the law-driven runs (:func:`law_command`) and the closed-loop comparison
against an exact inverse (:func:`~mr_suspension_control.sim.inverse_cost.closed_loop_loss`).
"""
from __future__ import annotations

import argparse
from functools import partial
import json
import math
from pathlib import Path
import sys
from typing import Any, Callable, Sequence

from mr_common import progress
from mr_common.outputs import check_output_dir
from mr_common.provenance import file_sha256
from mr_damper_plant import load_damper
from mr_inverse_model.training.dataset import DEFAULT_RECIPE, RECIPES, Scenario
from mr_inverse_model.training.networks import HIDDEN_UNITS
from mr_inverse_model.training.pipeline import (CLASS_DURATION_S, run_evaluation,
                                                run_training)
from mr_inverse_model.training.train import DEFAULT_EPOCHS, DEFAULT_SENSITIVITY_WEIGHT
import numpy as np
from numpy.typing import NDArray

from ..laws.registry import get_law, make_controller
from ..sim.inverse_cost import closed_loop_loss, ClosedLoopSettings

__all__ = ['law_gains', 'law_command', 'main']


def law_gains(law: str, seed: int) -> dict[str, float]:
    """
    Gains of a law-driven run: each searchable gain drawn uniformly in its search range.

    Gains without a search range keep their defaults (the registry's); the draw is seeded
    by the run's seed.
    """
    rng = np.random.default_rng([seed, 8610])
    return {g.name: float(rng.uniform(*g.search)) if g.search else float(g.default)
            for g in get_law(law).gains}


def law_command(scenario: Scenario, damper: Any, dt_s: float
                ) -> Callable[[int, Any], NDArray[np.float64]]:
    """
    Commands of a law-driven run: the law's force request through the exact inverse.

    The :data:`~mr_inverse_model.training.dataset.LawCommand` that ``train_inverse``
    gives the inverse's data generation. The law is built from the registry with
    :func:`law_gains`; the exact inverse is the forward model's
    (:meth:`~mr_damper_plant.damper.BoucWenDamper.invert`, true hysteretic state; a Spencer
    damper's :meth:`~mr_damper_plant.spencer.SpencerDamper.invert` is quasi-static).
    """
    if not hasattr(damper, 'invert') or not get_law(scenario.law).force:
        raise ValueError(f'law-driven runs need a force law and a damper with invert, got '
                         f'{scenario.law!r} on {type(damper).__name__}')
    controller = make_controller(scenario.law, damper, scenario.installation_ratio, dt_s,
                                 **law_gains(scenario.law, scenario.seed))
    controller.reset()

    def command(k: int, m: Any) -> NDArray[np.float64]:
        request = controller.compute(m.body_velocity, m.stroke, m.stroke_rate, m.damper_force)
        return damper.invert(request, m.stroke, m.stroke_rate, m.z, dt_s)

    return command


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point ``train_inverse``."""
    parser = argparse.ArgumentParser(
        prog='train_inverse',
        description='Train the Elman and BP inverse models of the MR damper, evaluate them on '
                    'an unseen test set and write weights, figures and report.json.')
    parser.add_argument('--out', required=True, help='output directory')
    parser.add_argument('--damper', default=None, metavar='FILE',
                        help='damper file (either family) whose plant generates the data '
                             "(default: the paper's damper)")
    parser.add_argument('--force', action='store_true',
                        help='overwrite the weights and report of an earlier run in --out')
    parser.add_argument('--epochs', type=int, default=DEFAULT_EPOCHS,
                        help=f'training epochs of each network (default {DEFAULT_EPOCHS})')
    parser.add_argument('--seed', type=int, default=0, help='training seed (default 0)')
    parser.add_argument('--duration-s', type=float, default=None,
                        help="length of every data run in s (default: the recipe's; "
                             'shorter = quicker)')
    parser.add_argument('--recipe', choices=sorted(RECIPES), default=DEFAULT_RECIPE,
                        help=f'training data recipe (default {DEFAULT_RECIPE})')
    parser.add_argument('--hidden-units', type=int, default=HIDDEN_UNITS,
                        help=f'hidden units H of both 3-H-1 networks (default {HIDDEN_UNITS}, '
                             "the paper's)")
    parser.add_argument('--sensitivity-weight', type=float, default=DEFAULT_SENSITIVITY_WEIGHT,
                        help='blend in [0, 1] of the force-relative loss weight (0: the '
                             f"paper's MSE; default {DEFAULT_SENSITIVITY_WEIGHT:g})")
    parser.add_argument('--class-duration-s', type=float, default=CLASS_DURATION_S,
                        help='length of every per-class evaluation run in s '
                             f'(default {CLASS_DURATION_S:g})')
    parser.add_argument('--closed-loop-seeds', type=int, default=None,
                        help="road seeds of the closed-loop comparison (default: the study's 12)")
    parser.add_argument('--evaluate-only', action='store_true',
                        help='do not train: re-evaluate the weights already in --out (e.g. the '
                             "package's weights/) and rewrite the figures of their report")
    parser.add_argument('--threads', type=int, default=1,
                        help='torch CPU threads (default 1: the machine is shared)')
    parser.add_argument('--no-plots', action='store_true', help='skip the PNG figures')
    progress.add_argument(parser)
    args = parser.parse_args(argv)
    for name, value, low in (('--epochs', args.epochs, 1), ('--threads', args.threads, 1),
                             ('--hidden-units', args.hidden_units, 1),
                             ('--closed-loop-seeds', args.closed_loop_seeds or 1, 1)):
        if value < low:
            parser.error(f'{name} must be >= {low}, got {value}')
    for name, value in (('--duration-s', args.duration_s), ('--class-duration-s',
                                                            args.class_duration_s)):
        if value is not None and not (math.isfinite(value) and value > 0):
            parser.error(f'{name} must be a number > 0, got {value}')
    if not 0.0 <= args.sensitivity_weight <= 1.0:
        parser.error(f'--sensitivity-weight must be in [0, 1], got {args.sensitivity_weight}')
    if args.seed < 0:
        parser.error(f'--seed must be >= 0, got {args.seed}')
    loop = ClosedLoopSettings()
    if args.closed_loop_seeds is not None:
        loop = ClosedLoopSettings(seeds=loop.seeds[:1] + tuple(
            range(loop.seeds[0] + 1, loop.seeds[0] + args.closed_loop_seeds)))
    try:
        damper_params = load_damper(args.damper)
    except (ValueError, OSError) as exc:
        print(f'train_inverse: error: --damper: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2
    # The closed-loop comparison needs the exact one-step inverse: the Bouc-Wen family's.
    closed_loop = (partial(closed_loop_loss, settings=loop, damper_params=damper_params)
                   if damper_params.model == 'bouc_wen' else None)
    try:
        if not args.evaluate_only:  # (--evaluate-only rewrites the report by definition)
            check_output_dir(args.out, args.force, ('elman_default.*', 'bp_default.*',
                                                    'report.json'))
        if args.evaluate_only:
            report = run_evaluation(args.out, plots=not args.no_plots,
                                    class_duration_s=args.class_duration_s,
                                    law_command=law_command, closed_loop=closed_loop,
                                    damper_params=damper_params,
                                    progress=not args.no_progress)
        else:
            report = run_training(args.out, epochs=args.epochs, seed=args.seed,
                                  duration_s=args.duration_s, plots=not args.no_plots,
                                  progress=not args.no_progress, threads=args.threads,
                                  hidden_units=args.hidden_units,
                                  sensitivity_weight=args.sensitivity_weight,
                                  recipe_name=args.recipe,
                                  class_duration_s=args.class_duration_s,
                                  law_command=law_command, closed_loop=closed_loop,
                                  damper_params=damper_params)
    except (ValueError, OSError) as exc:
        print(f'train_inverse: error: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2
    if args.damper:  # which file the data came from, beside its family
        report['damper'].update(file=str(args.damper), sha256=file_sha256(args.damper))
        (Path(args.out) / 'report.json').write_text(json.dumps(report, indent=2) + '\n')
    print(json.dumps({
        'elman.rms_current_error_A': report['elman']['rms_current_error_A'],
        'bp.rms_current_error_A': report['bp']['rms_current_error_A'],
        'elman.sensitivity_weighted_current_error_A':
            report['elman']['sensitivity_weighted_current_error_A'],
        'elman.force_tracking_rms_N': report['elman']['force_tracking_rms_N'],
        'bp.force_tracking_rms_N': report['bp']['force_tracking_rms_N'],
        'elman.force_tracking_relative_by_class':
            report['elman']['force_tracking_relative_by_class'],
        'bp.force_tracking_relative_by_class': report['bp']['force_tracking_relative_by_class'],
        'closed_loop_loss_vs_exact_inverse_points':
            report['closed_loop_loss_vs_exact_inverse_points'],
        'bp.closed_loop_loss_vs_exact_inverse_points':
            report['bp']['closed_loop_loss_vs_exact_inverse_points'],
        'clamped_fraction': report['clamped_fraction'],
        'wall_time_s': round(report['wall_time_s']['total'], 1),
    }, indent=2))
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
