# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
r"""
Causal reference designs on the committed study's plants, and the headline law against them.

Added to ``results/study.json`` by ``run_study --causal-references-only`` (no rerun of
the study: the plant, pothole fit, causal-MPC settings, evaluation and tuning seeds and
passive runs are read from ``study.json``, as :mod:`.convergence` does). Per profile and
reference road, each design is tuned on the study's tuning seeds (never the evaluation
seeds) and then run on the evaluation seeds:

* ``spectrum_mpc`` -- the study's rollout MPC (:func:`..sim.references.mpc_batch`, its own
  tuned settings) with a road model that knows the road class: the Gaussian conditional of
  the ISO 8608 spectrum given the last :data:`ROAD_MEMORY` road increments
  (:func:`..sim.causal_laws.road_predictor`), either its mean or the expected cost over
  :data:`N_SCENARIOS` seeded continuations (chosen on the tuning seeds);
* ``clipped_lqr`` -- the discrete LQR of the linearised quarter car (damper force the
  input; states deflection, body velocity, tyre deflection, wheel velocity: what the
  plant node publishes), weights chosen from :data:`LQR_GRID`, the force held inside the
  damper's band and realised by the exact inverse;
* ``policy_search`` -- a clipped piecewise-linear feedback on the same four states, one
  gain row per skyhook quadrant (8 gains), tuned by the seeded grey wolf optimiser in a
  box holding the LQR's gains and the headline law's (both are members of the class),
  with the headline law's constraint (deflection and tyre load at most 99.5 % of passive
  on the tuning seeds).

Beside them: the headline law (band skyhook, the study's gains) through the exact inverse
(``headline_exact_inverse``: the same feedback kernel, gain rows (k_neg r, -c_sky/r, 0,
c_gnd/r)) and through the shipped Elman with a tanh band rule of a rate scale chosen
from :data:`SMOOTH_BAND_M_PER_S` on the tuning seeds (``headline_smooth_band``), to tell
the law from its inverse, and the same with its gains re-tuned under that rule by the
study's grey wolf search and budget (``headline_smooth_retuned``). A design not asked for is
kept from the profile's earlier entry (its cells and tuning), so one design can be redone
alone. The ``summary`` of each road says which design is best per seed and by how much,
and the headline law's share of the best causal reference.
"""
from __future__ import annotations

from dataclasses import asdict
import time
from typing import Any

import numpy as np

__all__ = ['causal_references_entry', 'update_causal_references', 'report_section',
           'DESIGNS', 'LQR_GRID', 'SMOOTH_BAND_M_PER_S']

DESIGNS = ('spectrum_mpc', 'clipped_lqr', 'policy_search')
#: Past road increments the spectrum road model reads; continuations it draws; their seed.
ROAD_MEMORY = 20
N_SCENARIOS = 8
ROAD_SEED = 8608
#: (q_deflection s^-4, q_tire (m/s^2/N)^2, rho (m/s^2/N)^2) tried for the clipped LQR.
LQR_GRID = tuple((qd, qt, rho) for qd in (0.0, 100.0, 1000.0, 3000.0, 10000.0)
                 for qt in (0.0, 1e-7, 1e-6, 1e-5) for rho in (1e-8, 1e-7, 1e-6, 1e-5))
#: Grey wolf search of the piecewise-linear law: pack, moves, seed; box half-width (x |K|).
POLICY_POPULATION, POLICY_ITERATIONS, POLICY_SEED, POLICY_BOX = 24, 50, 30, 0.5
#: Floor of each gain's box half-width (N/m, N s/m, N/m, N s/m).
POLICY_BOX_FLOOR = (1e4, 1e3, 1e4, 1e3)
#: Rate scales (m/s) of the tanh in the inverse's band rule tried for the headline law (the
#: audit's 5 mm/s among them); the one of lowest fitness on the tuning seeds is evaluated.
SMOOTH_BAND_M_PER_S = (0.002, 0.005, 0.01, 0.02)


def _context(study: dict[str, Any], profile: str, seeds_key: str):
    from .cells import study_roads
    from .config import StudyConfig
    from .convergence import study_plant
    c = study['config']
    cfg = StudyConfig(duration_s=c['duration_s'], settle_s=c['settle_s'], dt_s=c['dt_s'],
                      eval_seeds=tuple(c['eval_seeds']), tune_seeds=tuple(c['tune_seeds']))
    plant = study_plant(study, profile)
    pothole = study['profiles'][profile]['pothole_fit']

    def roads(road: str, which: str) -> np.ndarray:
        seeds = cfg.eval_seeds if which == 'eval' else cfg.tune_seeds
        return study_roads(road, plant.speed_m_per_s, seeds, cfg, pothole)
    return cfg, plant, roads


