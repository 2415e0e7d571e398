# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The trade-off of the tunable laws: comfort (Wk) against RMS acceleration, stroke and tyre.

``python -m mr_suspension_control.study.pareto --out results [--quick]`` evaluates every tunable
force law on a grid of its gains (:data:`DEFAULT_GRIDS`: the project's law,
:data:`.laws.RECOMMENDED` ``band_skyhook``, over c_sky, c_gnd and k_neg; the faithful and the
full-range fuzzy skyhook over K_a, K_v and K_u, their c_sky from the gains profile) over the
study's evaluation seeds of the calibrated class C road (gains profile ``paper_calibrated``:
its speed and installation ratio, the shipped Elman inverse in the loop, the NumPy reference
loop), and for each setting the mean over seeds of the paired reduction against passive on
the same seed (positive = better) of

* the unweighted RMS body acceleration (the paper's metric),
* the ISO 2631-1 Wk-weighted RMS body acceleration (what a seated occupant feels),
* the RMS suspension deflection and the RMS dynamic tyre load.

It marks the settings no other setting beats on all four at once (the Pareto front of the
grids, over all laws, and of each law's own grid: exhaustive over the grid, not a
continuous optimum) and picks the **comfort-tuned setting**: the largest Wk reduction among
the settings whose deflection and tyre load are no worse than passive (over all laws, and
per law). Writes ``OUT/pareto.json`` and ``OUT/figures/pareto.png``.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass, field, replace
import json
from pathlib import Path
import sys
import time
from typing import Any, Mapping, Sequence

import numpy as np

__all__ = ['ParetoConfig', 'OBJECTIVES', 'DEFAULT_GRIDS', 'grid_settings', 'nondominated',
           'evaluate_settings', 'pareto_study', 'main']

#: Reductions against passive (%) per setting, each to be maximised.
OBJECTIVES = ('rms_body_accel', 'wk_rms_accel', 'rms_deflection', 'rms_tire_load')


#: Gain grids of the tunable laws: every combination is run; gains a grid leaves out take
#: the gains profile's values.
DEFAULT_GRIDS: dict[str, dict[str, tuple[float, ...]]] = {
    'band_skyhook': {
        'skyhook_damping_N_s_per_m': (0.0, 1000.0, 2000.0, 3000.0, 4000.0, 6000.0, 9000.0),
        'groundhook_damping_N_s_per_m': (0.0, 500.0, 1000.0, 2000.0, 4000.0),
        'negative_stiffness_N_per_m': (0.0, 30000.0, 60000.0)},
    'fuzzy': {'k_a': (1.0, 10.0), 'k_v': (1.0, 10.0), 'k_u': (1.0, 4.0, 10.0)},
    'fuzzy_full_range': {'k_a': (1.0, 10.0), 'k_v': (1.0, 10.0), 'k_u': (1.0, 4.0, 10.0)},
}


@dataclass(frozen=True)
class ParetoConfig:
    """Grids, road and seeds of the trade-off study."""

    grids: dict[str, dict[str, tuple[float, ...]]] = field(
        default_factory=lambda: {law: dict(grid) for law, grid in DEFAULT_GRIDS.items()})
    profile: str = 'paper_calibrated'
    road: str = 'iso8608_C'
    duration_s: float = 11.0
    settle_s: float = 1.0
    dt_s: float = 1e-3
    seeds: tuple[int, ...] = tuple(range(100, 112))  #: the study's evaluation seeds

    @classmethod
    def quick(cls) -> 'ParetoConfig':
        """For a test: band_skyhook on a 2 x 2 grid, one fuzzy setting, two seeds of 2 s."""
        return cls(grids={'band_skyhook': {'skyhook_damping_N_s_per_m': (0.0, 3000.0),
                                           'groundhook_damping_N_s_per_m': (0.0, 2000.0),
                                           'negative_stiffness_N_per_m': (0.0,)},
                          'fuzzy': {'k_u': (1.0,)}},
                   duration_s=2.0, settle_s=0.5, seeds=(100, 101))


def grid_settings(grid: dict[str, tuple[float, ...]]) -> list[dict[str, float]]:
    """Every combination of a law's gain grid, as gain dictionaries."""
    import itertools
    names = list(grid)
    return [dict(zip(names, values)) for values in itertools.product(*grid.values())]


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


def evaluate_settings(settings_by_law: Mapping[str, Sequence[dict[str, float]]],
                      cfg: ParetoConfig) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """
    Run each law with each of its gain settings; return per-setting results and the context.

    Gains a setting leaves out take the gains profile's values. Each result holds the law,
    its gains, the mean figures over the seeds and the mean paired reduction against
    passive (%, run once on the same roads) of each of :data:`OBJECTIVES`.
    """
    from mr_damper_plant.damper import BoucWenDamper
    from mr_damper_plant.params import load_damper, load_quarter_car
    from mr_damper_plant.roads import make_road
    from mr_inverse_model.runtime import load_inverse

    from ..laws.gains import tuned_defaults
    from ..laws.registry import get_law, make_controller
    from ..sim.closed_loop import simulate_closed_loop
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
    for law, settings in settings_by_law.items():
        base = {g.name: profile.gain(law, g.name) for g in get_law(law).gains}
        for gains in settings:
            gains = {**base, **gains}
            figures = run(law, gains)
            out.append({'law': law, 'gains': dict(gains),
                        'figures': {k: float(v.mean()) for k, v in figures.items()},
                        'reduction_pct': {
                            k: float(np.mean(100.0 * (1.0 - figures[k] / passive[k])))
                            for k in OBJECTIVES}})
    context = {'profile': cfg.profile, 'speed_m_per_s': profile.speed_m_per_s,
               'installation_ratio': profile.installation_ratio,
               'passive': {k: float(v.mean()) for k, v in passive.items()}}
    return out, context


def _safe(result: dict[str, Any]) -> bool:
    return (result['reduction_pct']['rms_deflection'] >= 0.0
            and result['reduction_pct']['rms_tire_load'] >= 0.0)


def _mark_front(results: list[dict[str, Any]], key: str) -> dict[str, Any]:
    """
    Set ``result[key]`` (on the front of ``results``); return the front's size and picks.

    The picks: the comfort-tuned setting (largest Wk reduction with deflection and tyre
    load no worse than passive) and the largest RMS reduction.
    """
    front = nondominated(np.array([[r['reduction_pct'][k] for k in OBJECTIVES]
                                   for r in results]))
    for result, on_front in zip(results, front):
        result[key] = bool(on_front)
    safe = [r for r in results if _safe(r)]
    return {'front_size': int(front.sum()),
            'comfort_tuned': (max(safe, key=lambda r: r['reduction_pct']['wk_rms_accel'])
                              if safe else None),
            'best_rms_body_accel': max(results,
                                       key=lambda r: r['reduction_pct']['rms_body_accel'])}


def pareto_study(cfg: ParetoConfig | None = None) -> dict[str, Any]:
    """Evaluate the grids, mark the fronts and pick the comfort-tuned settings (see the module)."""
    from ..laws.registry import RECOMMENDED
    cfg = cfg or ParetoConfig()
    t0 = time.monotonic()
    results, context = evaluate_settings(
        {law: grid_settings(grid) for law, grid in cfg.grids.items()}, cfg)
    per_law = {law: {'grid': {k: list(v) for k, v in grid.items()},
                     **_mark_front([r for r in results if r['law'] == law], 'on_law_front')}
               for law, grid in cfg.grids.items()}
    overall = _mark_front(results, 'on_front')
    law = RECOMMENDED if RECOMMENDED in cfg.grids else next(iter(cfg.grids))
    return {**context, 'law': law, 'road': cfg.road, 'seeds': list(cfg.seeds),
            'duration_s': cfg.duration_s, 'settle_s': cfg.settle_s,
            'settings': results, 'objectives': list(OBJECTIVES), 'laws': per_law,
            **overall, 'wall_s': round(time.monotonic() - t0, 1)}


def _label(entry: dict[str, Any]) -> str:
    gains = ', '.join(f'{k.split("_")[0]} {v:g}' for k, v in entry['gains'].items())
    return f"{entry['law']} ({gains})"


def plot_front(study: dict[str, Any], path: Path) -> None:
    """Wk reduction against RMS reduction per setting and law; front and picks marked."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    settings = study['settings']
    fig, ax = plt.subplots(figsize=(8, 5.5))
    colours = ('tab:blue', 'tab:green', 'tab:orange', 'tab:purple')
    for law, colour in zip(study['laws'], colours):
        mine = [s for s in settings if s['law'] == law]
        x = np.array([s['reduction_pct']['rms_body_accel'] for s in mine])
        y = np.array([s['reduction_pct']['wk_rms_accel'] for s in mine])
        safe = np.array([_safe(s) for s in mine])
        ax.scatter(x[safe], y[safe], c=colour, s=18,
                   label=f'{law} (deflection and tyre load no worse)')
        ax.scatter(x[~safe], y[~safe], c=colour, marker='x', s=14, alpha=0.5,
                   label=f'{law} (deflection or tyre load worse)')
    front = [s for s in settings if s['on_front']]
    ax.scatter([s['reduction_pct']['rms_body_accel'] for s in front],
               [s['reduction_pct']['wk_rms_accel'] for s in front], s=90,
               facecolors='none', edgecolors='tab:red',
               label='Pareto front over all laws (all four objectives)')
    for name, marker in (('comfort_tuned', '*'), ('best_rms_body_accel', 'D')):
        entry = study.get(name)
        if entry:
            ax.scatter([entry['reduction_pct']['rms_body_accel']],
                       [entry['reduction_pct']['wk_rms_accel']], marker=marker, s=160,
                       c='k', label=f"{name.replace('_', ' ')}: {_label(entry)}")
    ax.axhline(0, c='k', lw=0.6)
    ax.axvline(0, c='k', lw=0.6)
    ax.set_xlabel('RMS body acceleration reduction vs passive (%)')
    ax.set_ylabel('Wk-weighted RMS reduction vs passive (%)')
    ax.set_title(f"tunable laws, {study['profile']}, {study['road']}, "
                 f"{len(study['seeds'])} seeds")
    ax.legend(fontsize=6)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='pareto', description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', type=Path, default=Path('results'))
    parser.add_argument('--quick', action='store_true',
                        help='a 2 x 2 grid and one fuzzy setting, 2 seeds of 2 s')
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
    for law, entry in study['laws'].items():
        for name in ('comfort_tuned', 'best_rms_body_accel'):
            pick = entry[name]
            if pick:
                print(f"{law} {name.replace('_', ' ')}: {pick['gains']} -> " + ', '.join(
                    f'{k} {v:+.2f} %' for k, v in pick['reduction_pct'].items()))
    if comfort:
        print(f'comfort-tuned over all laws: {_label(comfort)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
