# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``tune_gwo``: grey-wolf tuning of one law's gains on the fused closed loop.

``tune_gwo --law fuzzy [--profile paper_calibrated] [--population 30] [--iterations 200]``

Tunes the gains the registry marks as searchable (:mod:`.laws`, ``Gain.search``)
for the lowest RMS body acceleration on class C roads (the paper's Eq. 12),
averaged over ``--tune-seeds``, with the vehicle speed and installation ratio
of a profile of the shipped gains file. ``--keep-passive`` adds the study's
constraint: deflection and tyre load at most 99.5 % of passive's, as a
penalty (20 x the relative excess). Gains the search does not cover keep the
profile's values. Prints the result and, with ``--out FILE``, writes a gains
file (``default_profile`` = the tuned profile) that the controller node takes
as ``gains_yaml``. A bad argument is one line on stderr and exit 2.

``--damper FILE`` (either family) tunes on that damper's plant, with the
inverse of ``--weights`` (default the shipped one, trained on the paper's
damper: give the one ``train_inverse --damper FILE`` wrote); the gains file
it writes then holds skyhook's on command at that damper's maximum.
"""
from __future__ import annotations

import argparse
from pathlib import Path
import sys
from typing import Callable, Sequence

from mr_common import progress
from mr_common.progress import Progress
from mr_damper_plant.params import load_damper, load_quarter_car, ParameterError
from mr_damper_plant.roads import make_road
from mr_damper_plant.spencer import damper_for
import numpy as np

from .gwo import grey_wolf_optimize
from ..laws.gains import DEFAULT_PROFILE, tuned_defaults, write_gains_file
from ..laws.registry import FUSED_LAWS, get_law
from ..sim.fast_loop import evaluate, LoopModel

__all__ = ['main', 'tune']

#: Deflection and tyre load allowed against passive with ``--keep-passive``.
PASSIVE_MARGIN = 0.995
#: Weight of the relative excess in the penalised fitness.
PENALTY = 20.0


def penalised(figures: np.ndarray, passive: np.ndarray | None) -> np.ndarray:
    """
    Return the RMS body acceleration, penalised.

    That is, times 1 + 20 x the excess of deflection and tyre load over 99.5 % of
    passive's (no penalty when ``passive`` is None). ``figures``: (n, 4).
    """
    if passive is None:
        return figures[:, 0]
    limit = PASSIVE_MARGIN * passive[1:3]
    excess = np.maximum(figures[:, 1:3] / limit - 1.0, 0.0).sum(axis=1)
    return figures[:, 0] * (1.0 + PENALTY * excess)


def tune(law: str, model: LoopModel, roads: np.ndarray, base_gains: dict[str, float],
         settle_s: float, population: int, iterations: int, seed: int,
         keep_passive: bool = False, progress: bool = False,
         on_iteration: Callable[[int, float], None] | None = None):
    """
    GWO over the searchable gains of ``law``; returns (gains dict, GWO result).

    ``on_iteration(done, best fitness)`` is called after each iteration.
    """
    entry = get_law(law)
    searched = [g for g in entry.gains if g.search is not None]
    if not searched:
        raise ValueError(f'law {entry.name!r} has no gain to search')
    names = [g.name for g in searched]
    base = entry.gain_vector(base_gains)
    index = [entry.gain_names.index(n) for n in names]
    passive = (evaluate(model, 'passive', np.zeros((1, 0)), roads, settle_s)[0]
               if keep_passive else None)

    def fitness(wolves: np.ndarray) -> np.ndarray:
        params = np.tile(base, (len(wolves), 1))
        params[:, index] = wolves
        return penalised(evaluate(model, entry.name, params, roads, settle_s), passive)

    lower = [g.search[0] for g in searched]
    upper = [g.search[1] for g in searched]
    result = grey_wolf_optimize(fitness, lower, upper, population=population,
                                iterations=iterations, seed=seed, progress=progress,
                                description=f'GWO {entry.name}', on_iteration=on_iteration)
    gains = dict(base_gains)
    gains.update({n: float(v) for n, v in zip(names, result.best_position)})
    return gains, result


def _seeds(text: str) -> list[int]:
    try:
        seeds = [int(s) for s in text.split(',') if s.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f'expected comma-separated integers, got {text!r}')
    if not seeds or any(s < 0 for s in seeds):
        raise argparse.ArgumentTypeError(f'expected seeds >= 0, got {text!r}')
    return seeds


def _positive(kind):
    def parse(text: str):
        try:
            value = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f'expected a number, got {text!r}')
        if not value > 0:
            raise argparse.ArgumentTypeError(f'must be > 0, got {text!r}')
        return value
    return parse


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='tune_gwo', description=__doc__.strip().splitlines()[0])
    parser.add_argument('--law', required=True, choices=[n for n in FUSED_LAWS
                                                         if get_law(n).gains],
                        help='law to tune (registry name)')
    parser.add_argument('--profile', default=None,
                        help='profile of the shipped gains file (vehicle speed, installation '
                        f'ratio, other gains); default: {DEFAULT_PROFILE}, as run_graph')
    parser.add_argument('--population', type=_positive(int), default=30)
    parser.add_argument('--iterations', type=_positive(int), default=200)
    parser.add_argument('--seed', type=int, default=0, help='seed of the optimiser')
    parser.add_argument('--tune-seeds', type=_seeds, default=[0, 1, 2],
                        help='road seeds to average over (default 0,1,2)')
    parser.add_argument('--duration', type=_positive(float), default=11.0,
                        help='simulated seconds per road (default 11)')
    parser.add_argument('--settle', type=float, default=1.0,
                        help='seconds left out at the start of each figure (default 1)')
    parser.add_argument('--keep-passive', action='store_true',
                        help='penalise deflection or tyre load above 99.5 %% of passive')
    parser.add_argument('--damper', default=None, metavar='FILE',
                        help="damper file, either family (default: the paper's damper)")
    parser.add_argument('--weights', default=None, metavar='BASE',
                        help='inverse weights for the force laws (default: the shipped ones)')
    parser.add_argument('--out', type=Path, default=None, help='write a gains file here')
    parser.add_argument('--force', action='store_true', help='overwrite --out if it exists')
    progress.add_argument(parser)
    args = parser.parse_args(argv)
    if not 0 <= args.settle < args.duration:
        parser.error(f'--settle must lie in [0, --duration), got {args.settle}')
    if args.out is not None and args.out.exists() and not args.force:
        parser.error(f'{args.out} exists; pass --force to overwrite it')
    try:
        defaults = tuned_defaults(None, args.profile or DEFAULT_PROFILE)
    except ParameterError as exc:
        parser.error(str(exc))
    law = get_law(args.law)
    speed = defaults.speed_m_per_s or 20.0
    ratio = defaults.installation_ratio or 1.0
    from dataclasses import replace

    from mr_inverse_model.runtime import load_inverse
    car = replace(load_quarter_car(), installation_ratio=ratio)
    try:
        damper = damper_for(load_damper(args.damper))
    except (ValueError, OSError) as exc:
        parser.error(f'--damper: {" ".join(str(exc).split())}')
    try:
        inverse = load_inverse(args.weights)
    except (ValueError, OSError) as exc:
        parser.error(f'--weights: {" ".join(str(exc).split())}')
    model = LoopModel(car, damper, inverse)
    roads = np.atleast_2d(make_road('iso8608_C', speed, args.duration, 1e-3, args.tune_seeds))
    print(f'tune_gwo: {law.name} on class C at {speed:g} m/s, installation ratio {ratio:g} '
          f'({defaults.source}); {args.population} wolves x {args.iterations} iterations, '
          f'road seeds {args.tune_seeds}')
    with Progress('tune_gwo', f'GWO {law.name} ({args.population} wolves)', args.iterations,
                  'iterations', enabled=not args.no_progress) as shown:
        gains, result = tune(law.name, model, roads, defaults.laws[law.name], args.settle,
                             args.population, args.iterations, args.seed, args.keep_passive,
                             on_iteration=lambda _done, best: shown.update(
                                 1, f'best {best:.5g} m/s^2'))
    print(f'  best fitness {result.best_fitness:.5f} m/s^2 after {result.iterations} '
          f'iterations ({result.wall_s:.1f} s)')
    for name, value in gains.items():
        print(f'  {law.parameter_name(name)} = {value:.6g}')
    if args.out is not None:
        profile = defaults.profile or 'tuned'
        laws = {name: dict(g) for name, g in defaults.laws.items() if get_law(name).in_node}
        laws[law.name] = gains
        if args.damper:  # on-off skyhook's "on" is the damper's largest command
            laws['skyhook'] = {'on_current_A': float(damper.current_max_A)}
        write_gains_file(args.out, {profile: {'speed_m_per_s': speed,
                                              'installation_ratio': ratio, 'laws': laws}},
                         profile, header=f'tune_gwo --law {law.name}: best fitness '
                         f'{result.best_fitness:.5f} m/s^2, seed {args.seed}')
        print(f'  wrote {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