def _metrics(run: dict[str, np.ndarray], cfg) -> dict[str, np.ndarray]:
    from .cells import run_metrics
    return run_metrics(run, cfg)


def _feedback(plant, gains: np.ndarray, roads: np.ndarray, cfg) -> dict[str, np.ndarray]:
    from mr_damper_plant import kernels

    from ..laws.kernels import band_vector
    from ..sim.causal_laws import feedback_batch
    gains = np.ascontiguousarray(np.broadcast_to(np.asarray(gains, dtype=float).reshape(
        -1, 2, 4), (roads.shape[0], 2, 4)) if np.size(gains) == 8 else gains, dtype=float)
    acc, dfl, tire, cur = feedback_batch(gains, np.ascontiguousarray(roads),
                                         kernels.car_vector(plant.car, cfg.dt_s),
                                         kernels.damper_table(plant.damper.params),
                                         float(plant.damper.current_max_A), cfg.dt_s,
                                         band_vector(plant.damper))
    return {'body_acceleration': acc, 'deflection': dfl, 'tire_load': tire, 'current': cur}


def _rms3(run: dict[str, np.ndarray], cfg) -> np.ndarray:
    """RMS body acceleration, deflection, tyre load per run after the settle (batch, 3)."""
    s = int(round(cfg.settle_s / cfg.dt_s))
    return np.sqrt(np.stack([np.mean(run[k][:, s:] ** 2, axis=1) for k in
                             ('body_acceleration', 'deflection', 'tire_load')], axis=1))


def _fitness(figures: np.ndarray, passive: np.ndarray) -> float:
    """Return the headline law's tuning fitness (:func:`.cells.headline_fitness`) of one run."""
    from .cells import headline_fitness
    return float(headline_fitness(figures, passive)[0])


def _gain_names() -> tuple[str, ...]:
    from ..laws.registry import get_law
    return get_law('band_skyhook').gain_names


def headline_rows(gains: dict[str, float], ratio: float) -> np.ndarray:
    """Return the band skyhook's gains as the feedback kernel's rows (2, 4)."""
    row = [gains['negative_stiffness_N_per_m'] * ratio,
           -gains['skyhook_damping_N_s_per_m'] / ratio, 0.0,
           gains['groundhook_damping_N_s_per_m'] / ratio]
    return np.array([row, row])


def _tune_lqr(plant, roads, passive, cfg) -> dict[str, Any]:
    from ..sim.causal_laws import lqr_gain
    scores = []
    for qd, qt, rho in LQR_GRID:
        k = lqr_gain(plant.car, cfg.dt_s, qd, qt, rho)
        fig = _rms3(_feedback(plant, np.array([k, k]), roads, cfg), cfg).mean(axis=0)
        scores.append(_fitness(fig, passive))
    best = int(np.argmin(scores))
    qd, qt, rho = LQR_GRID[best]
    return {'q_deflection': qd, 'q_tire': qt, 'rho': rho, 'grid_fitness': scores,
            'grid': [list(g) for g in LQR_GRID],
            'gain': lqr_gain(plant.car, cfg.dt_s, qd, qt, rho).tolist()}


def _tune_policy(plant, roads, passive, lqr: np.ndarray, headline: np.ndarray, cfg
                 ) -> dict[str, Any]:
    """GWO over the 8 gains in a box holding the LQR's and the headline law's rows."""
    from ..tuning.gwo import grey_wolf_optimize
    half = POLICY_BOX * np.maximum(np.abs(lqr), POLICY_BOX_FLOOR)
    lower = np.tile(np.minimum(lqr, headline) - half, 2)
    upper = np.tile(np.maximum(lqr, headline) + half, 2)
    n_r = roads.shape[0]

    def fitness(wolves: np.ndarray) -> np.ndarray:
        gains = np.repeat(wolves.reshape(-1, 2, 4), n_r, axis=0)
        fig = _rms3(_feedback(plant, gains, np.tile(roads, (len(wolves), 1)), cfg), cfg)
        fig = fig.reshape(len(wolves), n_r, 3).mean(axis=1)
        return np.array([_fitness(f, passive) for f in fig])
    result = grey_wolf_optimize(fitness, lower, upper, population=POLICY_POPULATION,
                                iterations=POLICY_ITERATIONS, seed=POLICY_SEED)
    return {'gains': np.asarray(result.best_position).reshape(2, 4).tolist(),
            'fitness': float(result.best_fitness), 'history': result.history.tolist(),
            'population': POLICY_POPULATION, 'iterations': POLICY_ITERATIONS,
            'seed': POLICY_SEED, 'box_lower': lower.tolist(), 'box_upper': upper.tolist(),
            'wall_s': result.wall_s}


