# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The study's cells: each an independent, deterministic piece of work the pipeline submits.

Profile and pothole fits, GWO runs, the clipped-skyhook and MPC tuning, and the
evaluation cells (each law, the causal MPC, the clairvoyant trajectory) on the evaluation
seeds. Each takes what earlier cells returned and a :class:`~.config.StudyConfig`, so
Dask can run them on any worker (:mod:`.pipeline`).
"""
from __future__ import annotations

from dataclasses import asdict, replace
from functools import lru_cache
import time
from typing import Any, Sequence

from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.metrics import ride_metrics
from mr_damper_plant.params import load_damper, load_quarter_car
from mr_damper_plant.roads import make_road, pothole_road, PotholeShape
import numpy as np
from scipy import optimize

from .config import (CLIPPED_DAMPING_GRID, FUZZY_BOUNDS, METRICS, MPC_GRID, OURS_BOUNDS,
                     OURS_GAINS, PAPER_TABLES, Plant, POTHOLE_FIT_BOUNDS, POTHOLE_START_S,
                     StudyConfig)
from ..laws.controllers import DEFAULT_SKYHOOK_DAMPING, PAPER_GAINS, passive_force_estimate
from ..laws.fuzzy import default_surface, full_range_surface
from ..laws.registry import make_controller
from ..sim.closed_loop import NumericalInverse, simulate_closed_loop
from ..sim.fast_loop import evaluate, LoopModel
from ..sim.references import (clairvoyant_currents, ExactLoopModel, MpcSettings, run_mpc,
                              with_c0_scale)
from ..tuning.gwo import grey_wolf_optimize

__all__ = ['fit_profile_cell', 'fit_pothole_cell', 'gwo_cell', 'clipped_cell', 'mpc_tune_cell',
           'eval_cell', 'mpc_eval_cell', 'clairvoyant_cell', 'gains_cell', 'loop_model',
           'study_roads', 'run_metrics', 'reduction_cell',
           'headline_fitness']


@lru_cache(maxsize=1)
def shipped_elman():
    from mr_inverse_model.runtime import load_inverse
    return load_inverse()


def loop_model(plant: Plant, cfg: StudyConfig, full_range: bool = False):
    surface = full_range_surface() if full_range else default_surface()
    if plant.exact_inverse:
        return ExactLoopModel(plant.car, plant.damper, cfg.dt_s, surface)
    return LoopModel(plant.car, plant.damper, shipped_elman(), dt_s=cfg.dt_s,
                     surface=surface)


def plant_inverse(plant: Plant, cfg: StudyConfig):
    return NumericalInverse(plant.damper, cfg.dt_s) if plant.exact_inverse else shipped_elman()


def study_roads(name: str, speed: float, seeds: Sequence[int], cfg: StudyConfig,
                pothole: dict[str, float] | None = None) -> np.ndarray:
    if name == 'pothole':
        if pothole is None:
            raise ValueError('the fitted pothole road needs its fit')
        shape = PotholeShape(pothole['depth_m'], pothole['length_m'], POTHOLE_START_S)
        return np.atleast_2d(pothole_road(speed, cfg.duration_s, cfg.dt_s, list(seeds), shape,
                                          'C', pothole['base_scale']))
    if name == 'pothole_class_c':
        name = 'pothole'
    return np.atleast_2d(make_road(name, speed, cfg.duration_s, cfg.dt_s, list(seeds)))


# --------------------------------------------------------------------------- cells
def fit_profile_cell(name: str, cfg: StudyConfig) -> dict[str, Any]:
    """
    Speed and the profile's installation unknown whose passive best matches Table 4.

    Least squares on the log ratios of the three RMS figures to the paper's
    passive row, over the tuning road seeds (class C). ``as_printed`` fits the
    speed only; ``paper_calibrated`` the speed and installation ratio;
    ``paper_calibrated_c0`` the speed and a scale of c0(I) at ratio 1.
    """
    base_car = load_quarter_car()
    base_damper = BoucWenDamper(load_damper())
    target = np.log(np.array(PAPER_TABLES['iso8608_C']['passive']))
    lo, hi = cfg.fit_speed_bounds
    second = {'paper_calibrated': 'installation_ratio',
              'paper_calibrated_c0': 'c0_scale'}.get(name)

    def plant_of(theta) -> Plant:
        ratio, scale = base_car.installation_ratio, 1.0
        if second == 'installation_ratio':
            ratio = float(theta[1])
        elif second == 'c0_scale':
            scale = float(theta[1])
        damper = with_c0_scale(base_damper, scale) if scale != 1.0 else base_damper
        return Plant(float(theta[0]), replace(base_car, installation_ratio=ratio),
                     damper.params, scale)

    def residual(theta: np.ndarray) -> np.ndarray:
        plant = plant_of(theta)
        model = LoopModel(plant.car, plant.damper, shipped_elman(), dt_s=cfg.dt_s)
        roads = study_roads('iso8608_C', plant.speed_m_per_s, cfg.tune_seeds, cfg)
        figures = evaluate(model, 'passive', np.zeros((1, 0)), roads, cfg.settle_s)[0, :3]
        return np.log(figures) - target

    if second == 'installation_ratio':
        starts = [(16.0, 0.6), (25.0, 0.8), (10.0, 0.45)]
        bounds = ([lo, cfg.fit_ratio_bounds[0]], [hi, cfg.fit_ratio_bounds[1]])
    elif second == 'c0_scale':
        starts = [(16.0, 0.4), (25.0, 0.7), (10.0, 0.25)]
        bounds = ([lo, cfg.fit_c0_scale_bounds[0]], [hi, cfg.fit_c0_scale_bounds[1]])
    else:
        starts = [(15.0,), (25.0,)]
        bounds = ([lo], [hi])
    best = None
    for start in starts:
        res = optimize.least_squares(residual, start, bounds=bounds, diff_step=1e-3,
                                     max_nfev=cfg.fit_max_nfev)
        if best is None or res.cost < best.cost:
            best = res
    plant = plant_of(best.x)
    relative_error = (np.exp(best.fun) - 1.0).tolist()
    return {'plant': plant, 'fit': {
        'relative_error_vs_paper_passive': dict(zip(
            ('rms_body_accel', 'rms_deflection', 'rms_tire_load'), relative_error)),
        'fitted': ['speed_m_per_s'] + ([second] if second else [])}}


def fit_pothole_cell(fitted: dict[str, Any], cfg: StudyConfig) -> dict[str, Any]:
    """
    Fit the base roughness scale, pothole depth and length whose passive best matches Table 5.

    The pothole is a (1 - cos) dip entered at 2 s on a class C road whose
    heights are scaled by ``base_scale`` (G_d(n0) x base_scale^2); least
    squares on the log ratios of the three passive RMS figures, tuning seeds.
    """
    plant: Plant = fitted['plant']
    target = np.log(np.array(PAPER_TABLES['pothole']['passive']))
    model = LoopModel(plant.car, plant.damper, shipped_elman(), dt_s=cfg.dt_s)

    def residual(theta):
        spec = dict(zip(('base_scale', 'depth_m', 'length_m'), (float(v) for v in theta)))
        roads = study_roads('pothole', plant.speed_m_per_s, cfg.tune_seeds, cfg, spec)
        figures = evaluate(model, 'passive', np.zeros((1, 0)), roads, cfg.settle_s)[0, :3]
        return np.log(figures) - target

    best = None
    for start in ((0.8, 0.03, 0.6), (0.6, 0.08, 1.5), (0.9, 0.01, 0.3)):
        res = optimize.least_squares(residual, start, bounds=POTHOLE_FIT_BOUNDS, diff_step=1e-3,
                                     x_scale=(0.1, 0.01, 0.1), max_nfev=cfg.fit_max_nfev)
        if best is None or res.cost < best.cost:
            best = res
    spec = dict(zip(('base_scale', 'depth_m', 'length_m'), (float(v) for v in best.x)))
    spec['start_s'] = POTHOLE_START_S
    spec['base_gd_n0_m3'] = 256e-6 * spec['base_scale'] ** 2
    spec['relative_error_vs_paper_passive'] = dict(zip(
        ('rms_body_accel', 'rms_deflection', 'rms_tire_load'), (np.exp(best.fun) - 1).tolist()))
    return spec


def headline_fitness(figures: np.ndarray, passive: np.ndarray) -> np.ndarray:
    """
    Return the headline law's tuning fitness of each row of ``figures`` (n, >= 3).

    RMS body acceleration (m/s^2), times 1 + 20 x the excess of deflection and tyre load
    over 99.5 % of ``passive``'s (its figures in the same order).
    """
    limit = 0.995 * np.asarray(passive)[1:3]
    figures = np.atleast_2d(figures)
    excess = np.maximum(figures[:, 1:3] / limit - 1.0, 0.0).sum(axis=1)
    return figures[:, 0] * (1.0 + 20.0 * excess)


def gwo_cell(fitted: dict[str, Any], law: str, restart: int, cfg: StudyConfig
             ) -> dict[str, Any]:
    """
    One GWO run (restart ``restart``) for ``law``: fuzzy, fuzzy_full_range or ours.

    Fuzzy: K_a, K_v, K_u in [1, 10], lowest RMS body acceleration (Eq. 12).
    Ours: sky/groundhook dampings and negative stiffness (:data:`OURS_GAINS`),
    lowest RMS acceleration with deflection and tyre load held at or below
    99.5 % of passive (a penalty outside).
    """
    plant: Plant = fitted['plant']
    model = loop_model(plant, cfg, full_range=(law == 'fuzzy_full_range'))
    roads = study_roads('iso8608_C', plant.speed_m_per_s, cfg.tune_seeds, cfg)
    seed = cfg.gwo_seed + 1000 * restart + (1 if law == 'ours' else 0) \
        + (2 if law == 'fuzzy_full_range' else 0)
    if law == 'ours':
        passive = evaluate(model, 'passive', np.zeros((1, 0)), roads, cfg.settle_s)[0]

        def fitness(wolves):
            return headline_fitness(evaluate(model, 'ours', wolves, roads, cfg.settle_s),
                                    passive)
        bounds = OURS_BOUNDS
    else:
        def fitness(wolves):
            params = np.column_stack([wolves, np.full(len(wolves), DEFAULT_SKYHOOK_DAMPING)])
            return evaluate(model, 'fuzzy', params, roads, cfg.settle_s)[:, 0]
        bounds = FUZZY_BOUNDS
    result = grey_wolf_optimize(fitness, *bounds, population=cfg.gwo_population,
                                iterations=cfg.gwo_iterations, seed=seed, progress=False,
                                description=f'GWO {law}')
    return {'best_position': [float(v) for v in result.best_position],
            'fitness': float(result.best_fitness), 'history': result.history.tolist(),
            'wall_s': result.wall_s, 'population': result.population,
            'iterations': result.iterations, 'seed': result.seed, 'restart': restart}


def clipped_cell(fitted: dict[str, Any], cfg: StudyConfig) -> float:
    """Skyhook damping of the clipped skyhook heuristic: best of a grid (NumPy loop)."""
    plant: Plant = fitted['plant']
    roads = study_roads('iso8608_C', plant.speed_m_per_s, cfg.tune_seeds, cfg)
    grid = CLIPPED_DAMPING_GRID if not cfg.quick else CLIPPED_DAMPING_GRID[1:3]
    scores = []
    for c_sky in grid:
        controller = make_controller('clipped_optimal', plant.damper,
                                     skyhook_damping_N_s_per_m=c_sky,
                                     installation_ratio=plant.car.installation_ratio,
                                     dt_s=cfg.dt_s)
        result = simulate_closed_loop(controller, roads, plant.car, plant.damper, dt_s=cfg.dt_s)
        scores.append(float(np.mean(result.metrics(cfg.settle_s).rms_body_accel)))
    return float(grid[int(np.argmin(scores))])


def mpc_tune_cell(fitted: dict[str, Any], cfg: StudyConfig) -> dict[str, Any]:
    """Tune the causal MPC's base-policy damping and terminal weight: grid best, tuning seeds."""
    plant: Plant = fitted['plant']
    roads = study_roads('iso8608_C', plant.speed_m_per_s, cfg.tune_seeds, cfg)
    grid = MPC_GRID if not cfg.quick else MPC_GRID[1:2]
    scores = []
    for settings in grid:
        run = run_mpc(roads, plant.car, plant.damper, settings, cfg.dt_s)
        scores.append(float(np.mean(run_metrics(run, cfg)['rms_body_accel'])))
    best = grid[int(np.argmin(scores))]
    return {'settings': asdict(best), 'grid_scores': scores}


