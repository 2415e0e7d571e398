"""The study: the paper's Tables 4 and 5 reproduced, explained and beaten (``run_study``).

For each profile (``as_printed``: the paper's damper at installation ratio 1;
``paper_calibrated``: installation ratio and speed fitted so that passive
matches the paper's Table 4 passive row) and each road (``iso8608_C``,
``pothole``) it evaluates passive, on-off skyhook, the fuzzy skyhook at the
paper's gains and at gains tuned here by the grey wolf optimiser, a clipped
optimal semi-active reference, and our own law, on the same road seeds, and
writes ``study.json``, ``report.md`` and PNG figures.

The optimiser and the profile fit use the compiled loop of :mod:`.fast_loop`;
the tables come from the NumPy reference loop of :mod:`.simulate` (with time
histories, Wk weighting and VDV), and the study records how far the two differ.
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from scipy import optimize

from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import QuarterCarParams, load_damper, load_quarter_car
from mr_damper_plant.roads import make_road

from .controllers import DEFAULT_SKYHOOK_DAMPING, PAPER_GAINS, passive_force_estimate
from .fast_loop import LoopModel, evaluate
from .gains import default_gains_path, write_gains_file
from .gwo import grey_wolf_optimize
from .laws import ALIASES, LAWS, RECOMMENDED, make_controller
from .simulate import NumericalInverse, simulate_closed_loop

__all__ = ['PAPER_TABLES', 'StudyConfig', 'run_study', 'main']

#: The paper's Table 4 (class C) and Table 5 (pothole): RMS accel (m/s^2), deflection (m),
#: dynamic tyre load (N) for passive, traditional skyhook and GWO fuzzy skyhook.
PAPER_TABLES = {
    'iso8608_C': {'passive': (1.3816, 0.0111, 751.1950), 'skyhook': (1.3241, 0.0091, 713.3522),
                  'fuzzy_gwo': (1.1846, 0.0090, 705.3631)},
    'pothole': {'passive': (1.3388, 0.0110, 737.9775), 'skyhook': (1.2352, 0.0092, 695.6184),
                'fuzzy_gwo': (1.0356, 0.0093, 680.7965)},
}
ROADS = ('iso8608_C', 'pothole')
CONTROLLERS = ('passive', 'skyhook', 'fuzzy_paper_gains', 'fuzzy_gwo', 'clipped_optimal',
               'band_skyhook')
METRICS = ('rms_body_accel', 'rms_deflection', 'rms_tire_load', 'wk_rms_accel', 'vdv')


def _search_bounds(law: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """GWO bounds (lower, upper) of a law's tuned gains, from the registry."""
    ranges = [g.search for g in LAWS[law].gains if g.search is not None]
    return tuple(r[0] for r in ranges), tuple(r[1] for r in ranges)


FUZZY_BOUNDS = _search_bounds('fuzzy')
BAND_SKYHOOK_BOUNDS = _search_bounds('band_skyhook')
CLIPPED_DAMPING_GRID = (2000.0, 4000.0, 6000.0, 9000.0, 13000.0)


@dataclass(frozen=True)
class StudyConfig:
    """What the study runs; ``quick()`` is the reduced version for tests."""

    duration_s: float = 11.0
    settle_s: float = 1.0
    dt_s: float = 1e-3
    eval_seeds: tuple[int, ...] = tuple(range(100, 112))
    tune_seeds: tuple[int, ...] = (0, 1, 2)
    gwo_population: int = 30
    gwo_iterations: int = 200
    gwo_seed: int = 0
    skyhook_on_current_A: float = 1.0
    fit_speed_bounds: tuple[float, float] = (5.0, 40.0)
    fit_ratio_bounds: tuple[float, float] = (0.3, 1.0)
    quick: bool = False

    @classmethod
    def quick_config(cls) -> 'StudyConfig':
        return cls(duration_s=4.0, settle_s=1.0, eval_seeds=(100, 101, 102), tune_seeds=(0,),
                   gwo_population=8, gwo_iterations=6, quick=True)


