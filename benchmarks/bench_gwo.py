"""Benchmark: the full grey wolf tuning (30 wolves x 200 iterations, 10 s roads at 1 ms) and
its speed-up over evaluating scikit-fuzzy at every step.

Prints the figures and writes them as JSON (``--out``). The scikit-fuzzy figure is measured
on a short run (one plant, ``--skfuzzy-steps`` steps of the NumPy loop with
``ControlSystemSimulation.compute()`` per step) and extrapolated to the full tuning.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import platform
import time
import warnings

import numpy as np

from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import QuarterCarParams
from mr_damper_plant.quarter_car import QuarterCar
from mr_damper_plant.roads import iso8608_road
from mr_inverse_model.runtime import load_inverse
from mr_suspension_control.laws.controllers import DEFAULT_SKYHOOK_DAMPING, passive_force_estimate
from mr_suspension_control.laws.fuzzy import build_skfuzzy_system
from mr_suspension_control.sim.fast_loop import LoopModel, evaluate
from mr_suspension_control.tuning.gwo import grey_wolf_optimize


def skfuzzy_seconds_per_plant_step(steps: int) -> float:
    """Wall time of one closed-loop step with scikit-fuzzy's compute() in the loop."""
    damper = BoucWenDamper()
    car = QuarterCar(QuarterCarParams(), damper, batch=1)
    inverse = load_inverse()
    sim = build_skfuzzy_system()
    road = iso8608_road('C', 20.0, steps * 1e-3 + 0.01, 1e-3, seed=0)
    gains = (9.82, 3.11, 1.10)
    start = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        for k in range(steps):
            m = car.measure()
            sim.input['body_velocity'] = float(np.clip(gains[0] * m.body_velocity[0], -1, 1))
            sim.input['relative_velocity'] = float(np.clip(gains[1] * m.stroke_rate[0], -1, 1))
            sim.compute()
            u = sim.output['damping_factor']
            request = (passive_force_estimate(damper, m.stroke, m.stroke_rate)
                       + gains[2] * u * DEFAULT_SKYHOOK_DAMPING * m.stroke_rate)
            current = inverse.predict(m.stroke, m.stroke_rate, request)
            car.step(current, road[k], road[k + 1])
    return (time.perf_counter() - start) / steps


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', default='results/bench_gwo.json')
    parser.add_argument('--population', type=int, default=30)
    parser.add_argument('--iterations', type=int, default=200)
    parser.add_argument('--road-seeds', type=int, default=3)
    parser.add_argument('--duration-s', type=float, default=10.0)
    parser.add_argument('--skfuzzy-steps', type=int, default=300)
    parser.add_argument('--repeats', type=int, default=1)
    args = parser.parse_args(argv)

    damper = BoucWenDamper()
    model = LoopModel(QuarterCarParams(), damper, load_inverse())
    roads = iso8608_road('C', 20.0, args.duration_s, 1e-3, seed=list(range(args.road_seeds)))
    evaluate(model, 'fuzzy', np.array([[5.0, 5.0, 5.0, DEFAULT_SKYHOOK_DAMPING]]), roads[:1, :200])

    def fitness(wolves):
        params = np.column_stack([wolves, np.full(len(wolves), DEFAULT_SKYHOOK_DAMPING)])
        return evaluate(model, 'fuzzy', params, roads, 1.0)[:, 0]

    walls = []
    for repeat in range(args.repeats):
        result = grey_wolf_optimize(fitness, [1, 1, 1], [10, 10, 10], args.population,
                                    args.iterations, seed=repeat)
        walls.append(result.wall_s)
    plant_steps = (args.population * (args.iterations + 1) * args.road_seeds
                   * int(round(args.duration_s / 1e-3)))
    per_step = skfuzzy_seconds_per_plant_step(args.skfuzzy_steps)
    skfuzzy_total = per_step * plant_steps
    figures = {
        'gwo_full_tuning_s': float(np.median(walls)),
        'gwo_full_tuning_s_spread': [float(min(walls)), float(max(walls))],
        'gwo_plant_steps': plant_steps,
        'gwo_us_per_plant_step': float(np.median(walls)) / plant_steps * 1e6,
        'skfuzzy_us_per_plant_step': per_step * 1e6,
        'skfuzzy_full_tuning_extrapolated_s': skfuzzy_total,
        'gwo_speedup_vs_skfuzzy': skfuzzy_total / float(np.median(walls)),
        'population': args.population, 'iterations': args.iterations,
        'road_seeds': args.road_seeds, 'duration_s': args.duration_s,
        'machine': {'cpu_cores': os.cpu_count(), 'platform': platform.platform(),
                    'processor': platform.processor()},
    }
    print(f"GWO full tuning ({args.population} x {args.iterations}, {args.road_seeds} roads of "
          f"{args.duration_s:.0f} s): {figures['gwo_full_tuning_s']:.1f} s "
          f"({figures['gwo_us_per_plant_step']:.2f} us per plant step)")
    print(f"scikit-fuzzy per step: {figures['skfuzzy_us_per_plant_step']:.0f} us per plant step, "
          f"full tuning extrapolated {skfuzzy_total / 3600:.1f} h, speed-up "
          f"{figures['gwo_speedup_vs_skfuzzy']:.0f}x")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(figures, indent=1))
    return figures


if __name__ == '__main__':
    main()