def _spectrum_road(study, profile, road, plant, cfg, settings, n_scenarios):
    from mr_damper_plant.roads import iso8608_gd_n0

    from ..sim.causal_laws import road_predictor
    pothole = study['profiles'][profile]['pothole_fit']
    gd = pothole['base_gd_n0_m3'] if road == 'pothole' else iso8608_gd_n0('C')
    pred, scen = road_predictor(gd, plant.speed_m_per_s, cfg.duration_s, cfg.dt_s,
                                settings.horizon, ROAD_MEMORY, max(n_scenarios, 1), ROAD_SEED)
    return pred, (scen if n_scenarios else np.zeros((1, settings.horizon)))


def _smooth_model(plant, cfg, scale: float):
    """Return the fast loop with the shipped Elman whose band rule's sign is a tanh."""
    from mr_inverse_model.runtime import load_inverse, QuasiStaticForceBand

    from ..sim.fast_loop import LoopModel
    sharp = load_inverse()
    band = QuasiStaticForceBand(sharp.force_band.coefficients, sharp.current_max_A, scale)
    return LoopModel(plant.car, plant.damper, load_inverse(force_band=band), dt_s=cfg.dt_s)


def _smooth_headline(plant, gains, roads, cfg, scale: float) -> np.ndarray:
    """Run the headline law with the shipped Elman, its band rule a tanh: (batch, 4)."""
    row = [gains[k] for k in _gain_names()]
    return _smooth_model(plant, cfg, scale).run('band_skyhook',
                                                np.tile(row, (roads.shape[0], 1)), roads,
                                                cfg.settle_s)


def _retune_smooth(plant, roads, passive, cfg, scale: float, study) -> dict[str, Any]:
    """GWO the headline law's gains with the tanh band rule, as the study tuned them."""
    from .cells import headline_fitness
    from .config import OURS_BOUNDS
    from ..sim.fast_loop import evaluate
    from ..tuning.gwo import grey_wolf_optimize
    model = _smooth_model(plant, cfg, scale)
    c = study['config']
    result = grey_wolf_optimize(
        lambda wolves: headline_fitness(evaluate(model, 'ours', wolves, roads, cfg.settle_s),
                                        passive), *OURS_BOUNDS, population=c['gwo_population'],
        iterations=c['gwo_iterations'], seed=c['gwo_seed'] + 1)
    return {'gains': dict(zip(_gain_names(), (float(v) for v in result.best_position))),
            'fitness': float(result.best_fitness), 'population': c['gwo_population'],
            'iterations': c['gwo_iterations'], 'seed': c['gwo_seed'] + 1,
            'rate_scale_m_per_s': scale, 'wall_s': result.wall_s}