def _roads(name: str, speed: float, seeds: Sequence[int], cfg: StudyConfig) -> np.ndarray:
    return np.atleast_2d(make_road(name, speed, cfg.duration_s, cfg.dt_s, list(seeds)))


def _model(car: QuarterCarParams, damper: BoucWenDamper, inverse, cfg: StudyConfig) -> LoopModel:
    return LoopModel(car, damper, inverse, dt_s=cfg.dt_s)


def fit_profile(damper: BoucWenDamper, base_car: QuarterCarParams, inverse, cfg: StudyConfig,
                fit_ratio: bool) -> tuple[float, float, dict[str, Any]]:
    """Speed (and installation ratio) whose passive figures best match Table 4's passive row.

    Least squares on the log ratios of the three RMS figures to the paper's,
    over the tuning road seeds (class C). Returns (speed, ratio, details).
    """
    target = np.log(np.array(PAPER_TABLES['iso8608_C']['passive']))

    def residual(theta: np.ndarray) -> np.ndarray:
        speed = theta[0]
        ratio = theta[1] if fit_ratio else base_car.installation_ratio
        car = replace(base_car, installation_ratio=ratio)
        roads = _roads('iso8608_C', speed, cfg.tune_seeds, cfg)
        figures = evaluate(_model(car, damper, inverse, cfg), 'passive', np.zeros((1, 0)),
                           roads, cfg.settle_s)[0, :3]
        return np.log(figures) - target

    lo, hi = cfg.fit_speed_bounds
    if fit_ratio:
        starts = [(16.0, 0.6), (25.0, 0.8), (10.0, 0.45)]
        bounds = ([lo, cfg.fit_ratio_bounds[0]], [hi, cfg.fit_ratio_bounds[1]])
    else:
        starts = [(15.0,), (25.0,)]
        bounds = ([lo], [hi])
    best = None
    for start in starts:
        res = optimize.least_squares(residual, start, bounds=bounds, diff_step=1e-3,
                                     max_nfev=40 if not cfg.quick else 8)
        if best is None or res.cost < best.cost:
            best = res
    speed = float(best.x[0])
    ratio = float(best.x[1]) if fit_ratio else base_car.installation_ratio
    relative_error = (np.exp(best.fun) - 1.0).tolist()
    return speed, ratio, {'relative_error_vs_paper_passive': dict(zip(
        ('rms_body_accel', 'rms_deflection', 'rms_tire_load'), relative_error)),
        'fitted': ['speed_m_per_s'] + (['installation_ratio'] if fit_ratio else [])}


def tune_fuzzy(model: LoopModel, roads: np.ndarray, cfg: StudyConfig, progress: bool):
    """GWO on k_a, k_v, k_u in [1, 10] for the lowest RMS body acceleration (Eq. 12)."""
    def fitness(wolves: np.ndarray) -> np.ndarray:
        params = np.column_stack([wolves, np.full(len(wolves), DEFAULT_SKYHOOK_DAMPING)])
        return evaluate(model, 'fuzzy', params, roads, cfg.settle_s)[:, 0]
    return grey_wolf_optimize(fitness, *FUZZY_BOUNDS, population=cfg.gwo_population,
                              iterations=cfg.gwo_iterations, seed=cfg.gwo_seed,
                              progress=progress, description='GWO fuzzy')


def tune_band_skyhook(model: LoopModel, roads: np.ndarray, passive: np.ndarray, cfg: StudyConfig,
              progress: bool):
    """GWO on band_skyhook's sky/groundhook dampings: lowest RMS acceleration with deflection and
    tyre load held at or below 99.5 % of passive (a penalty outside)."""
    limit = 0.995 * passive[1:3]

    def fitness(wolves: np.ndarray) -> np.ndarray:
        figures = evaluate(model, 'band_skyhook', wolves, roads, cfg.settle_s)
        excess = np.maximum(figures[:, 1:3] / limit - 1.0, 0.0).sum(axis=1)
        return figures[:, 0] * (1.0 + 20.0 * excess)
    return grey_wolf_optimize(fitness, *BAND_SKYHOOK_BOUNDS, population=cfg.gwo_population,
                              iterations=cfg.gwo_iterations, seed=cfg.gwo_seed + 1,
                              progress=progress, description='GWO band_skyhook')