def run_metrics(run: dict[str, np.ndarray], cfg: StudyConfig) -> dict[str, np.ndarray]:
    m = ride_metrics(run['body_acceleration'], run['deflection'], run['tire_load'], cfg.dt_s,
                     settle_s=cfg.settle_s)
    return {name: np.asarray(getattr(m, name), dtype=float) for name in METRICS}


def trace(result_like, mean_current: np.ndarray) -> dict[str, Any]:
    """First-seed time histories for the figures, and the mean current per seed."""
    get = (lambda k: result_like[k]) if isinstance(result_like, dict) else \
        (lambda k: getattr(result_like, k))
    return {'body_acceleration': np.asarray(get('body_acceleration'))[0].copy(),
            'deflection': np.asarray(get('deflection'))[0].copy(),
            'tire_load': np.asarray(get('tire_load'))[0].copy(),
            'mean_current_A': np.asarray(mean_current, dtype=float).tolist()}


def eval_cell(fitted: dict[str, Any], pothole: dict[str, Any], road: str, controller_name: str,
              gains: dict[str, Any], cfg: StudyConfig) -> dict[str, Any]:
    """One law on one road of one profile over the evaluation seeds (NumPy reference loop)."""
    plant: Plant = fitted['plant']
    damper = plant.damper
    law_of = {'fuzzy_paper_gains': 'fuzzy', 'fuzzy_gwo': 'fuzzy',
              'fuzzy_gwo_full_range': 'fuzzy_full_range'}
    kwargs = dict(gains[controller_name])
    controller = make_controller(law_of.get(controller_name, controller_name), damper, **kwargs)
    inverse = plant_inverse(plant, cfg) if controller.output == 'force' else None
    if controller_name == 'clipped_optimal':
        inverse = NumericalInverse(damper, cfg.dt_s)
    roads = study_roads(road, plant.speed_m_per_s, cfg.eval_seeds, cfg, pothole)
    result = simulate_closed_loop(controller, roads, plant.car, damper, inverse, cfg.dt_s)
    m = result.metrics(cfg.settle_s)
    settle = int(round(cfg.settle_s / cfg.dt_s))
    out = {'per_seed': {name: np.asarray(getattr(m, name), dtype=float) for name in METRICS},
           'trace': trace(result, result.current[:, settle:].mean(axis=1))}
    if controller_name in ('fuzzy_paper_gains', 'fuzzy_gwo', 'fuzzy_gwo_full_range'):
        out['diagnostics'] = fuzzy_diagnostic(damper, result)
    if controller_name == 'fuzzy_gwo':
        g = gains['fuzzy_gwo']
        model = loop_model(plant, cfg)
        fast = evaluate(model, 'fuzzy', np.array([[g['k_a'], g['k_v'], g['k_u'],
                                                   DEFAULT_SKYHOOK_DAMPING]]),
                        roads, cfg.settle_s)[0, 0]
        out['fast_loop_relative_difference'] = float(
            abs(fast / np.mean(out['per_seed']['rms_body_accel']) - 1.0))
    return out