def causal_references_entry(study: dict[str, Any], profile: str, designs=DESIGNS,
                            log=print, previous: dict[str, Any] | None = None
                            ) -> dict[str, Any]:
    """
    Tune and run the causal designs on ``profile``'s reference roads (see the module doc).

    Returns ``study.json``'s ``profiles[profile]['causal_references']``: ``settings``,
    ``tuning`` (per road the spectrum MPC's choice; the LQR and policy search, class C
    tuning seeds), ``roads`` (per road a cell per design, the headline law's variants and a
    ``summary``) and ``wall_s`` (s). Designs not in ``designs`` are taken from
    ``previous`` (the profile's earlier entry) where it has them.
    """
    from .config import METRICS, REFERENCE_ROADS
    from .cells import reduction_cell as _cell
    from ..sim.references import MpcSettings, run_currents, run_mpc

    t_all = time.perf_counter()
    cfg, plant, roads_of = _context(study, profile, 'eval')
    entry = study['profiles'][profile]
    settings = MpcSettings(**entry['causal_mpc_tuning']['settings'])
    tune_roads = roads_of('iso8608_C', 'tune')
    passive_tune = _rms3(run_currents(tune_roads, np.zeros_like(tune_roads), plant.car,
                                      plant.damper, cfg.dt_s), cfg).mean(axis=0)
    previous = previous or {'tuning': {}, 'roads': {}}
    tuning: dict[str, Any] = {'tuning_road_seeds': list(cfg.tune_seeds)}
    tuning.update({k: v for k, v in previous['tuning'].items() if k in DESIGNS
                   and k not in designs})
    if 'clipped_lqr' in designs or 'clipped_lqr' not in tuning:
        t0 = time.perf_counter()
        tuning['clipped_lqr'] = _tune_lqr(plant, tune_roads, passive_tune, cfg)
        tuning['clipped_lqr']['wall_s'] = time.perf_counter() - t0
    lqr = tuning['clipped_lqr']
    log(f'[{profile}] clipped LQR tuned: q_d {lqr["q_deflection"]:g}, q_t {lqr["q_tire"]:g}, '
        f'rho {lqr["rho"]:g}, K {np.round(lqr["gain"], 1).tolist()} ({lqr["wall_s"]:.0f} s)')
    if 'policy_search' in designs:
        tuning['policy_search'] = _tune_policy(
            plant, tune_roads, passive_tune, np.asarray(lqr['gain']),
            headline_rows(entry['gains']['ours'], plant.car.installation_ratio)[0], cfg)
        log(f'[{profile}] policy search: fitness {tuning["policy_search"]["fitness"]:.4f} '
            f'(LQR {min(lqr["grid_fitness"]):.4f}, {tuning["policy_search"]["wall_s"]:.0f} s)')
    gains = entry['gains']['ours']
    row = [gains[k] for k in _gain_names()]
    smooth_scores = [_fitness(_smooth_headline(plant, gains, tune_roads, cfg, scale)
                              .mean(axis=0)[:3], passive_tune) for scale in SMOOTH_BAND_M_PER_S]
    scale = SMOOTH_BAND_M_PER_S[int(np.argmin(smooth_scores))]
    tuning['headline_smooth_band'] = {'rate_scales_m_per_s': list(SMOOTH_BAND_M_PER_S),
                                      'fitness': smooth_scores, 'chosen_m_per_s': scale,
                                      'gains': row}
    retuned = _retune_smooth(plant, tune_roads, passive_tune, cfg, scale, study)
    tuning['headline_smooth_retuned'] = retuned
    log(f'[{profile}] headline law re-tuned with the {1e3 * scale:g} mm/s band rule: fitness '
        f'{retuned["fitness"]:.4f} (study gains {min(smooth_scores):.4f}; '
        f'{retuned["wall_s"]:.0f} s)')
    out_roads: dict[str, Any] = {}
    for road in REFERENCE_ROADS:
        cells = entry['roads'][road]
        passive = {m: np.asarray(cells['passive']['per_seed'][m]) for m in METRICS}
        ev = roads_of(road, 'eval')
        found: dict[str, Any] = {k: v for k, v in previous['roads'].get(road, {}).items()
                                 if k in DESIGNS and k not in designs}

        def add(name, run, wall, extra=None):
            cell = _cell(_metrics(run, cfg), passive)
            cell['wall_s'] = wall
            cell.update(extra or {})
            found[name] = cell
            log(f'[{profile}] {road} {name}: {cell["reduction_pct"]["rms_body_accel"]:+.2f} % '
                f'({wall:.0f} s)')
        if 'spectrum_mpc' in designs:
            t0 = time.perf_counter()
            road_tune = roads_of(road, 'tune')
            scores = {}
            for n_s in (0, N_SCENARIOS):
                run = run_mpc(road_tune, plant.car, plant.damper, settings, cfg.dt_s,
                              _spectrum_road(study, profile, road, plant, cfg, settings, n_s))
                scores[n_s] = float(_rms3(run, cfg)[:, 0].mean())
            n_best = min(scores, key=scores.get)
            tuning.setdefault('spectrum_mpc', {})[road] = {
                'tuning_rms_body_accel': {str(k): v for k, v in scores.items()},
                'n_scenarios': n_best, 'tuning_wall_s': time.perf_counter() - t0}
            t0 = time.perf_counter()
            run = run_mpc(ev, plant.car, plant.damper, settings, cfg.dt_s,
                          _spectrum_road(study, profile, road, plant, cfg, settings, n_best))
            add('spectrum_mpc', run, time.perf_counter() - t0,
                {'n_scenarios': n_best, 'road_memory': ROAD_MEMORY,
                 'settings': asdict(settings)})
        for name, rows in (('clipped_lqr', np.array([lqr['gain']] * 2)),
                           ('policy_search', np.asarray(tuning.get('policy_search', {})
                                                        .get('gains', np.nan)))):
            if name in designs:
                t0 = time.perf_counter()
                add(name, _feedback(plant, rows, ev, cfg), time.perf_counter() - t0,
                    {'gains': np.asarray(rows).tolist()})
        t0 = time.perf_counter()
        add('headline_exact_inverse',
            _feedback(plant, headline_rows(gains, plant.car.installation_ratio), ev, cfg),
            time.perf_counter() - t0)
        t0 = time.perf_counter()
        fig = _smooth_headline(plant, gains, ev, cfg, scale)
        smooth = _cell({'rms_body_accel': fig[:, 0], 'rms_deflection': fig[:, 1],
                        'rms_tire_load': fig[:, 2]}, passive)
        smooth.update({'wall_s': time.perf_counter() - t0,
                       'rate_scale_m_per_s': scale})
        found['headline_smooth_band'] = smooth
        fig = _smooth_headline(plant, retuned['gains'], ev, cfg, scale)
        found['headline_smooth_retuned'] = _cell(
            {'rms_body_accel': fig[:, 0], 'rms_deflection': fig[:, 1],
             'rms_tire_load': fig[:, 2]}, passive)
        found['headline_smooth_retuned'].update({'rate_scale_m_per_s': scale,
                                                 'gains': retuned['gains']})
        found['summary'] = summarise(cells, found)
        out_roads[road] = found
    return {'settings': {'road_memory': ROAD_MEMORY, 'n_scenarios_tried': [0, N_SCENARIOS],
                         'road_seed': ROAD_SEED,
                         'smooth_band_m_per_s': list(SMOOTH_BAND_M_PER_S),
                         'designs': [d for d in DESIGNS if d in designs or d in tuning],
                         'eval_seeds': list(cfg.eval_seeds)},
            'tuning': tuning, 'roads': out_roads, 'wall_s': time.perf_counter() - t_all}