def tune_clipped(damper: BoucWenDamper, car: QuarterCarParams, roads: np.ndarray,
                 cfg: StudyConfig) -> float:
    """Skyhook damping of the clipped-optimal reference: best of a grid (NumPy loop)."""
    grid = CLIPPED_DAMPING_GRID if not cfg.quick else CLIPPED_DAMPING_GRID[1:3]
    scores = []
    for c_sky in grid:
        controller = make_controller('clipped_optimal', damper, car.installation_ratio,
                                     cfg.dt_s, skyhook_damping_N_s_per_m=c_sky)
        result = simulate_closed_loop(controller, roads, car, damper, dt_s=cfg.dt_s)
        scores.append(float(np.mean(result.metrics(cfg.settle_s).rms_body_accel)))
    return float(grid[int(np.argmin(scores))])


def _summaries(result, cfg: StudyConfig) -> dict[str, np.ndarray]:
    m = result.metrics(cfg.settle_s)
    return {name: np.asarray(getattr(m, name)) for name in METRICS}


def _cell(per_seed: dict[str, np.ndarray], passive: dict[str, np.ndarray]) -> dict[str, Any]:
    cell: dict[str, Any] = {name: float(np.mean(v)) for name, v in per_seed.items()}
    reduction, spread = {}, {}
    for name, values in per_seed.items():
        paired = 100.0 * (1.0 - values / passive[name])
        reduction[name] = float(np.mean(paired))
        spread[name] = {'std': float(np.std(paired, ddof=1)) if paired.size > 1 else 0.0,
                        'min': float(np.min(paired)), 'max': float(np.max(paired))}
    cell['reduction_pct'] = reduction
    cell['reduction_spread_pct'] = spread
    cell['per_seed'] = {name: v.tolist() for name, v in per_seed.items()}
    return cell


