# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The study: the paper's Tables 4 and 5 reproduced, explained and compared (``run_study``).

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
two references of :mod:`..sim.references`: a causal MPC without preview (a
causal reference, not a proven causal optimum) and a clairvoyant current
trajectory optimised with the whole road known (the best found, a local optimum,
not a bound).

Further causal references (an MPC whose road model is the class's spectrum, a clipped
LQR, a piecewise-linear policy search) and the headline law's share of the best of them
are added to a finished ``study.json`` by ``--causal-references-only``
(:mod:`.causal_references`), without rerunning the study.

The settings are :mod:`.config`'s; the cells (:mod:`.cells`: profile fits, pothole
fits, GWO runs, evaluation cells, MPC and clairvoyant runs) are independent, and each
runs on Dask distributed: an embedded local
cluster by default, or an existing cluster with ``--scheduler ADDRESS``; the
cells are deterministic, so the results are the same either way.
"""
from __future__ import annotations

import argparse
from dataclasses import asdict, replace
import json
import os
from pathlib import Path
import sys
import time
from typing import Any, Sequence

from mr_common import progress
from mr_common.outputs import check_output_dir
from mr_common.progress import Progress
from mr_common.provenance import file_sha256, source_revision
import numpy as np

from .cells import (clairvoyant_cell, clipped_cell, eval_cell, fit_pothole_cell,
                    fit_profile_cell, gains_cell, gwo_cell, mpc_eval_cell, mpc_tune_cell,
                    reduction_cell)
from .config import (CONTROLLERS, HEADLINE_LAW, METRICS, OURS_GAINS, PAPER_TABLES,
                     REFERENCE_ROADS, ROADS, StudyConfig)
from ..laws.controllers import DEFAULT_SKYHOOK_DAMPING
from ..laws.gains import default_gains_path, NODE_DEFAULT_PROFILE, write_gains_file
from ..laws.registry import RECOMMENDED

__all__ = ['run_study', 'main', 'write_outputs', 'update_full_vehicle', 'write_tuned_gains']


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
        write_report(out / 'report.md', study, {}, load_convergence(out))
    if write_gains if write_gains is not None else not cfg.quick:
        write_tuned_gains(default_gains_path(), study)
    shown.close()
    log(f'study written to {out}/ in {study["wall_s"]:.0f} s on '
        f'{study["engine"]["workers"]} Dask workers ({study["engine"]["kind"]})')
    return study


def inverse_weights_record() -> dict[str, str]:
    """Return the shipped Elman weights the loops use (file, SHA-256) and the revision."""
    from mr_inverse_model.weight_files import default_weights_path, weight_paths
    npz, _ = weight_paths(default_weights_path('elman'))
    return {'weights_file': Path(npz).name, 'weights_sha256': file_sha256(npz),
            'source_revision': source_revision()}


def full_vehicle_entry(out: Path, quick: bool, log=print) -> dict[str, Any]:
    """
    Run the full-vehicle section (:mod:`.full_vehicle_study`, in this process, not on Dask).

    Writes ``figures/full_vehicle_modal.png``; returns ``study.json``'s ``full_vehicle``.
    """
    from .full_vehicle import full_vehicle_study, FullVehicleStudyConfig, plot_modal_responses
    fv_cfg = FullVehicleStudyConfig.quick() if quick else FullVehicleStudyConfig()
    histories: dict = {}
    section = full_vehicle_study(fv_cfg, histories=histories)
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
    _rewrite_report(out)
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
    write_report(out / 'report.md', study, names, load_convergence(out))
    return names


def load_convergence(out: Path) -> dict[str, Any] | None:
    """Return ``OUT/clairvoyant_convergence.json`` (:mod:`.convergence`), or None."""
    from .convergence import FILE
    path = out / FILE
    return json.loads(path.read_text()) if path.is_file() else None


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
            cells = {c: reduction_cell(evals_r[p, road, c]['per_seed'], passive)
                     for c in CONTROLLERS}
            traces[road] = {c: evals_r[p, road, c]['trace'] for c in CONTROLLERS}
            for c in CONTROLLERS:
                cells[c]['mean_current_A'] = evals_r[p, road, c]['trace']['mean_current_A']
            checks[road] = evals_r[p, road, 'fuzzy_gwo']['fast_loop_relative_difference']
            if road in REFERENCE_ROADS:
                mpc = mpcs_r[p, road]
                cells['causal_mpc'] = reduction_cell(mpc['per_seed'], passive)
                cells['causal_mpc']['wall_s'] = mpc['wall_s']
                traces[road]['causal_mpc'] = mpc['trace']
                index = list(range(n_cv))
                per_seed = {m: np.concatenate([cvs_r[p, road, i]['per_seed'][m] for i in index])
                            for m in METRICS}
                cv = reduction_cell(per_seed, passive, index)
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
    parser.add_argument('--causal-references-only', action='store_true',
                        help="add only OUT/study.json's causal references (tuning seeds, then "
                             'evaluation seeds; 5 to 30 min per profile on a shared 2-core '
                             'host, mostly the spectrum MPC) and rewrite the report')
    parser.add_argument('--profiles', nargs='+', default=['paper_calibrated'],
                        help='profiles of --causal-references-only (default paper_calibrated)')
    parser.add_argument('--designs', nargs='+', default=None,
                        help='designs of --causal-references-only (default: all; the others '
                             "are kept; 'headline' alone redoes only the headline law's "
                             'variants)')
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
    if args.causal_references_only:
        return _causal_references_only(parser, args)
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


def _causal_references_only(parser: argparse.ArgumentParser, args: argparse.Namespace) -> int:
    """Run ``--causal-references-only``: add them to OUT/study.json, rewrite the report."""
    from .causal_references import DESIGNS, update_causal_references
    out = Path(args.out)
    if not (out / 'study.json').is_file():
        parser.error(f'{args.out}/study.json not found; run the whole study first')
    known = json.loads((out / 'study.json').read_text())['profiles']
    designs = tuple(args.designs or DESIGNS)
    for name, allowed, given in (('profile', known, args.profiles),
                                 ('design', DESIGNS + ('headline',), designs)):
        unknown = [g for g in given if g not in allowed]
        if unknown:
            parser.error(f"unknown {name} {unknown[0]!r}; choose from {', '.join(allowed)}")
    update_causal_references(out, tuple(args.profiles), tuple(d for d in designs if d in DESIGNS),
                             log=lambda m: print(m, flush=True))
    _rewrite_report(out)
    return 0


def _rewrite_report(out: Path) -> None:
    """Rewrite figures and report from OUT/study.json (the figures kept without traces)."""
    if (out / TRACES_FILE).is_file():
        write_outputs(out)
        return
    from .report import write_report  # a clone has the figures but not the traces
    study = json.loads((out / 'study.json').read_text())
    write_report(out / 'report.md', study,
                 {p.stem: p.name for p in (out / 'figures').glob('time_*.png')},
                 load_convergence(out))


if __name__ == '__main__':
    sys.exit(main())