def mpc_eval_cell(fitted: dict[str, Any], pothole: dict[str, Any], road: str,
                  tuned: dict[str, Any], cfg: StudyConfig) -> dict[str, Any]:
    """Run the causal MPC on the evaluation seeds; keep its currents for the clairvoyant start."""
    plant: Plant = fitted['plant']
    roads = study_roads(road, plant.speed_m_per_s, cfg.eval_seeds, cfg, pothole)
    t0 = time.perf_counter()
    run = run_mpc(roads, plant.car, plant.damper, MpcSettings(**tuned['settings']), cfg.dt_s)
    settle = int(round(cfg.settle_s / cfg.dt_s))
    return {'per_seed': run_metrics(run, cfg), 'current': run['current'],
            'trace': trace(run, run['current'][:, settle:].mean(axis=1)),
            'wall_s': time.perf_counter() - t0}


def clairvoyant_cell(fitted: dict[str, Any], pothole: dict[str, Any], road: str, index: int,
                     mpc: dict[str, Any], cfg: StudyConfig) -> dict[str, Any]:
    """Compute the clairvoyant current trajectory on evaluation seed number ``index``."""
    from ..sim.references import run_currents
    plant: Plant = fitted['plant']
    roads = study_roads(road, plant.speed_m_per_s, [cfg.eval_seeds[index]], cfg, pothole)
    out = clairvoyant_currents(roads[0], plant.car, plant.damper, mpc['current'][index],
                               cfg.dt_s, cfg.clairvoyant_window, cfg.clairvoyant_commit,
                               cfg.clairvoyant_tol, cfg.clairvoyant_max_iter,
                               cfg.clairvoyant_terminal_weight)
    run = run_currents(roads, out['current'][None], plant.car, plant.damper, cfg.dt_s)
    settle = int(round(cfg.settle_s / cfg.dt_s))
    return {'per_seed': run_metrics(run, cfg), 'stats': out['stats'],
            'trace': trace(run, run['current'][:, settle:].mean(axis=1))}


