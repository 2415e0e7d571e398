# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The trade-off of the project's law: comfort (Wk) against RMS acceleration, stroke and tyre.

``python -m mr_suspension_control.pareto --out results [--quick]`` evaluates the project's
law (:data:`.laws.RECOMMENDED`, ``band_skyhook``) on a grid of its two gains (skyhook
damping c_sky, groundhook damping c_gnd) over the study's evaluation seeds of the
calibrated class C road (gains profile ``paper_calibrated``: its speed and installation
ratio, the shipped Elman inverse in the loop, the NumPy reference loop), and for each
setting the mean over seeds of the paired reduction against passive on the same seed
(positive = better) of

* the unweighted RMS body acceleration (the paper's metric),
* the ISO 2631-1 Wk-weighted RMS body acceleration (what a seated occupant feels),
* the RMS suspension deflection and the RMS dynamic tyre load.

It marks the settings no other setting beats on all four at once (the Pareto front of the
grid: exhaustive over the grid, not a continuous optimum) and picks the **comfort-tuned
setting**: the largest Wk reduction among the settings whose deflection and tyre load are
no worse than passive. Writes ``OUT/pareto.json`` and ``OUT/figures/pareto.png``.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, replace
import json
from pathlib import Path
import sys
import time
from typing import Any, Sequence

import numpy as np

__all__ = ['ParetoConfig', 'OBJECTIVES', 'nondominated', 'evaluate_settings', 'pareto_study',
           'main']

#: Reductions against passive (%) per setting, each to be maximised.
OBJECTIVES = ('rms_body_accel', 'wk_rms_accel', 'rms_deflection', 'rms_tire_load')


@dataclass(frozen=True)
class ParetoConfig:
    """Grid, road and seeds of the trade-off study."""

    skyhook_N_s_per_m: tuple[float, ...] = (0.0, 500.0, 1000.0, 2000.0, 3000.0, 4000.0,
                                            6000.0, 9000.0, 14000.0)
    groundhook_N_s_per_m: tuple[float, ...] = (0.0, 500.0, 1000.0, 2000.0, 4000.0)
    profile: str = 'paper_calibrated'
    road: str = 'iso8608_C'
    duration_s: float = 11.0
    settle_s: float = 1.0
    dt_s: float = 1e-3
    seeds: tuple[int, ...] = tuple(range(100, 112))  #: the study's evaluation seeds

    @classmethod
    def quick(cls) -> 'ParetoConfig':
        """For a test: a 2 x 2 grid, two seeds of 2 s."""
        return cls(skyhook_N_s_per_m=(0.0, 3000.0), groundhook_N_s_per_m=(0.0, 2000.0),
                   duration_s=2.0, settle_s=0.5, seeds=(100, 101))


def nondominated(values: np.ndarray) -> np.ndarray:
    """
    Return the mask of rows of ``values`` (n, m) that no other row dominates (maximising).

    Row j dominates row i when it is at least as good in every column and better in one.
    """
    values = np.asarray(values, dtype=float)
    keep = np.ones(len(values), dtype=bool)
    for i in range(len(values)):
        better_or_equal = np.all(values >= values[i], axis=1)
        strictly = np.any(values > values[i], axis=1)
        keep[i] = not np.any(better_or_equal & strictly)
    return keep


def _figures(result: Any, settle_s: float) -> dict[str, np.ndarray]:
    m = result.metrics(settle_s)
    return {key: np.asarray(getattr(m, key), dtype=float) for key in OBJECTIVES}


def evaluate_settings(settings: Sequence[dict[str, float]], cfg: ParetoConfig,
                      law: str | None = None) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """
    Run ``law`` with each gain setting; return per-setting results and passive's figures.

    Each result holds the gains, the mean figures over the seeds and the mean paired
    reduction against passive (%) of each of :data:`OBJECTIVES`.
    """
    from mr_damper_plant.damper import BoucWenDamper
    from mr_damper_plant.params import load_damper, load_quarter_car
    from mr_damper_plant.roads import make_road
    from mr_inverse_model.runtime import load_inverse

    from .gains import tuned_defaults
    from .laws import make_controller, RECOMMENDED
    from .simulate import simulate_closed_loop
    law = law or RECOMMENDED
    profile = tuned_defaults(None, cfg.profile)
    car = replace(load_quarter_car(), installation_ratio=profile.installation_ratio)
    damper = BoucWenDamper(load_damper())
    inverse = load_inverse()
    roads = np.stack([make_road(cfg.road, profile.speed_m_per_s, cfg.duration_s, cfg.dt_s,
                                seed=s) for s in cfg.seeds])

    def run(name: str, gains: dict[str, float]) -> dict[str, np.ndarray]:
        controller = make_controller(name, damper, car.installation_ratio, cfg.dt_s, **gains)
        return _figures(simulate_closed_loop(controller, roads, car, damper, inverse,
                                             cfg.dt_s), cfg.settle_s)

    passive = run('passive', {})
    out = []
    for gains in settings:
        figures = run(law, gains)
        out.append({'gains': dict(gains),
                    'figures': {k: float(v.mean()) for k, v in figures.items()},
                    'reduction_pct': {k: float(np.mean(100.0 * (1.0 - figures[k] / passive[k])))
                                      for k in OBJECTIVES}})
    context = {'law': law, 'profile': cfg.profile, 'speed_m_per_s': profile.speed_m_per_s,
               'installation_ratio': profile.installation_ratio,
               'passive': {k: float(v.mean()) for k, v in passive.items()}}
    return out, context


def pareto_study(cfg: ParetoConfig | None = None) -> dict[str, Any]:
    """Evaluate the grid, mark the front and pick the comfort-tuned setting (see the module)."""
    cfg = cfg or ParetoConfig()
    t0 = time.monotonic()
    settings = [{'skyhook_damping_N_s_per_m': sky, 'groundhook_damping_N_s_per_m': gnd}
                for sky in cfg.skyhook_N_s_per_m for gnd in cfg.groundhook_N_s_per_m]
    results, context = evaluate_settings(settings, cfg)
    table = np.array([[r['reduction_pct'][k] for k in OBJECTIVES] for r in results])
    front = nondominated(table)
    for result, on_front in zip(results, front):
        result['on_front'] = bool(on_front)
    safe = [i for i, r in enumerate(results)
            if r['reduction_pct']['rms_deflection'] >= 0.0
            and r['reduction_pct']['rms_tire_load'] >= 0.0]
    comfort = (max(safe, key=lambda i: results[i]['reduction_pct']['wk_rms_accel'])
               if safe else None)
    best_rms = max(range(len(results)),
                   key=lambda i: results[i]['reduction_pct']['rms_body_accel'])
    return {**context, 'road': cfg.road, 'seeds': list(cfg.seeds),
            'duration_s': cfg.duration_s, 'settle_s': cfg.settle_s,
            'settings': results, 'objectives': list(OBJECTIVES),
            'front_size': int(front.sum()),
            'comfort_tuned': None if comfort is None else results[comfort],
            'best_rms_body_accel': results[best_rms],
            'wall_s': round(time.monotonic() - t0, 1)}


def plot_front(study: dict[str, Any], path: Path) -> None:
    """Wk reduction against RMS reduction per setting; front and comfort setting marked."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    settings = study['settings']
    x = np.array([s['reduction_pct']['rms_body_accel'] for s in settings])
    y = np.array([s['reduction_pct']['wk_rms_accel'] for s in settings])
    safe = np.array([s['reduction_pct']['rms_deflection'] >= 0
                     and s['reduction_pct']['rms_tire_load'] >= 0 for s in settings])
    front = np.array([s['on_front'] for s in settings])
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.scatter(x[~safe], y[~safe], marker='x', c='0.6',
               label='deflection or tyre load worse than passive')
    ax.scatter(x[safe], y[safe], c='tab:blue', label='deflection and tyre load no worse')
    ax.scatter(x[front], y[front], s=90, facecolors='none', edgecolors='tab:red',
               label='Pareto front of the grid (all four objectives)')
    for name, marker in (('comfort_tuned', '*'), ('best_rms_body_accel', 'D')):
        entry = study.get(name)
        if entry:
            ax.scatter([entry['reduction_pct']['rms_body_accel']],
                       [entry['reduction_pct']['wk_rms_accel']], marker=marker, s=160,
                       c='k', label=f"{name.replace('_', ' ')}: c_sky "
                       f"{entry['gains']['skyhook_damping_N_s_per_m']:g}, c_gnd "
                       f"{entry['gains']['groundhook_damping_N_s_per_m']:g} N s/m")
    ax.axhline(0, c='k', lw=0.6)
    ax.axvline(0, c='k', lw=0.6)
    ax.set_xlabel('RMS body acceleration reduction vs passive (%)')
    ax.set_ylabel('Wk-weighted RMS reduction vs passive (%)')
    ax.set_title(f"{study['law']}, {study['profile']}, {study['road']}, "
                 f"{len(study['seeds'])} seeds")
    ax.legend(fontsize=7)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='pareto', description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('results'))
    parser.add_argument('--quick', action='store_true', help='a 2 x 2 grid, 2 seeds of 2 s')
    parser.add_argument('--force', action='store_true', help='overwrite OUT/pareto.json')
    args = parser.parse_args(argv)
    from mr_common.outputs import check_output_file
    try:
        check_output_file(args.out / 'pareto.json', args.force)
    except ValueError as exc:
        parser.error(' '.join(str(exc).split()))
    study = pareto_study(ParetoConfig.quick() if args.quick else ParetoConfig())
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / 'pareto.json').write_text(json.dumps(study, indent=1) + '\n')
    plot_front(study, args.out / 'figures' / 'pareto.png')
    comfort = study['comfort_tuned']
    print(f"pareto: {len(study['settings'])} settings, {study['front_size']} on the front, "
          f"{study['wall_s']:.0f} s")
    if comfort:
        print(f"comfort-tuned: {comfort['gains']} -> " + ', '.join(
            f'{k} {v:+.2f} %' for k, v in comfort['reduction_pct'].items()))
    return 0


if __name__ == '__main__':
    sys.exit(main())