def run_profile(name: str, damper: BoucWenDamper, base_car: QuarterCarParams, inverse,
                cfg: StudyConfig, progress: bool, log) -> tuple[dict[str, Any], dict]:
    """Fit, tune and evaluate one profile; returns its JSON entry and the runs for figures."""
    t0 = time.perf_counter()
    speed, ratio, fit = fit_profile(damper, base_car, inverse, cfg,
                                    fit_ratio=(name == 'paper_calibrated'))
    car = replace(base_car, installation_ratio=ratio)
    log(f'[{name}] speed {speed:.2f} m/s, installation ratio {ratio:.3f}; passive vs paper: '
        + ', '.join(f'{k} {100 * v:+.1f} %' for k, v in
                    fit['relative_error_vs_paper_passive'].items()))
    model = _model(car, damper, inverse, cfg)
    tune_roads = _roads('iso8608_C', speed, cfg.tune_seeds, cfg)
    gwo = tune_fuzzy(model, tune_roads, cfg, progress)
    k_a, k_v, k_u = (float(v) for v in gwo.best_position)
    log(f'[{name}] GWO fuzzy: k_a {k_a:.3f} k_v {k_v:.3f} k_u {k_u:.3f}, fitness '
        f'{gwo.best_fitness:.4f} m/s^2 ({gwo.wall_s:.1f} s)')
    passive_tune = evaluate(model, 'passive', np.zeros((1, 0)), tune_roads, cfg.settle_s)[0]
    ours = tune_band_skyhook(model, tune_roads, passive_tune, cfg, progress)
    c_sky_ours, c_gnd_ours = (float(v) for v in ours.best_position)
    log(f'[{name}] GWO band_skyhook: c_sky {c_sky_ours:.0f} c_gnd {c_gnd_ours:.0f} N s/m '
        f'({ours.wall_s:.1f} s)')
    c_clip = tune_clipped(damper, car, tune_roads, cfg)
    gains = {
        'passive': {},
        'skyhook': {'on_current_A': cfg.skyhook_on_current_A},
        'fuzzy_paper_gains': dict(zip(('k_a', 'k_v', 'k_u'), PAPER_GAINS)),
        'fuzzy_gwo': {'k_a': k_a, 'k_v': k_v, 'k_u': k_u},
        'clipped_optimal': {'skyhook_damping_N_s_per_m': c_clip},
        'band_skyhook': {'skyhook_damping_N_s_per_m': c_sky_ours,
                         'groundhook_damping_N_s_per_m': c_gnd_ours},
    }
    law_of = {'fuzzy_paper_gains': 'fuzzy', 'fuzzy_gwo': 'fuzzy'}
    roads_out: dict[str, Any] = {}
    runs: dict[str, dict[str, Any]] = {}
    checks: dict[str, float] = {}
    for road in ROADS:
        eval_roads = _roads(road, speed, cfg.eval_seeds, cfg)
        per_controller, road_runs = {}, {}
        for controller_name in CONTROLLERS:
            controller = make_controller(law_of.get(controller_name, controller_name), damper,
                                         ratio, cfg.dt_s, **gains[controller_name])
            inv = inverse if controller.output == 'force' else None
            if controller_name == 'clipped_optimal':
                inv = NumericalInverse(damper, cfg.dt_s)
            result = simulate_closed_loop(controller, eval_roads, car, damper, inv, cfg.dt_s)
            per_controller[controller_name] = _summaries(result, cfg)
            road_runs[controller_name] = result
        passive = per_controller['passive']
        roads_out[road] = {c: _cell(per_controller[c], passive) for c in CONTROLLERS}
        for alias, law in ALIASES.items():  # existing consumers read the old key
            roads_out[road][alias] = roads_out[road][law]
        roads_out[road]['headline'] = RECOMMENDED
        # The compiled loop the optimiser used must agree with the reference loop.
        fast = evaluate(model, 'fuzzy', np.array([[k_a, k_v, k_u, DEFAULT_SKYHOOK_DAMPING]]),
                        eval_roads, cfg.settle_s)[0, 0]
        checks[road] = float(abs(fast / roads_out[road]['fuzzy_gwo']['rms_body_accel'] - 1.0))
        runs[road] = road_runs
        log(f'[{name}] {road}: ' + ', '.join(
            f'{c} {roads_out[road][c]["rms_body_accel"]:.4f} '
            f'({roads_out[road][c]["reduction_pct"]["rms_body_accel"]:+.1f} %)'
            for c in CONTROLLERS))
    diagnostics = fuzzy_diagnostics(damper, runs['iso8608_C']['fuzzy_paper_gains'],
                                    runs['iso8608_C']['fuzzy_gwo'])
    entry = {
        'speed_m_per_s': speed,
        'installation_ratio': ratio,
        'fit': fit,
        'gwo': {'k_a': k_a, 'k_v': k_v, 'k_u': k_u, 'history': gwo.history.tolist(),
                'wall_s': gwo.wall_s, 'population': gwo.population,
                'iterations': gwo.iterations, 'seed': gwo.seed,
                'tuning_road_seeds': list(cfg.tune_seeds), 'fitness': gwo.best_fitness},
        'band_skyhook_tuning': {'skyhook_damping_N_s_per_m': c_sky_ours,
                                'groundhook_damping_N_s_per_m': c_gnd_ours,
                                'history': ours.history.tolist(), 'wall_s': ours.wall_s},
        'gains': gains,
        'roads': roads_out,
        'fast_loop_relative_difference': checks,
        'fuzzy_diagnostics': diagnostics,
        'wall_s': time.perf_counter() - t0,
    }
    return entry, {'runs': runs, 'gwo': gwo, 'band_skyhook': ours, 'gains': gains}