def summarise(cells: dict[str, Any], found: dict[str, Any]) -> dict[str, Any]:
    """Best causal design per seed and overall, and the headline law's share of it."""
    from ..laws.registry import RECOMMENDED
    names = ['causal_mpc'] + [d for d in DESIGNS if d in found]
    per = {n: np.asarray((found.get(n) or cells[n])['per_seed']['rms_body_accel'])
           for n in names}
    passive = np.asarray(cells['passive']['per_seed']['rms_body_accel'])
    red = {n: 100.0 * (1.0 - v / passive) for n, v in per.items()}
    mean = {n: float(np.mean(v)) for n, v in red.items()}
    best = max(mean, key=mean.get)
    table = np.array([red[n] for n in names])
    order = np.argsort(-table, axis=0)
    headline = {k: np.asarray((cells[RECOMMENDED] if k == 'sharp' else found[key])
                              ['per_seed']['rms_body_accel'])
                for k, key in VARIANTS.items() if k == 'sharp' or key in found}
    share = {}
    for k, v in headline.items():
        r = 100.0 * (1.0 - v / passive)
        share[k] = {'reduction_pct': float(np.mean(r)),
                    'share_of_best_pct': float(100.0 * np.mean(r) / mean[best]),
                    'seeds_at_or_above_best': int(np.sum(r >= red[best] - 1e-12)),
                    'gap_pt_per_seed': (red[best] - r).tolist()}
    return {'designs': names, 'mean_reduction_pct': mean, 'best': best,
            'best_margin_pt': float(mean[best] - max(v for n, v in mean.items() if n != best)),
            'best_per_seed': [names[i] for i in order[0]],
            'margin_pt_per_seed': (table[order[0], range(table.shape[1])]
                                   - table[order[1], range(table.shape[1])]).tolist(),
            'headline': share}


