# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Grey-wolf tuning of the modal law on the full vehicle's offline loop.

:func:`tune_modal` is the grey-wolf search (:func:`.gwo.grey_wolf_optimize`, as
``tune_gwo`` uses for the quarter car) over the modal gains the registry marks as
searchable, for the lowest mean of the heave, pitch and roll RMS accelerations relative
to passive's, penalised as ``tune_gwo --keep-passive`` does when the worst corner's RMS
deflection or tyre load exceeds 99.5 % of passive's, on
:class:`~mr_suspension_control.sim.full_vehicle_loop.FullVehicleLoop`.
``python -m mr_suspension_control.tuning.tune_modal`` runs it and prints (``--out``: writes)
the gains with the figures on held-out roads.
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path
import sys
import time
from typing import Any

import numpy as np

from .gwo import grey_wolf_optimize
from .tune_gwo import PASSIVE_MARGIN, PENALTY
from ..laws.registry import VEHICLE_LAWS
from ..sim.full_vehicle_loop import FULL_FIGURES, full_vehicle_roads, FullVehicleLoop

__all__ = ['modal_fitness', 'tune_modal', 'main']


def modal_fitness(figures: np.ndarray, passive: np.ndarray) -> np.ndarray:
    """
    Return the fitness of figures (n, 7): mean of heave, pitch, roll RMS over passive's.

    Times 1 + 20 x the excess of the worst corner's deflection and tyre load over 99.5 %
    of passive's (``tune_gwo.PASSIVE_MARGIN``, ``PENALTY``: the quarter car's rule).
    """
    ride = (figures[:, 0:3] / passive[0:3]).mean(axis=1)
    excess = np.maximum(figures[:, 4:6] / (PASSIVE_MARGIN * passive[4:6]) - 1.0,
                        0.0).sum(axis=1)
    return ride * (1.0 + PENALTY * excess)


def tune_modal(loop: FullVehicleLoop, roads: np.ndarray, settle_s: float = 1.0,
               population: int = 12, iterations: int = 20, seed: int = 0,
               progress: bool = False) -> tuple[dict[str, float], Any]:
    """GWO over the modal law's searchable gains; returns (gains dict, GWO result)."""
    law = VEHICLE_LAWS['modal_skyhook']
    searched = [g for g in law.gains if g.search is not None]
    index = [law.gain_names.index(g.name) for g in searched]
    base = law.gain_vector({g.name: g.default for g in law.gains})
    passive = loop.evaluate('passive', np.zeros((1, 3)), roads, settle_s)[0]

    def fitness(wolves: np.ndarray) -> np.ndarray:
        params = np.tile(base, (len(wolves), 1))
        params[:, index] = wolves
        return modal_fitness(loop.evaluate('modal_skyhook', params, roads, settle_s), passive)

    result = grey_wolf_optimize(fitness, [g.search[0] for g in searched],
                                [g.search[1] for g in searched], population=population,
                                iterations=iterations, seed=seed, progress=progress,
                                description='GWO modal_skyhook (full vehicle)')
    gains = {name: float(v) for name, v in zip(law.gain_names, base)}
    gains.update({g.name: float(v) for g, v in zip(searched, result.best_position)})
    return gains, result


def main(argv: list[str] | None = None) -> int:
    """Tune the modal gains; print (and with ``--out`` write) them with held-out figures."""
    parser = argparse.ArgumentParser(prog='tune_modal', description=__doc__.strip()
                                     .splitlines()[0])
    parser.add_argument('--population', type=int, default=12)
    parser.add_argument('--iterations', type=int, default=20)
    parser.add_argument('--duration', type=float, default=8.0, help='s per road')
    parser.add_argument('--speed', type=float, default=20.0)
    parser.add_argument('--tune-seeds', default='0,1')
    parser.add_argument('--test-seeds', default='100,101,102')
    parser.add_argument('--seed', type=int, default=0, help='seed of the search')
    parser.add_argument('--out', type=Path, default=None, help='write the result as JSON')
    args = parser.parse_args(argv)
    try:
        tune_seeds = [int(s) for s in args.tune_seeds.split(',') if s.strip()]
        test_seeds = [int(s) for s in args.test_seeds.split(',') if s.strip()]
    except ValueError:
        parser.error('--tune-seeds and --test-seeds take comma-separated integers')
    if args.population < 2 or args.iterations < 1 or not args.duration > 1.0:
        parser.error('--population >= 2, --iterations >= 1, --duration > 1 s')
    loop = FullVehicleLoop()
    t0 = time.monotonic()
    roads = full_vehicle_roads(loop.params, 'iso8608_C', tune_seeds, args.duration, args.speed)
    gains, result = tune_modal(loop, roads, population=args.population,
                               iterations=args.iterations, seed=args.seed)
    wall = time.monotonic() - t0
    law = VEHICLE_LAWS['modal_skyhook']
    test = full_vehicle_roads(loop.params, 'iso8608_C', test_seeds, args.duration, args.speed)
    defaults = law.gain_vector({g.name: g.default for g in law.gains})
    vectors = {'passive': np.zeros(3), 'modal_skyhook (registry defaults)': defaults,
               'modal_skyhook (tuned)': law.gain_vector(gains)}
    held_out = {}
    for name, vector in vectors.items():
        figures = loop.evaluate('passive' if name == 'passive' else 'modal_skyhook',
                                vector[None], test, 1.0)[0]
        held_out[name] = dict(zip(FULL_FIGURES, (float(f) for f in figures)))
    passive = held_out['passive']
    for entry in held_out.values():
        entry['reduction_vs_passive_percent'] = {
            k: 100.0 * (1.0 - entry[k] / passive[k]) for k in FULL_FIGURES[:6]}
    report = {'gains': gains, 'best_fitness': float(result.best_fitness),
              'search': {'population': args.population, 'iterations': args.iterations,
                         'seed': args.seed, 'tune_seeds': tune_seeds, 'road': 'iso8608_C',
                         'duration_s': args.duration, 'speed_m_per_s': args.speed,
                         'settle_s': 1.0, 'wall_s': round(wall, 1)},
              'held_out': {'seeds': test_seeds, 'figures': held_out}}
    print(json.dumps(report, indent=1))
    if args.out is not None:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(report, indent=1) + '\n')
    return 0


if __name__ == '__main__':
    sys.exit(main())