def reduction_cell(per_seed: dict[str, np.ndarray], passive: dict[str, np.ndarray],
                   index: Sequence[int] | None = None) -> dict[str, Any]:
    """Return study.json's cell of per-seed figures: means, paired reductions vs passive (%)."""
    if index is not None:
        passive = {k: np.asarray(v)[list(index)] for k, v in passive.items()}
    cell: dict[str, Any] = {name: float(np.mean(v)) for name, v in per_seed.items()}
    reduction, spread = {}, {}
    for name, values in per_seed.items():
        paired = 100.0 * (1.0 - np.asarray(values) / passive[name])
        reduction[name] = float(np.mean(paired))
        spread[name] = {'std': float(np.std(paired, ddof=1)) if paired.size > 1 else 0.0,
                        'min': float(np.min(paired)), 'max': float(np.max(paired))}
    cell['reduction_pct'] = reduction
    cell['reduction_spread_pct'] = spread
    cell['per_seed'] = {name: np.asarray(v).tolist() for name, v in per_seed.items()}
    return cell


def fuzzy_diagnostic(damper: BoucWenDamper, result) -> dict[str, float]:
    """How often the fuzzy law adds damping where skyhook says 'off', and asks beyond I_max."""
    request = result.force_request
    rate = result.stroke_rate
    base = passive_force_estimate(damper, result.stroke, rate)
    c = damper.coefficients(damper.current_max_A)
    top = c.c0_N_s_per_m * rate + c.k0_N_per_m * result.stroke + \
        c.alpha_N * c.z_saturation * np.sign(rate)
    off = result.body_velocity * rate < 0
    return {'fraction_off_quadrant_with_extra_damping': float(
                np.mean(off & (np.abs(request) > np.abs(base) + 1.0))),
            'fraction_requests_beyond_I_max_force': float(np.mean(np.abs(request) > np.abs(top))),
            'mean_current_A': float(np.mean(result.current))}


