# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``calibrate_damper``: from one bench record to a damper profile the graph runs.

``calibrate_damper --record FILE --out DIR [--quick]`` runs, in order:

1. **identify** -- ``identify_damper`` on the record (both families, held-out tail 30 %),
2. **validate** -- ``validate_damper`` of that file on the whole record,
3. **inverse** -- ``train_inverse``'s training with data from that damper's plant
   (:func:`mr_inverse_model.training.pipeline.run_training`, force tracking by road class),
4. **tune** -- grey-wolf tuning of the recommended law (:func:`.tune_gwo.tune`, deflection
   and tyre load held to passive's) on that damper with that inverse,
5. **check** -- passive, on-off skyhook (at the damper's largest command) and the tuned law
   on the fused loop over the study's evaluation roads (class C, seeds 100-111),
6. **profile** -- ``DIR`` as a damper profile (:mod:`mr_common.damper_profile`): damper,
   inverse, gains, the reports under ``reports/`` and ``report.md``, one page with the
   figures; ``run_graph --profile DIR`` runs it.

Each stage writes into ``DIR/.work/<stage>.partial`` and renames it to ``DIR/.work/<stage>``
when done, then a stamp with the SHA-256 of its inputs (the files it reads and its
settings) and of its outputs. A rerun skips every stage whose stamp matches, so an
interrupted run resumes at the stage it was in. The vehicle is a profile of the shipped
gains file (``--vehicle-profile``, default ``as_printed``: the paper's quarter car at
installation ratio 1). ``--quick`` is a small budget for tests and previews (its figures
are not the profile's real quality). Bad input: one line on stderr, exit 2.
"""
from __future__ import annotations

import argparse
from contextlib import redirect_stdout
from dataclasses import dataclass, replace
import hashlib
import io
import json
import os
from pathlib import Path
import shutil
import sys
import time
from typing import Any, Callable, Sequence

from mr_common import progress
from mr_common import runner
from mr_common.damper_profile import (assemble_profile, atomic_write_text, GAINS_FILE,
                                      ProfileError)
from mr_common.progress import Progress
from mr_common.provenance import file_sha256, source_revision
from mr_damper_plant.params import load_damper, load_quarter_car, ParameterError
from mr_damper_plant.roads import make_road
from mr_damper_plant.spencer import damper_for
import numpy as np

from .tune_gwo import tune
from ..laws.gains import tuned_defaults, write_gains_file
from ..laws.registry import get_law, RECOMMENDED
from ..sim.fast_loop import evaluate, LoopModel

__all__ = ['Budget', 'BUDGETS', 'STAGES', 'calibrate', 'main']

#: Stages in order, each with its share of the work (about its wall time in s at the full
#: budget here, so the progress line's time left means something; a skipped stage counts).
STAGES = {'identify': 60, 'validate': 5, 'inverse': 800, 'tune': 200, 'check': 20,
          'profile': 1}
#: Roads of the check: the study's evaluation cell.
CHECK_SEEDS = tuple(range(100, 112))


@dataclass(frozen=True)
class Budget:
    """How much work each stage does (the full budget fits 30 min on 2 shared cores)."""

    identify_quick: bool = False
    epochs: int = 250
    data_duration_s: float | None = None   #: None: the recipe's
    class_duration_s: float = 10.0
    wolves: int = 30                       #: the study's GWO budget
    iterations: int = 100
    tune_seeds: tuple[int, ...] = (0, 1, 2)
    tune_duration_s: float = 11.0
    check_seeds: tuple[int, ...] = CHECK_SEEDS
    check_duration_s: float = 11.0
    plots: bool = True


BUDGETS = {'full': Budget(),
           'quick': Budget(identify_quick=True, epochs=5, data_duration_s=2.0,
                           class_duration_s=1.0, wolves=4, iterations=2, tune_seeds=(0,),
                           tune_duration_s=2.0, check_seeds=(100, 101), check_duration_s=2.0,
                           plots=False)}


class Stage:
    """One resumable stage: its folder, its stamp, and whether its inputs changed."""

    def __init__(self, work: Path, name: str, inputs: dict[str, Any]) -> None:
        self.name = name
        self.dir = work / name
        self.partial = work / f'{name}.partial'
        self.stamp = work / f'{name}.json'
        self.key = hashlib.sha256(json.dumps(inputs, sort_keys=True).encode()).hexdigest()

    def done(self) -> bool:
        """Return True if this stage's stamp matches its inputs and its outputs are intact."""
        try:
            stamp = json.loads(self.stamp.read_text())
        except (OSError, ValueError):
            return False
        return (stamp.get('key') == self.key and self.dir.is_dir()
                and all(file_sha256(self.dir / n) == h for n, h in stamp['outputs'].items()))

    def begin(self) -> Path:
        """Return an empty folder for the stage's outputs (an earlier partial one removed)."""
        for path in (self.partial, self.dir):
            shutil.rmtree(path, ignore_errors=True)
        self.stamp.unlink(missing_ok=True)
        self.partial.mkdir(parents=True)
        return self.partial

    def finish(self) -> None:
        """Move the outputs into place, then stamp them (the stamp is the commit)."""
        os.replace(self.partial, self.dir)
        outputs = {p.relative_to(self.dir).as_posix(): file_sha256(p)
                   for p in sorted(self.dir.rglob('*')) if p.is_file()}
        atomic_write_text(self.stamp, json.dumps({'key': self.key, 'outputs': outputs},
                                                 indent=2) + '\n')


def _quiet(call: Callable[[], int], what: str) -> None:
    """Run a console entry point with its output kept; raise ValueError if it fails."""
    out = io.StringIO()
    err = io.StringIO()
    stderr = sys.stderr
    try:
        sys.stderr = err
        with redirect_stdout(out):
            rc = call()
    finally:
        sys.stderr = stderr
    if rc != 0:
        raise ValueError(f'{what} failed: {" ".join(err.getvalue().split()) or out.getvalue()}')


def _identify(stage: Stage, record: Path, budget: Budget, seed: int) -> None:
    from mr_damper_plant.identification import identify
    out = stage.begin()
    argv = ['--data', str(record), '--out', str(out / 'damper.yaml'), '--holdout', 'tail:0.3',
            '--model', 'both', '--seed', str(seed)]
    argv += ['--quick'] if budget.identify_quick else ['--plot', str(out / 'plots')]
    _quiet(lambda: identify.main(argv), 'identify_damper')
    stage.finish()


def _validate(stage: Stage, record: Path, damper: Path) -> None:
    from mr_damper_plant.identification import validate
    out = stage.begin()
    _quiet(lambda: validate.main(['--damper', str(damper), '--data', str(record), '--out',
                                  str(out / 'validate.json')]), 'validate_damper')
    stage.finish()


def _inverse(stage: Stage, damper: Path, budget: Budget, seed: int) -> None:
    from mr_inverse_model.training.pipeline import run_training

    from .train_inverse import law_command
    out = stage.begin()
    report = run_training(out, epochs=budget.epochs, seed=seed,
                          duration_s=budget.data_duration_s, plots=budget.plots,
                          progress=False, class_duration_s=budget.class_duration_s,
                          law_command=law_command, closed_loop=None,
                          damper_params=load_damper(damper))
    report['damper'].update(file=damper.name, sha256=file_sha256(damper))
    (out / 'report.json').write_text(json.dumps(report, indent=2) + '\n')
    stage.finish()


def _vehicle(vehicle_profile: str):
    defaults = tuned_defaults(None, vehicle_profile)
    car = replace(load_quarter_car(), installation_ratio=defaults.installation_ratio or 1.0)
    return defaults, car, defaults.speed_m_per_s or 20.0


def _tune(stage: Stage, damper: Path, weights: Path, budget: Budget, seed: int,
          vehicle_profile: str) -> None:
    from mr_inverse_model.runtime import load_inverse
    out = stage.begin()
    defaults, car, speed = _vehicle(vehicle_profile)
    dmp = damper_for(load_damper(damper))
    model = LoopModel(car, dmp, load_inverse(weights))
    roads = np.atleast_2d(make_road('iso8608_C', speed, budget.tune_duration_s, 1e-3,
                                    list(budget.tune_seeds)))
    t0 = time.perf_counter()
    gains, result = tune(RECOMMENDED, model, roads, defaults.laws[RECOMMENDED], 1.0 if
                         budget.tune_duration_s > 2.0 else 0.5, budget.wolves,
                         budget.iterations, seed, keep_passive=True)
    laws = {name: dict(g) for name, g in defaults.laws.items() if get_law(name).in_node}
    laws[RECOMMENDED] = gains
    laws['skyhook'] = {'on_current_A': float(dmp.current_max_A)}  # "on" = the largest command
    write_gains_file(out / GAINS_FILE, {'damper': {
        'speed_m_per_s': float(speed), 'installation_ratio': float(car.installation_ratio),
        'laws': laws}}, 'damper', header=f'calibrate_damper: {RECOMMENDED} tuned on '
        f'{damper.name} ({budget.wolves} wolves x {budget.iterations} iterations, road seeds '
        f'{list(budget.tune_seeds)}, fitness {result.best_fitness:.5f} m/s^2); skyhook on at '
        'the damper maximum')
    (out / 'tune.json').write_text(json.dumps({
        'law': RECOMMENDED, 'gains': gains, 'best_fitness_m_per_s2': result.best_fitness,
        'wolves': budget.wolves, 'iterations': budget.iterations,
        'tune_seeds': list(budget.tune_seeds), 'duration_s': budget.tune_duration_s,
        'wall_s': time.perf_counter() - t0}, indent=2) + '\n')
    stage.finish()


def _check(stage: Stage, damper: Path, weights: Path, gains_file: Path, budget: Budget) -> None:
    from mr_inverse_model.runtime import load_inverse
    out = stage.begin()
    tuned = tuned_defaults(str(gains_file), 'damper')
    car = replace(load_quarter_car(), installation_ratio=tuned.installation_ratio)
    model = LoopModel(car, damper_for(load_damper(damper)), load_inverse(weights))
    roads = np.atleast_2d(make_road('iso8608_C', tuned.speed_m_per_s, budget.check_duration_s,
                                    1e-3, list(budget.check_seeds)))
    settle = 1.0 if budget.check_duration_s > 2.0 else 0.5
    figures = {}
    for law in ('passive', 'skyhook', RECOMMENDED):
        entry = get_law(law)
        params = (entry.gain_vector(tuned.laws[law])[None] if entry.gains
                  else np.zeros((1, 0)))
        row = evaluate(model, law, params, roads, settle)[0]
        figures[law] = {'rms_body_accel_m_per_s2': float(row[0]),
                        'rms_deflection_m': float(row[1]), 'rms_tire_load_N': float(row[2]),
                        'mean_command': float(row[3])}
    passive = figures['passive']
    for entry in figures.values():
        entry['reduction_vs_passive_pct'] = {
            k: 100.0 * (1.0 - entry[k] / passive[k])
            for k in ('rms_body_accel_m_per_s2', 'rms_deflection_m', 'rms_tire_load_N')}
    (out / 'check.json').write_text(json.dumps({
        'road': 'iso8608_C', 'seeds': list(budget.check_seeds),
        'duration_s': budget.check_duration_s, 'settle_s': settle,
        'speed_m_per_s': tuned.speed_m_per_s, 'installation_ratio': tuned.installation_ratio,
        'loop': 'fused (sim.fast_loop), the inverse in the loop', 'laws': figures},
        indent=2) + '\n')
    if budget.plots:
        from .calibrate_report import plot_check
        plot_check(figures, out / 'check.png')
    stage.finish()


def calibrate(record: str | Path, out: str | Path, budget: Budget = BUDGETS['full'],
              seed: int = 0, vehicle_profile: str = 'as_printed',
              show_progress: bool = True) -> dict:
    """
    Run (or resume) every stage; return what ``report.md`` says, as a dict.

    Parameters
    ----------
    record : str or Path
        The bench record (``identify_damper``'s formats).
    out : str or Path
        The profile folder to write.
    budget : Budget
        Work per stage.
    seed : int
        Seed of identification starts, training and the optimiser.
    vehicle_profile : str
        Profile of the shipped gains file giving speed and installation ratio.
    show_progress : bool
        Show one progress line (or bar) per stage.

    """
    from .calibrate_report import write_report
    record = Path(record)
    out = Path(out)
    record_sha = file_sha256(record)
    if not record_sha:
        raise ValueError(f'{record}: no such readable record; give a bench record .csv or '
                         '.csv.gz')
    _vehicle(vehicle_profile)  # a bad profile name fails here, before any work
    work = out / '.work'
    work.mkdir(parents=True, exist_ok=True)
    settings = dict(vars(budget), seed=seed, vehicle_profile=vehicle_profile)
    started = time.perf_counter()
    ran: dict[str, str] = {}
    timings: dict[str, float] = {}
    with Progress('calibrate_damper', 'stages', sum(STAGES.values()), 'work units',
                  enabled=show_progress) as shown:

        def run(name: str, inputs: dict, body: Callable[[Stage], None]) -> Stage:
            stage = Stage(work, name, {'settings': settings, **inputs})
            shown.stage(name)
            t0 = time.perf_counter()
            if stage.done():
                ran[name] = 'skipped (inputs unchanged)'
            else:
                body(stage)
                ran[name] = 'ran'
            timings[name] = time.perf_counter() - t0
            shown.update(STAGES[name], f'{name} {ran[name]}')
            return stage

        ident = run('identify', {'record': record_sha},
                    lambda s: _identify(s, record, budget, seed))
        damper = ident.dir / 'damper.yaml'
        ins = {'damper': file_sha256(damper)}
        val = run('validate', {'record': record_sha, **ins},
                  lambda s: _validate(s, record, damper))
        inv = run('inverse', ins, lambda s: _inverse(s, damper, budget, seed))
        weights = inv.dir / 'elman_default'
        # Both files: the JSON carries the state model and the band the run time uses.
        ins = dict(ins, weights=file_sha256(inv.dir / 'elman_default.npz'),
                   weights_json=file_sha256(inv.dir / 'elman_default.json'))
        tun = run('tune', ins, lambda s: _tune(s, damper, weights, budget, seed,
                                               vehicle_profile))
        gains = tun.dir / GAINS_FILE
        ins = dict(ins, gains=file_sha256(gains))
        chk = run('check', ins, lambda s: _check(s, damper, weights, gains, budget))
        shown.stage('profile')
        summary = write_report(out, ident.dir, val.dir, inv.dir, tun.dir, chk.dir, record,
                               record_sha, ran, timings, time.perf_counter() - started,
                               budget)
        reports = {p.relative_to(d).as_posix().replace('/', '_'): p
                   for d in (ident.dir, val.dir, inv.dir, tun.dir, chk.dir)
                   for p in sorted(d.rglob('*')) if p.is_file()
                   and p.suffix in ('.json', '.png') and p.name not in (
                       'elman_default.json', 'bp_default.json')}
        reports['report.md'] = out / '.work' / 'report.md'
        shutil.copyfile(out / '.work' / 'report.md', out / 'report.md')  # before the manifest
        assemble_profile(out, damper, weights, gains, 'damper', reports=reports,
                         inputs={'record': record_sha, 'record_file': record.name},
                         notes={'command': summary['command'],
                                'source_revision': source_revision()})
        shown.update(STAGES['profile'], 'written')
    return summary


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point ``calibrate_damper``."""
    runner.interrupt_on_sigint()
    parser = argparse.ArgumentParser(
        prog='calibrate_damper',
        description='From one bench record to a damper profile: identify, validate, train the '
                    'inverse, tune the recommended law, check, write the profile folder and '
                    'report.md. Resumable: a rerun skips the stages already done.')
    parser.add_argument('--record', required=True, type=Path,
                        help='the bench record (.csv or .csv.gz, identify_damper columns)')
    parser.add_argument('--out', required=True, type=Path, help='the profile folder to write')
    parser.add_argument('--quick', action='store_true',
                        help='a tiny budget for tests and previews (minutes, not the quality '
                             'of a real profile)')
    parser.add_argument('--seed', type=int, default=0, help='seed of every stage (default 0)')
    parser.add_argument('--vehicle-profile', default='as_printed',
                        help='profile of the shipped gains file for speed and installation '
                             'ratio (default as_printed: the paper quarter car, ratio 1)')
    progress.add_argument(parser)
    args = parser.parse_args(argv)
    if args.seed < 0:
        parser.error(f'--seed must be >= 0, got {args.seed}')
    if not args.record.is_file():
        print(f'calibrate_damper: error: --record {args.record}: no such file; give a bench '
              'record .csv or .csv.gz', file=sys.stderr)
        return 2
    if args.out.exists() and not args.out.is_dir():
        print(f'calibrate_damper: error: --out {args.out} is a file; give a folder',
              file=sys.stderr)
        return 2
    try:
        summary = calibrate(args.record, args.out, BUDGETS['quick' if args.quick else 'full'],
                            args.seed, args.vehicle_profile, not args.no_progress)
    except (ValueError, OSError, ProfileError, ParameterError) as exc:
        print(f'calibrate_damper: error: {" ".join(str(exc).split())}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f'calibrate_damper: interrupted; the stages done are kept: rerun the same '
              f'command to resume ({args.out})', file=sys.stderr)
        return 130
    print(json.dumps(summary['figures'], indent=2))
    print(f'calibrate_damper: wrote the profile {args.out} in {summary["wall_s"]:.0f} s '
          f'(stages: {", ".join(f"{k} {v}" for k, v in summary["stages"].items())}); run it '
          f'with run_graph --profile {args.out}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