def fuzzy_diagnostics(damper: BoucWenDamper, *results) -> dict[str, Any]:
    """Why the fuzzy law cannot do what the paper reports, measured on its own runs.

    The fraction of samples where the law asks for more than 0 A would give
    while the skyhook rule says 'off' (V_s V_rel < 0), and where its request
    lies beyond the damper's force at I_max.
    """
    out = {}
    for label, result in zip(('paper_gains', 'gwo_gains'), results):
        request = result.force_request
        rate = result.stroke_rate
        base = passive_force_estimate(damper, result.stroke, rate)
        top = damper.quasi_static_force(True, result.stroke, rate, rate_scale_m_per_s=0.0)
        off = result.body_velocity * rate < 0
        out[label] = {
            'fraction_off_quadrant_with_extra_damping': float(
                np.mean(off & (np.abs(request) > np.abs(base) + 1.0))),
            'fraction_requests_beyond_I_max_force': float(np.mean(np.abs(request) > np.abs(top))),
            'mean_current_A': float(np.mean(result.current)),
        }
    return out


def run_study(out_dir: str | Path = 'results', cfg: StudyConfig | None = None,
              progress: bool = True, write_gains: bool | None = None, log=print
              ) -> dict[str, Any]:
    """Run the whole study and write ``study.json``, ``report.md`` and figures to ``out_dir``."""
    from mr_inverse_model.runtime import load_inverse

    cfg = StudyConfig() if cfg is None else cfg
    out = Path(out_dir)
    (out / 'figures').mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    damper = BoucWenDamper(load_damper())
    base_car = load_quarter_car()
    inverse = load_inverse()
    study: dict[str, Any] = {'config': asdict(cfg), 'profiles': {}, 'paper': PAPER_TABLES}
    extras = {}
    for profile in ('as_printed', 'paper_calibrated'):
        entry, extra = run_profile(profile, damper, base_car, inverse, cfg, progress, log)
        study['profiles'][profile] = entry
        extras[profile] = extra
    study['wall_s'] = time.perf_counter() - t0
    (out / 'study.json').write_text(json.dumps(study, indent=1))
    from .report import write_figures, write_report
    figures = write_figures(out / 'figures', study, extras)
    write_report(out / 'report.md', study, figures)
    if write_gains if write_gains is not None else not cfg.quick:
        write_tuned_gains(default_gains_path(), study)
    log(f'study written to {out}/ in {study["wall_s"]:.0f} s')
    return study


def write_tuned_gains(path: Path, study: dict[str, Any]) -> None:
    """Ship the tuned gains of each profile for the nodes and the demo."""
    profiles = {}
    for name, entry in study['profiles'].items():
        g = entry['gains']
        profiles[name] = {
            'speed_m_per_s': round(entry['speed_m_per_s'], 4),
            'installation_ratio': round(entry['installation_ratio'], 4),
            'laws': {
                'passive': {},
                'skyhook': dict(g['skyhook']),
                'fuzzy': {**{k: round(v, 4) for k, v in g['fuzzy_gwo'].items()},
                          'skyhook_damping_N_s_per_m': DEFAULT_SKYHOOK_DAMPING},
                'band_skyhook': {k: round(v, 2) for k, v in g['band_skyhook'].items()},
            },
        }
    write_gains_file(path, profiles, 'as_printed',
                     header='Gains tuned by `make study` (grey wolf optimiser, '
                            'RMS body acceleration on class C roads).\n'
                            'as_printed: the paper\'s damper and vehicle as printed; '
                            'paper_calibrated: installation ratio and speed fitted to Table 4.')


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='run_study', description=__doc__.splitlines()[0])
    parser.add_argument('--out', default='results', help='output directory (default results/)')
    parser.add_argument('--quick', action='store_true',
                        help='reduced study (short roads, tiny GWO) for tests, under 2 minutes')
    parser.add_argument('--no-progress', action='store_true', help='no progress bars')
    parser.add_argument('--no-write-gains', action='store_true',
                        help='do not update config/tuned_gains.yaml')
    args = parser.parse_args(argv)
    cfg = StudyConfig.quick_config() if args.quick else StudyConfig()
    run_study(args.out, cfg, progress=not args.no_progress and sys.stderr.isatty(),
              write_gains=False if (args.no_write_gains or args.quick) else None)
    return 0


if __name__ == '__main__':
    sys.exit(main())