def gains_cell(fitted: dict[str, Any], gwo_runs: dict[str, list[dict[str, Any]]],
               c_clip: float, cfg: StudyConfig) -> dict[str, Any]:
    """Every law's gains from the best restart of each GWO."""
    plant: Plant = fitted['plant']
    best = {law: min(runs, key=lambda r: r['fitness']) for law, runs in gwo_runs.items()}
    fz, fr, ours = (best[k]['best_position'] for k in ('fuzzy', 'fuzzy_full_range', 'ours'))
    ratio = plant.car.installation_ratio
    return {
        'passive': {},
        'skyhook': {'on_current_A': cfg.skyhook_on_current_A},
        'fuzzy_paper_gains': dict(zip(('k_a', 'k_v', 'k_u'), PAPER_GAINS)),
        'fuzzy_gwo': dict(zip(('k_a', 'k_v', 'k_u'), fz)),
        'fuzzy_gwo_full_range': dict(zip(('k_a', 'k_v', 'k_u'), fr)),
        'clipped_optimal': {'skyhook_damping_N_s_per_m': c_clip, 'installation_ratio': ratio,
                            'dt_s': cfg.dt_s},
        'ours': {**dict(zip(OURS_GAINS, ours)), 'installation_ratio': ratio},
    }


# --------------------------------------------------------------------------- engine