def update_causal_references(out, profiles=('paper_calibrated',), designs=DESIGNS,
                             log=print) -> dict[str, Any]:
    """Add ``causal_references`` to ``OUT/study.json``'s ``profiles``; rewrite the report."""
    import json
    path = out / 'study.json'
    study = json.loads(path.read_text())
    for profile in profiles:
        entry = study['profiles'][profile]
        entry['causal_references'] = causal_references_entry(
            study, profile, designs, log, entry.get('causal_references'))
        path.write_text(json.dumps(study, indent=1))
    return study


_TITLES = {'causal_mpc': "rollout MPC, held road (the study's causal MPC)",
           'spectrum_mpc': 'rollout MPC, road model from the class spectrum',
           'clipped_lqr': 'clipped LQR (linearised car, exact inverse)',
           'policy_search': 'piecewise-linear feedback, grey wolf search (exact inverse)'}


#: The headline law's variants: summary key -> cell (``sharp`` is the study's own cell).
VARIANTS = {'sharp': 'ours', 'exact_inverse': 'headline_exact_inverse',
            'smooth_band': 'headline_smooth_band',
            'smooth_band_retuned': 'headline_smooth_retuned'}
_SHORT = {'causal_mpc': 'held-road MPC', 'spectrum_mpc': 'spectrum MPC',
          'clipped_lqr': 'clipped LQR', 'policy_search': 'piecewise-linear feedback'}
_HEADLINE = {'sharp': 'with the shipped Elman', 'exact_inverse': 'with the exact inverse',
             'smooth_band': 'with the Elman and a tanh band rule',
             'smooth_band_retuned': 'with the tanh band rule and re-tuned gains'}


def _verdict(s: dict[str, Any], cells: dict[str, Any], base: dict[str, Any]) -> str:
    """Say how far the headline law gets of the best causal design, and what holds it."""
    shares = s['headline']
    variants = {k: base['ours'] if k == 'sharp' else cells.get(key)
                for k, key in VARIANTS.items()}
    better = all(variants[k]['reduction_pct'][m] > 0.0 for k in shares
                 for m in ('rms_deflection', 'rms_tire_load'))
    top = max(shares, key=lambda k: shares[k]['share_of_best_pct'])
    reached = shares[top]['share_of_best_pct'] >= 100.0
    text = ("The headline law's share of the best causal design: " + '; '.join(
        f"{_HEADLINE[k]} {h['share_of_best_pct']:.1f} % (at or above it on "
        f"{h['seeds_at_or_above_best']} of {len(h['gap_pt_per_seed'])} seeds)"
        for k, h in shares.items()) + '. Deflection and tyre load of '
        + ('every variant are better than passive' if better else
           'some variant are worse than passive (table)') + '. ')
    if reached:
        return text + f'{_HEADLINE[top].capitalize()} it reaches the best causal design.'
    reason = ''
    if 'exact_inverse' in shares and 'policy_search' in s['mean_reduction_pct']:
        reason = (' Neither the inverse nor the gains close the gap: the law gets '
                  + ', '.join(f"{shares[k]['reduction_pct']:+.2f} % {_HEADLINE[k]}"
                              for k in shares if k != 'sharp')
                  + ', and the piecewise-linear feedback searched on the same inputs plus the '
                  f"tyre deflection {s['mean_reduction_pct']['policy_search']:+.2f} %.")
        if s['best'] == 'spectrum_mpc':
            reason += (' The best design also reads the last road increments (its road '
                       "model), which the headline law's inputs do not carry.")
    return text + 'No variant reaches it.' + reason


