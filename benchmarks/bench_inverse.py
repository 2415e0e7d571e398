"""Benchmark: one call of the NumPy inverse-model run time (batch 1, the ROS node) and a batch
of 300 (the simulator's plant population), in microseconds per call.

Loads the shipped Elman (and BP) weights, warms up, then times ``--calls`` calls of
``predict`` ``--repeats`` times and reports the median (and the spread) per call, with the
force-band rules on (the run-time default) and off. Inputs vary from call to call along a
recorded-like trajectory so no branch is always taken. Prints the figures and writes them
as JSON to ``--out``.

``laws``: one call of each registry law's one-sample path (``compute_one``, what the
controller node runs per sample), and for the force laws that call plus the Elman's
``predict_one`` (what the controller and inverse nodes compute between a state and its
current, messaging left out), in microseconds; the goal for the project's law is <= 20 us.
"""
from __future__ import annotations

import argparse
import json
import os
from pathlib import Path
import platform
import time

import numpy as np

from mr_inverse_model.runtime import load_inverse
from mr_inverse_model.weight_files import default_weights_path

#: Goal and aim for one call (the issue): under 20 us, aim for 10 us.
GOAL_US, AIM_US = 20.0, 10.0


def _inputs(batch: int, calls: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stroke (m), rate (m/s) and request (N) of shape (calls, batch): smooth random motion."""
    rng = np.random.default_rng(seed)
    t = np.arange(calls)[:, None] * 1e-3
    phase = rng.uniform(0, 2 * np.pi, (1, batch))
    stroke = 0.008 * np.sin(2 * np.pi * 1.5 * t + phase)
    rate = 0.008 * 2 * np.pi * 1.5 * np.cos(2 * np.pi * 1.5 * t + phase)
    request = 4500.0 * rate + rng.normal(0.0, 80.0, (calls, batch))
    return stroke, rate, request


def time_calls(model, stroke: np.ndarray, rate: np.ndarray, request: np.ndarray, scalar: bool,
               repeats: int) -> list[float]:
    """Microseconds per call of ``model.predict`` over the rows of the inputs, per repeat."""
    calls = stroke.shape[0]
    if scalar:
        rows = [(float(a), float(b), float(c)) for a, b, c in zip(stroke[:, 0], rate[:, 0],
                                                                  request[:, 0])]
    else:
        rows = [(stroke[k], rate[k], request[k]) for k in range(calls)]
    predict = model.predict
    for args in rows[:min(200, calls)]:  # warm-up
        predict(*args)
    out = []
    for _ in range(repeats):
        model.reset()
        start = time.perf_counter()
        for args in rows:
            predict(*args)
        out.append((time.perf_counter() - start) / calls * 1e6)
    return out


def time_laws(calls: int, repeats: int) -> dict:
    """Microseconds per one-sample law call (and law + Elman for force laws), median."""
    from mr_damper_plant.damper import BoucWenDamper
    from mr_suspension_control.laws.registry import LAWS, NODE_LAWS, RECOMMENDED
    damper = BoucWenDamper()
    inverse = load_inverse(default_weights_path('elman'), batch=1)
    x, v, f = _inputs(1, calls)
    rows = [(0.3 * float(b), float(a), float(b)) for a, b in zip(x[:, 0], v[:, 0])]
    out: dict = {}
    for name in NODE_LAWS:  # the laws a controller node runs
        entry = LAWS[name]
        law = entry.make(damper, 1.0, 1e-3)
        compute = law.compute_one
        predict = inverse.predict_one
        for args in rows[:200]:
            compute(*args)
        law_us, both_us = [], []
        for _ in range(repeats):
            start = time.perf_counter()
            for args in rows:
                compute(*args)
            law_us.append((time.perf_counter() - start) / calls * 1e6)
            if entry.force:
                inverse.reset()
                start = time.perf_counter()
                for v_s, stroke, rate in rows:
                    predict(stroke, rate, compute(v_s, stroke, rate))
                both_us.append((time.perf_counter() - start) / calls * 1e6)
        out[name] = {'law_call_us': float(np.median(law_us)),
                     'law_plus_inverse_us': float(np.median(both_us)) if both_us else None}
    out['recommended'] = RECOMMENDED
    rec = out[RECOMMENDED]
    out['recommended_meets_20us'] = (rec['law_plus_inverse_us'] or rec['law_call_us']) <= GOAL_US
    return out


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--out', default='results/bench_inverse.json')
    parser.add_argument('--calls', type=int, default=20000, help='calls per repeat (batch 1)')
    parser.add_argument('--batch-calls', type=int, default=3000,
                        help='calls per repeat (batch 300)')
    parser.add_argument('--repeats', type=int, default=7)
    parser.add_argument('--batch', type=int, default=300)
    args = parser.parse_args(argv)

    figures: dict = {'cases': {}, 'goal_us_one_call': GOAL_US, 'aim_us_one_call': AIM_US}
    for architecture in ('elman', 'bp'):
        path = default_weights_path(architecture)
        for band in (True, False):
            tag = f"{architecture}_{'band' if band else 'noband'}"
            one = load_inverse(path, batch=1, enforce_force_band=band)
            x, v, f = _inputs(1, args.calls)
            scalar = time_calls(one, x, v, f, scalar=True, repeats=args.repeats)
            array = time_calls(one, x, v, f, scalar=False, repeats=args.repeats)
            many = load_inverse(path, batch=args.batch, enforce_force_band=band)
            xb, vb, fb = _inputs(args.batch, args.batch_calls)
            batch = time_calls(many, xb, vb, fb, scalar=False, repeats=args.repeats)
            figures['cases'][tag] = {
                'one_call_float_args_us': float(np.median(scalar)),
                'one_call_float_args_us_spread': [float(min(scalar)), float(max(scalar))],
                'one_call_array_args_us': float(np.median(array)),
                'one_call_array_args_us_spread': [float(min(array)), float(max(array))],
                f'batch_{args.batch}_call_us': float(np.median(batch)),
                f'batch_{args.batch}_call_us_spread': [float(min(batch)), float(max(batch))],
                f'batch_{args.batch}_us_per_row': float(np.median(batch)) / args.batch,
            }
    figures['laws'] = time_laws(args.calls, args.repeats)
    headline = figures['cases']['elman_band']
    figures['elman_one_call_us'] = headline['one_call_array_args_us']
    figures[f'elman_batch_{args.batch}_call_us'] = headline[f'batch_{args.batch}_call_us']
    figures['meets_goal'] = figures['elman_one_call_us'] < GOAL_US
    figures['meets_aim'] = figures['elman_one_call_us'] < AIM_US
    figures['settings'] = {'calls': args.calls, 'batch_calls': args.batch_calls,
                           'repeats': args.repeats, 'batch': args.batch,
                           'statistic': 'median over repeats of the mean per call'}
    figures['machine'] = {'cpu_cores': os.cpu_count(), 'platform': platform.platform(),
                          'processor': platform.processor(), 'numpy': np.__version__,
                          'load_average_1min': os.getloadavg()[0]}
    for tag, case in figures['cases'].items():
        print(f"{tag:13s} one call: {case['one_call_array_args_us']:6.2f} us (array args), "
              f"{case['one_call_float_args_us']:6.2f} us (float args); batch of {args.batch}: "
              f"{case[f'batch_{args.batch}_call_us']:7.2f} us per call "
              f"({case[f'batch_{args.batch}_us_per_row'] * 1e3:.0f} ns per row)")
    for name, case in figures['laws'].items():
        if isinstance(case, dict):
            both = case['law_plus_inverse_us']
            print(f"law {name:18s} {case['law_call_us']:6.2f} us"
                  + (f", with the Elman {both:6.2f} us" if both is not None else ''))
    print(f"Elman, force band on: one call {figures['elman_one_call_us']:.2f} us "
          f"(goal < {GOAL_US:g} us: {'met' if figures['meets_goal'] else 'MISSED'}, "
          f"aim < {AIM_US:g} us: {'met' if figures['meets_aim'] else 'missed'})")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(figures, indent=1) + '\n')
    return figures


if __name__ == '__main__':
    main()
