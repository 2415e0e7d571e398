# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The study: the paper's Tables 4 and 5 reproduced, explained and bounded (``run_study``).

Profiles (how the unknown installation is calibrated): ``as_printed`` (the
paper's damper at installation ratio 1, speed fitted), ``paper_calibrated``
(speed and installation ratio fitted to the paper's Table 4 passive row) and
``paper_calibrated_c0`` (speed and a scale of the damper's viscous c0(I)
fitted at ratio 1). Roads: ``iso8608_C``, ``pothole`` (base roughness and the
pothole's depth and length fitted per profile to Table 5's passive row) and
``pothole_class_c`` (the former road: class C plus a 60 mm x 0.6 m pothole,
kept as a documented alternative).

Laws: passive, on-off skyhook, the fuzzy skyhook at the paper's gains and
GWO-tuned (the faithful output sets, and the full-range variant whose ZE
means no added force), the clipped skyhook heuristic, our band skyhook, and
two references of :mod:`.references`: a causal MPC without preview (the
strongest causal law made here) and a clairvoyant current trajectory
optimised with the whole road known (the best found, a local optimum).

Every independent cell (profile fits, pothole fits, GWO runs, evaluation
cells, MPC and clairvoyant runs) runs on Dask distributed: an embedded local
cluster by default, or an existing cluster with ``--scheduler ADDRESS``; the
cells are deterministic, so the results are the same either way.
"""
from __future__ import annotations

import argparse
from dataclasses import asdict, dataclass, replace
from functools import lru_cache
import json
import os
from pathlib import Path
import sys
import time
from typing import Any, Sequence

from mr_common import progress
from mr_common.outputs import check_output_dir
from mr_common.progress import Progress
from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.metrics import ride_metrics
from mr_damper_plant.params import DamperParams, load_damper, load_quarter_car, QuarterCarParams
from mr_damper_plant.roads import make_road, pothole_road, PotholeShape
import numpy as np
from scipy import optimize

from ..laws.controllers import DEFAULT_SKYHOOK_DAMPING, PAPER_GAINS, passive_force_estimate
from ..laws.fuzzy import default_surface, full_range_surface
from ..laws.gains import default_gains_path, NODE_DEFAULT_PROFILE, write_gains_file
from ..laws.registry import get_law, make_controller, RECOMMENDED
from ..sim.closed_loop import NumericalInverse, simulate_closed_loop
from ..sim.fast_loop import evaluate, LoopModel
from ..sim.references import (clairvoyant_currents, ExactLoopModel, MpcSettings, run_mpc,
                              with_c0_scale)
from ..tuning.gwo import grey_wolf_optimize

__all__ = ['PAPER_TABLES', 'StudyConfig', 'run_study', 'main', 'PROFILES', 'ROADS',
           'CONTROLLERS', 'HEADLINE_LAW']

#: The paper's Table 4 (class C) and Table 5 (pothole): RMS accel (m/s^2), deflection (m),
#: dynamic tyre load (N) for passive, traditional skyhook and GWO fuzzy skyhook.
PAPER_TABLES = {
    'iso8608_C': {'passive': (1.3816, 0.0111, 751.1950), 'skyhook': (1.3241, 0.0091, 713.3522),
                  'fuzzy_gwo': (1.1846, 0.0090, 705.3631)},
    'pothole': {'passive': (1.3388, 0.0110, 737.9775), 'skyhook': (1.2352, 0.0092, 695.6184),
                'fuzzy_gwo': (1.0356, 0.0093, 680.7965)},
}
PROFILES = ('as_printed', 'paper_calibrated', 'paper_calibrated_c0')
#: ``pothole`` is fitted to Table 5; ``pothole_class_c`` is the former, harsher road.
ROADS = ('iso8608_C', 'pothole', 'pothole_class_c')
#: Roads the two references (causal MPC, clairvoyant) are computed on.
REFERENCE_ROADS = ('iso8608_C', 'pothole')
CONTROLLERS = ('passive', 'skyhook', 'fuzzy_paper_gains', 'fuzzy_gwo', 'fuzzy_gwo_full_range',
               'clipped_optimal', 'ours')
REFERENCES = ('causal_mpc', 'clairvoyant')
#: The project's recommended law (its name in study.json).
HEADLINE_LAW = 'ours'
METRICS = ('rms_body_accel', 'rms_deflection', 'rms_tire_load', 'wk_rms_accel', 'vdv')
FUZZY_BOUNDS = ((1.0, 1.0, 1.0), (10.0, 10.0, 10.0))
#: Our law's gains in registry order (c_sky, c_gnd, k_neg) and their GWO search box.
OURS_GAINS = get_law(HEADLINE_LAW).gain_names
OURS_BOUNDS = tuple(zip(*(g.search for g in get_law(HEADLINE_LAW).gains)))
CLIPPED_DAMPING_GRID = (2000.0, 4000.0, 6000.0, 9000.0, 13000.0)
#: Causal MPC settings tried on the tuning seeds (horizon 40 ms, 11 current levels).
MPC_GRID = tuple(MpcSettings(40, 11, 1, c, 0, 0.0, 0.0, w)
                 for c in (6000.0, 12000.0) for w in (1e4, 3e4, 1e5))
#: The Table 5 pothole fit: start time (s) and bounds of (base scale, depth m, length m).
POTHOLE_START_S = 2.0
POTHOLE_FIT_BOUNDS = ((0.2, 0.002, 0.1), (1.5, 0.25, 6.0))


@dataclass(frozen=True)
class StudyConfig:
    """What the study runs; ``quick_config()`` and ``tiny_config()`` are reduced versions."""

    duration_s: float = 11.0
    settle_s: float = 1.0
    dt_s: float = 1e-3
    eval_seeds: tuple[int, ...] = tuple(range(100, 112))
    tune_seeds: tuple[int, ...] = (0, 1, 2)
    gwo_population: int = 30
    gwo_iterations: int = 200
    gwo_seed: int = 0
    gwo_restarts: int = 1
    skyhook_on_current_A: float = 1.0
    fit_speed_bounds: tuple[float, float] = (5.0, 40.0)
    fit_ratio_bounds: tuple[float, float] = (0.3, 1.0)
    fit_c0_scale_bounds: tuple[float, float] = (0.1, 1.5)
    fit_max_nfev: int = 40
    profiles: tuple[str, ...] = PROFILES
    clairvoyant_seeds: int | None = None  #: None: every evaluation seed
    clairvoyant_window: int = 600
    clairvoyant_commit: int = 300
    clairvoyant_tol: float = 1e-6
    quick: bool = False

    @classmethod
    def quick_config(cls) -> 'StudyConfig':
        return cls(duration_s=4.0, settle_s=1.0, eval_seeds=(100, 101, 102), tune_seeds=(0,),
                   gwo_population=8, gwo_iterations=6, fit_max_nfev=8, clairvoyant_seeds=1,
                   clairvoyant_window=300, clairvoyant_commit=200, quick=True)

    @classmethod
    def tiny_config(cls) -> 'StudyConfig':
        """For the engine test: one profile, 2.5 s roads, two seeds, a token optimiser."""
        return cls(duration_s=2.5, settle_s=0.5, eval_seeds=(100, 101), tune_seeds=(0,),
                   gwo_population=4, gwo_iterations=2, fit_max_nfev=3,
                   profiles=('paper_calibrated',), clairvoyant_seeds=1,
                   clairvoyant_window=100, clairvoyant_commit=100, clairvoyant_tol=1e-4,
                   quick=True)


# --------------------------------------------------------------------------- plant of a profile
@dataclass(frozen=True)
class Plant:
    """A profile's plant: speed, car (with its ratio), damper (with its c0 scale)."""

    speed_m_per_s: float
    car: QuarterCarParams
    damper_params: DamperParams
    c0_scale: float = 1.0

    @property
    def damper(self) -> BoucWenDamper:
        return BoucWenDamper(self.damper_params)

    @property
    def exact_inverse(self) -> bool:
        """
        Return True if the force laws need the exact numerical inverse.

        The Elman network was trained on the unscaled damper only.
        """
        return self.c0_scale != 1.0


@lru_cache(maxsize=1)
def _elman():
    from mr_inverse_model.runtime import load_inverse
    return load_inverse()


def _loop_model(plant: Plant, cfg: StudyConfig, full_range: bool = False):
    surface = full_range_surface() if full_range else default_surface()
    if plant.exact_inverse:
        return ExactLoopModel(plant.car, plant.damper, cfg.dt_s, surface)
    return LoopModel(plant.car, plant.damper, _elman(), dt_s=cfg.dt_s,
                     surface=surface)


def _inverse(plant: Plant, cfg: StudyConfig):
    return NumericalInverse(plant.damper, cfg.dt_s) if plant.exact_inverse else _elman()


def _roads(name: str, speed: float, seeds: Sequence[int], cfg: StudyConfig,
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
        model = LoopModel(plant.car, plant.damper, _elman(), dt_s=cfg.dt_s)
        roads = _roads('iso8608_C', plant.speed_m_per_s, cfg.tune_seeds, cfg)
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
    model = LoopModel(plant.car, plant.damper, _elman(), dt_s=cfg.dt_s)

    def residual(theta):
        spec = dict(zip(('base_scale', 'depth_m', 'length_m'), (float(v) for v in theta)))
        roads = _roads('pothole', plant.speed_m_per_s, cfg.tune_seeds, cfg, spec)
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
    model = _loop_model(plant, cfg, full_range=(law == 'fuzzy_full_range'))
    roads = _roads('iso8608_C', plant.speed_m_per_s, cfg.tune_seeds, cfg)
    seed = cfg.gwo_seed + 1000 * restart + (1 if law == 'ours' else 0) \
        + (2 if law == 'fuzzy_full_range' else 0)
    if law == 'ours':
        passive = evaluate(model, 'passive', np.zeros((1, 0)), roads, cfg.settle_s)[0]
        limit = 0.995 * passive[1:3]

        def fitness(wolves):
            figures = evaluate(model, 'ours', wolves, roads, cfg.settle_s)
            excess = np.maximum(figures[:, 1:3] / limit - 1.0, 0.0).sum(axis=1)
            return figures[:, 0] * (1.0 + 20.0 * excess)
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
    roads = _roads('iso8608_C', plant.speed_m_per_s, cfg.tune_seeds, cfg)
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
    roads = _roads('iso8608_C', plant.speed_m_per_s, cfg.tune_seeds, cfg)
    grid = MPC_GRID if not cfg.quick else MPC_GRID[1:2]
    scores = []
    for settings in grid:
        run = run_mpc(roads, plant.car, plant.damper, settings, cfg.dt_s)
        scores.append(float(np.mean(_metrics(run, cfg)['rms_body_accel'])))
    best = grid[int(np.argmin(scores))]
    return {'settings': asdict(best), 'grid_scores': scores}


def _metrics(run: dict[str, np.ndarray], cfg: StudyConfig) -> dict[str, np.ndarray]:
    m = ride_metrics(run['body_acceleration'], run['deflection'], run['tire_load'], cfg.dt_s,
                     settle_s=cfg.settle_s)
    return {name: np.asarray(getattr(m, name), dtype=float) for name in METRICS}


def _trace(result_like, mean_current: np.ndarray) -> dict[str, Any]:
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
    inverse = _inverse(plant, cfg) if controller.output == 'force' else None
    if controller_name == 'clipped_optimal':
        inverse = NumericalInverse(damper, cfg.dt_s)
    roads = _roads(road, plant.speed_m_per_s, cfg.eval_seeds, cfg, pothole)
    result = simulate_closed_loop(controller, roads, plant.car, damper, inverse, cfg.dt_s)
    m = result.metrics(cfg.settle_s)
    settle = int(round(cfg.settle_s / cfg.dt_s))
    out = {'per_seed': {name: np.asarray(getattr(m, name), dtype=float) for name in METRICS},
           'trace': _trace(result, result.current[:, settle:].mean(axis=1))}
    if controller_name in ('fuzzy_paper_gains', 'fuzzy_gwo', 'fuzzy_gwo_full_range'):
        out['diagnostics'] = _fuzzy_diagnostic(damper, result)
    if controller_name == 'fuzzy_gwo':
        g = gains['fuzzy_gwo']
        model = _loop_model(plant, cfg)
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
    roads = _roads(road, plant.speed_m_per_s, cfg.eval_seeds, cfg, pothole)
    t0 = time.perf_counter()
    run = run_mpc(roads, plant.car, plant.damper, MpcSettings(**tuned['settings']), cfg.dt_s)
    settle = int(round(cfg.settle_s / cfg.dt_s))
    return {'per_seed': _metrics(run, cfg), 'current': run['current'],
            'trace': _trace(run, run['current'][:, settle:].mean(axis=1)),
            'wall_s': time.perf_counter() - t0}


def clairvoyant_cell(fitted: dict[str, Any], pothole: dict[str, Any], road: str, index: int,
                     mpc: dict[str, Any], cfg: StudyConfig) -> dict[str, Any]:
    """Compute the clairvoyant current trajectory on evaluation seed number ``index``."""
    from ..sim.references import run_currents
    plant: Plant = fitted['plant']
    roads = _roads(road, plant.speed_m_per_s, [cfg.eval_seeds[index]], cfg, pothole)
    out = clairvoyant_currents(roads[0], plant.car, plant.damper, mpc['current'][index],
                               cfg.dt_s, cfg.clairvoyant_window, cfg.clairvoyant_commit,
                               cfg.clairvoyant_tol)
    run = run_currents(roads, out['current'][None], plant.car, plant.damper, cfg.dt_s)
    settle = int(round(cfg.settle_s / cfg.dt_s))
    return {'per_seed': _metrics(run, cfg), 'stats': out['stats'],
            'trace': _trace(run, run['current'][:, settle:].mean(axis=1))}


def _fuzzy_diagnostic(damper: BoucWenDamper, result) -> dict[str, float]:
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
class _Engine:
    """Dask distributed: an embedded LocalCluster, or an existing scheduler by address."""

    def __init__(self, scheduler: str | None = None, workers: int | None = None) -> None:
        from dask.distributed import Client, LocalCluster
        self.cluster = None
        self.progress: Progress | None = None  #: counts each cell submitted and done
        if scheduler:
            self.client = Client(scheduler)
            self.kind = f'existing scheduler {scheduler}'
        else:
            n = workers or max(1, min(os.cpu_count() or 1, 4))
            self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                        dashboard_address=None)
            self.client = Client(self.cluster)
            self.kind = 'embedded LocalCluster'

    @property
    def n_workers(self) -> int:
        return len(self.client.scheduler_info()['workers'])

    def submit(self, fn, *args, key: str | None = None):
        future = self.client.submit(fn, *args, pure=False, key=key)
        if self.progress is not None:
            shown = self.progress
            shown.add_total(1)
            future.add_done_callback(lambda _f: shown.update(1, f'{fn.__name__} done'))
        return future

    def close(self) -> None:
        self.client.close()
        if self.cluster is not None:
            self.cluster.close()


def _cell(per_seed: dict[str, np.ndarray], passive: dict[str, np.ndarray],
          index: Sequence[int] | None = None) -> dict[str, Any]:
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


def run_study(out_dir: str | Path = 'results', cfg: StudyConfig | None = None,
              progress: bool = True, write_gains: bool | None = None, log=print,
              scheduler: str | None = None, workers: int | None = None,
              figures: bool = True) -> dict[str, Any]:
    """Run the whole study on Dask and write ``study.json``, ``report.md`` and figures."""
    cfg = StudyConfig() if cfg is None else cfg
    out = Path(out_dir)
    (out / 'figures').mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    shown = Progress('run_study', 'starting the Dask workers', 0, 'cells', enabled=progress)
    engine = _Engine(scheduler, workers)
    engine.progress = shown
    try:
        shown.stage(f'study cells on {engine.n_workers} Dask workers')
        study = _run(engine, cfg, log)
        study['engine'] = {'kind': engine.kind, 'workers': engine.n_workers}
    finally:
        engine.close()
    study['inverse'] = inverse_weights_record()
    shown.stage('full-vehicle section')
    study['full_vehicle'] = full_vehicle_entry(out, cfg.quick, log)
    shown.stage('figures and report')
    extras = study.pop('_extras')
    study['wall_s'] = time.perf_counter() - t0
    (out / 'study.json').write_text(json.dumps(study, indent=1))
    _save_traces(out / TRACES_FILE, extras)
    if figures:
        write_outputs(out)
    else:
        from .report import write_report
        write_report(out / 'report.md', study, {})
    if write_gains if write_gains is not None else not cfg.quick:
        write_tuned_gains(default_gains_path(), study)
    shown.close()
    log(f'study written to {out}/ in {study["wall_s"]:.0f} s on '
        f'{study["engine"]["workers"]} Dask workers ({study["engine"]["kind"]})')
    return study


def inverse_weights_record() -> dict[str, str]:
    """Return the shipped Elman weights the loops use (file, SHA-256) and the revision."""
    from mr_inverse_model.weight_files import default_weights_path, weight_paths

    from ..graph.in_process import _revision, _sha256
    npz, _ = weight_paths(default_weights_path('elman'))
    return {'weights_file': Path(npz).name, 'weights_sha256': _sha256(str(npz)),
            'source_revision': _revision()}


def full_vehicle_entry(out: Path, quick: bool, log=print) -> dict[str, Any]:
    """
    Run the full-vehicle section (:mod:`.full_vehicle_study`, in this process, not on Dask).

    Writes ``figures/full_vehicle_modal.png``; returns ``study.json``'s ``full_vehicle``.
    """
    from .full_vehicle import full_vehicle_section, FullVehicleStudyConfig, plot_modal_responses
    fv_cfg = FullVehicleStudyConfig.quick() if quick else FullVehicleStudyConfig()
    histories: dict = {}
    section = full_vehicle_section(fv_cfg, histories=histories)
    section['settings']['inverse'] = inverse_weights_record()
    (out / 'figures').mkdir(parents=True, exist_ok=True)
    plot_modal_responses(histories, out / 'figures' / 'full_vehicle_modal.png', fv_cfg.dt_s)
    log(f"full-vehicle section: {section['settings']['wall_s']:.0f} s")
    return section


def update_full_vehicle(out: Path, quick: bool = False, log=print) -> dict[str, Any]:
    """Recompute only ``full_vehicle`` of an existing ``OUT/study.json``; rewrite the report."""
    path = out / 'study.json'
    study = json.loads(path.read_text())
    study['full_vehicle'] = full_vehicle_entry(out, quick, log)
    path.write_text(json.dumps(study, indent=1))
    if (out / TRACES_FILE).is_file():
        write_outputs(out)
    else:  # a clone has the figures but not the traces (not committed): reuse the figures
        from .report import write_report
        write_report(out / 'report.md', study,
                     {p.stem: p.name for p in (out / 'figures').glob('time_*.png')})
    return study


#: First-seed time histories for the figures, beside study.json (not committed: a few MB).
TRACES_FILE = 'study_traces.npz'


def _save_traces(path: Path, extras: dict[str, Any]) -> None:
    arrays = {}
    for profile, extra in extras.items():
        for road, laws in extra['traces'].items():
            for law, trace in laws.items():
                for series in ('body_acceleration', 'deflection', 'tire_load'):
                    arrays[f'{profile}/{road}/{law}/{series}'] = np.asarray(trace[series],
                                                                            dtype=np.float32)
    np.savez_compressed(path, dt_s=np.array(next(iter(extras.values()))['dt_s']), **arrays)


def _load_traces(path: Path) -> dict[str, Any]:
    extras: dict[str, Any] = {}
    with np.load(path) as data:
        dt = float(data['dt_s'])
        for key in data.files:
            if key == 'dt_s':
                continue
            profile, road, law, series = key.split('/')
            entry = extras.setdefault(profile, {'traces': {}, 'dt_s': dt})
            entry['traces'].setdefault(road, {}).setdefault(law, {})[series] = \
                data[key].astype(float)
    return extras


def write_outputs(out: Path) -> dict[str, str]:
    """(Re)write figures and report.md from ``study.json`` and the saved traces."""
    from .report import write_figures, write_report
    study = json.loads((out / 'study.json').read_text())
    names = write_figures(out / 'figures', study, _load_traces(out / TRACES_FILE))
    write_report(out / 'report.md', study, names)
    return names


def _run(engine: _Engine, cfg: StudyConfig, log) -> dict[str, Any]:
    sub = engine.submit
    n_cv = len(cfg.eval_seeds) if cfg.clairvoyant_seeds is None else \
        min(cfg.clairvoyant_seeds, len(cfg.eval_seeds))
    fits, potholes, gwos, clips, mpc_tunes, gains = {}, {}, {}, {}, {}, {}
    for p in cfg.profiles:
        fits[p] = sub(fit_profile_cell, p, cfg)
        potholes[p] = sub(fit_pothole_cell, fits[p], cfg)
        gwos[p] = {law: [sub(gwo_cell, fits[p], law, r, cfg) for r in range(cfg.gwo_restarts)]
                   for law in ('fuzzy', 'fuzzy_full_range', 'ours')}
        clips[p] = sub(clipped_cell, fits[p], cfg)
        mpc_tunes[p] = sub(mpc_tune_cell, fits[p], cfg)
        gains[p] = sub(gains_cell, fits[p], gwos[p], clips[p], cfg)
    evals, mpcs, cvs = {}, {}, {}
    for p in cfg.profiles:
        for road in ROADS:
            for c in CONTROLLERS:
                evals[p, road, c] = sub(eval_cell, fits[p], potholes[p], road, c, gains[p], cfg)
        for road in REFERENCE_ROADS:
            mpcs[p, road] = sub(mpc_eval_cell, fits[p], potholes[p], road, mpc_tunes[p], cfg)
            for i in range(n_cv):
                cvs[p, road, i] = sub(clairvoyant_cell, fits[p], potholes[p], road, i,
                                      mpcs[p, road], cfg)
    fits_r = engine.client.gather(fits)
    for p in cfg.profiles:
        plant = fits_r[p]['plant']
        log(f'[{p}] speed {plant.speed_m_per_s:.2f} m/s, ratio {plant.car.installation_ratio:.3f}'
            f', c0 scale {plant.c0_scale:.3f}; passive vs paper: ' + ', '.join(
                f'{k} {100 * v:+.1f} %' for k, v in
                fits_r[p]['fit']['relative_error_vs_paper_passive'].items()))
    potholes_r, gwos_r, clips_r, tunes_r, gains_r = (engine.client.gather(x) for x in
                                                     (potholes, gwos, clips, mpc_tunes, gains))
    evals_r = engine.client.gather(evals)
    mpcs_r = engine.client.gather(mpcs)
    cvs_r = engine.client.gather(cvs)
    study: dict[str, Any] = {'config': asdict(cfg), 'profiles': {}, 'paper': PAPER_TABLES,
                             'headline': RECOMMENDED}
    extras: dict[str, Any] = {}
    for p in cfg.profiles:
        plant = fits_r[p]['plant']
        roads_out: dict[str, Any] = {}
        traces: dict[str, dict[str, Any]] = {}
        checks: dict[str, float] = {}
        for road in ROADS:
            passive = evals_r[p, road, 'passive']['per_seed']
            cells = {c: _cell(evals_r[p, road, c]['per_seed'], passive) for c in CONTROLLERS}
            traces[road] = {c: evals_r[p, road, c]['trace'] for c in CONTROLLERS}
            for c in CONTROLLERS:
                cells[c]['mean_current_A'] = evals_r[p, road, c]['trace']['mean_current_A']
            checks[road] = evals_r[p, road, 'fuzzy_gwo']['fast_loop_relative_difference']
            if road in REFERENCE_ROADS:
                mpc = mpcs_r[p, road]
                cells['causal_mpc'] = _cell(mpc['per_seed'], passive)
                cells['causal_mpc']['wall_s'] = mpc['wall_s']
                traces[road]['causal_mpc'] = mpc['trace']
                index = list(range(n_cv))
                per_seed = {m: np.concatenate([cvs_r[p, road, i]['per_seed'][m] for i in index])
                            for m in METRICS}
                cv = _cell(per_seed, passive, index)
                cv['seeds'] = [cfg.eval_seeds[i] for i in index]
                cv['solver'] = [cvs_r[p, road, i]['stats'] for i in index]
                mpc_same = np.asarray(mpc['per_seed']['rms_body_accel'])[index]
                cv['not_worse_than_causal_mpc_per_seed'] = [
                    bool(a <= b * (1 + 1e-9))
                    for a, b in zip(per_seed['rms_body_accel'], mpc_same)]
                cv['causal_mpc_reduction_pct_same_seeds'] = float(np.mean(
                    100 * (1 - mpc_same / np.asarray(passive['rms_body_accel'])[index])))
                cells['clairvoyant'] = cv
                traces[road]['clairvoyant'] = cvs_r[p, road, 0]['trace']
            # The project's law under its registry name too (the cells call it by its old
            # key 'ours', which the registry resolves to it); 'headline' names it.
            cells[RECOMMENDED] = cells[HEADLINE_LAW]
            cells['headline'] = RECOMMENDED
            roads_out[road] = cells
            log(f'[{p}] {road}: ' + ', '.join(
                f'{c} {v["reduction_pct"]["rms_body_accel"]:+.1f} %'
                for c, v in cells.items() if isinstance(v, dict) and c != RECOMMENDED))
        best = {law: min(runs, key=lambda r: r['fitness']) for law, runs in gwos_r[p].items()}
        g = gains_r[p]
        study['profiles'][p] = {
            'speed_m_per_s': plant.speed_m_per_s,
            'installation_ratio': plant.car.installation_ratio,
            'c0_scale': plant.c0_scale,
            'inverse_in_closed_loop': 'exact numerical (41-point grid)' if plant.exact_inverse
            else 'shipped Elman 3-10-1',
            'fit': fits_r[p]['fit'],
            'pothole_fit': potholes_r[p],
            'gwo': {**g['fuzzy_gwo'], 'history': best['fuzzy']['history'],
                    'wall_s': sum(r['wall_s'] for r in gwos_r[p]['fuzzy']),
                    'population': best['fuzzy']['population'],
                    'iterations': best['fuzzy']['iterations'], 'seed': best['fuzzy']['seed'],
                    'restarts': [r['fitness'] for r in gwos_r[p]['fuzzy']],
                    'tuning_road_seeds': list(cfg.tune_seeds),
                    'fitness': best['fuzzy']['fitness']},
            'gwo_full_range': {**g['fuzzy_gwo_full_range'],
                               'history': best['fuzzy_full_range']['history'],
                               'restarts': [r['fitness'] for r in gwos_r[p]['fuzzy_full_range']],
                               'fitness': best['fuzzy_full_range']['fitness']},
            'ours_tuning': {**{k: g['ours'][k] for k in OURS_GAINS},
                            'history': best['ours']['history'],
                            'wall_s': sum(r['wall_s'] for r in gwos_r[p]['ours'])},
            'causal_mpc_tuning': tunes_r[p],
            'gains': g,
            'roads': roads_out,
            'fast_loop_relative_difference': checks,
            'fuzzy_diagnostics': {
                'paper_gains': evals_r[p, 'iso8608_C', 'fuzzy_paper_gains']['diagnostics'],
                'gwo_gains': evals_r[p, 'iso8608_C', 'fuzzy_gwo']['diagnostics'],
                'gwo_gains_full_range':
                    evals_r[p, 'iso8608_C', 'fuzzy_gwo_full_range']['diagnostics']},
        }
        extras[p] = {'traces': traces, 'dt_s': cfg.dt_s}
    study['_extras'] = extras
    return study


def write_tuned_gains(path: Path, study: dict[str, Any]) -> None:
    """Ship the tuned gains of the profiles the nodes can run (the unscaled damper)."""
    profiles = {}
    for name, entry in study['profiles'].items():
        if entry.get('c0_scale', 1.0) != 1.0:
            continue  # the nodes' damper is the unscaled one
        g = entry['gains']
        profiles[name] = {
            'speed_m_per_s': round(entry['speed_m_per_s'], 4),
            'installation_ratio': round(entry['installation_ratio'], 4),
            'laws': {
                'passive': {},
                'skyhook': dict(g['skyhook']),
                'fuzzy': {**{k: round(v, 4) for k, v in g['fuzzy_gwo'].items()},
                          'skyhook_damping_N_s_per_m': DEFAULT_SKYHOOK_DAMPING},
                'fuzzy_full_range': {**{k: round(v, 4) for k, v in
                                        g['fuzzy_gwo_full_range'].items()},
                                     'skyhook_damping_N_s_per_m': DEFAULT_SKYHOOK_DAMPING},
                'band_skyhook': {k: round(g['ours'][k], 2) for k in OURS_GAINS},
            },
        }
    write_gains_file(path, profiles, NODE_DEFAULT_PROFILE,
                     header='Gains tuned by `make study` (grey wolf optimiser, '
                            'RMS body acceleration on class C roads).\n'
                            "as_printed: the paper's damper and vehicle as printed; "
                            'paper_calibrated: installation ratio and speed fitted to Table 4.')


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog='run_study', description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', default='results', help='output directory (default results/)')
    parser.add_argument('--force', action='store_true',
                        help='overwrite the study of an earlier run in --out')
    parser.add_argument('--quick', action='store_true',
                        help='reduced study (short roads, tiny optimiser) for tests')
    parser.add_argument('--scheduler', default=None, metavar='ADDRESS',
                        help='address of an existing Dask scheduler (default: an embedded '
                             'local cluster)')
    parser.add_argument('--workers', type=int, default=None,
                        help='workers of the embedded cluster (default: CPU count, at most 4)')
    parser.add_argument('--clairvoyant-seeds', type=int, default=None,
                        help='clairvoyant reference on the first N evaluation seeds only '
                             '(default: all)')
    parser.add_argument('--gwo-iterations', type=int, default=None,
                        help='GWO iterations (default 200)')
    parser.add_argument('--report-only', action='store_true',
                        help='rewrite figures and report.md from OUT/study.json and its traces')
    parser.add_argument('--full-vehicle-only', action='store_true',
                        help="recompute only OUT/study.json's full-vehicle section (about "
                             '30 s) and rewrite the report')
    progress.add_argument(parser)
    parser.add_argument('--no-write-gains', action='store_true',
                        help='do not update config/tuned_gains.yaml')
    args = parser.parse_args(argv)
    if args.report_only:
        study_file = Path(args.out) / 'study.json'
        if not study_file.is_file():
            print(f'run_study: error: {study_file} not found: --report-only rewrites the report '
                  f'of a finished study; run `run_study --out {args.out}` first',
                  file=sys.stderr)
            return 2
        try:
            write_outputs(Path(args.out))
        except (ValueError, KeyError, TypeError) as exc:  # a study.json not of this version
            print(f'run_study: error: {study_file} cannot be reported ({type(exc).__name__}: '
                  f"{' '.join(str(exc).split())[:160]}); run the study again", file=sys.stderr)
            return 2
        return 0
    if args.full_vehicle_only:
        if not (Path(args.out) / 'study.json').is_file():
            parser.error(f'{args.out}/study.json not found; run the whole study first')
        update_full_vehicle(Path(args.out), quick=args.quick)
        return 0
    try:  # before hours of work, not after
        check_output_dir(args.out, args.force, ('study.json', 'report.md', TRACES_FILE))
    except ValueError as exc:
        parser.error(' '.join(str(exc).split()))
    cfg = StudyConfig.quick_config() if args.quick else StudyConfig()
    if args.gwo_iterations is not None:
        cfg = replace(cfg, gwo_iterations=args.gwo_iterations)
    if args.clairvoyant_seeds is not None:
        cfg = replace(cfg, clairvoyant_seeds=args.clairvoyant_seeds)
    run_study(args.out, cfg, progress=not args.no_progress,
              write_gains=False if (args.no_write_gains or args.quick) else None,
              scheduler=args.scheduler, workers=args.workers)
    return 0


if __name__ == '__main__':
    sys.exit(main())