def report_section(study: dict[str, Any]) -> list[str]:
    """Return the report's section on the causal references (Markdown), from study.json."""
    found = {p: e['causal_references'] for p, e in study['profiles'].items()
             if 'causal_references' in e}
    if not found:
        return []
    lines = ['## Causal references and the headline law', '',
             'Every design is causal (it reads the present state and past road samples only; '
             "the two MPCs' rollouts also start from the damper's hysteretic state z, which "
             'only a simulation knows), '
             "is tuned on the study's tuning seeds and is run on its evaluation seeds; RMS "
             'body acceleration reduction against passive (%, mean over the seeds), with '
             'deflection and tyre load reductions. Computed on the plants of this study.json '
             '(`mr_suspension_control.study.causal_references`), reproduced by `nice -n 10 '
             'run_study --out results --causal-references-only --profiles '
             + ' '.join(found) + '`; wall times below are of a 2-core machine shared with '
             'other work.', '']
    for profile, entry in found.items():
        tun = entry['tuning']
        lqr = tun['clipped_lqr']
        for road, cells in entry['roads'].items():
            s = cells['summary']
            base = study['profiles'][profile]['roads'][road]
            lines += [f'### `{profile}`, `{road}` ({len(entry["settings"]["eval_seeds"])} '
                      'evaluation seeds)', '',
                      '| design | accel. (%) | deflection (%) | tyre load (%) | wall (s) |',
                      '|---|---|---|---|---|']
            for name in s['designs']:
                c = cells.get(name) or base[name]
                r = c['reduction_pct']
                wall = c.get('wall_s')
                lines.append(f'| {_TITLES[name]} | {r["rms_body_accel"]:+.2f} | '
                             f'{r["rms_deflection"]:+.2f} | {r["rms_tire_load"]:+.2f} | '
                             + (f'{wall:.0f}' if wall is not None else '') + ' |')
            scale = f'{1e3 * cells["headline_smooth_band"]["rate_scale_m_per_s"]:g} mm/s'
            for key, label in (('sharp', 'headline law (band skyhook, shipped Elman)'),
                               ('exact_inverse', 'headline law, exact inverse'),
                               ('smooth_band', f'headline law, Elman with a {scale} tanh band '
                                'rule'),
                               ('smooth_band_retuned', f'the same, gains re-tuned with the {scale}'
                                ' rule (tuning seeds)')):
                if key not in s['headline']:
                    continue
                cell = base['ours'] if key == 'sharp' else cells[VARIANTS[key]]
                r = cell['reduction_pct']
                lines.append(f'| {label} | {r["rms_body_accel"]:+.2f} | '
                             f'{r["rms_deflection"]:+.2f} | {r["rms_tire_load"]:+.2f} | |')
            counts = {n: s['best_per_seed'].count(n) for n in s['designs']}
            missing = [_SHORT[d] for d in DESIGNS if d not in s['designs']]
            lines += ['', f"Best causal design here: {_TITLES[s['best']]}, "
                      f"{s['mean_reduction_pct'][s['best']]:+.2f} %, "
                      f"{s['best_margin_pt']:.2f} pt above the next"
                      + (f" (not run on this profile: {', '.join(missing)})" if missing else '')
                      + '; best per seed: '
                      + ', '.join(f'{_SHORT[n]} on {v}' for n, v in counts.items() if v)
                      + ' of the seeds (margin over the second, per seed: '
                      + ', '.join(f'{m:.2f}' for m in s['margin_pt_per_seed']) + ' pt).', '',
                      _verdict(s, cells, base), '']
        sm = tun.get('spectrum_mpc', {})
        lines += [f'Tuning (`{profile}`): clipped LQR weights q_d {lqr["q_deflection"]:g} '
                  f's^-4, q_t {lqr["q_tire"]:g}, rho {lqr["rho"]:g} (grid of '
                  f'{len(lqr["grid_fitness"])}), gain K = '
                  + ', '.join(f'{v:.0f}' for v in lqr['gain'])
                  + ' on (deflection m, body velocity m/s, tyre deflection m, wheel velocity '
                  'm/s)' + ''.join(
                      f'; spectrum MPC on `{road}`: {v["n_scenarios"]} sampled continuations '
                      "(0 is the conditional mean road alone), chosen by the tuning seeds' "
                      'RMS body acceleration ('
                      + ', '.join(f'{k}: {x:.4f}' for k, x in v['tuning_rms_body_accel'].items())
                      + ' m/s²)'
                      for road, v in sm.items())
                  + (f"; policy search fitness {tun['policy_search']['fitness']:.4f} "
                     f"against the LQR's {min(lqr['grid_fitness']):.4f} (the table: on the "
                     'evaluation seeds)' if 'policy_search' in tun else '')
                  + ("; the headline law's tanh band rule rate scale chosen from "
                     + ', '.join(f'{1e3 * v:g}' for v in
                                 tun['headline_smooth_band']['rate_scales_m_per_s'])
                     + ' mm/s by the same fitness ('
                     + ', '.join(f'{v:.4f}' for v in tun['headline_smooth_band']['fitness'])
                     + ')' if 'headline_smooth_band' in tun else '') + '.', '']
    return lines
