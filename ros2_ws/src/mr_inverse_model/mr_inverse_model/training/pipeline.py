# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
One training run of the inverse models end to end: data, both fits, evaluation, files.

:func:`run_training` generates the recipe's data, trains BP then Elman
(:mod:`.train`), evaluates both (:func:`evaluate_models`) and writes
``elman_default.{npz,json}``, ``bp_default.{npz,json}``, ``report.json`` and the
figures (:mod:`.figures`); :func:`run_evaluation` re-evaluates weights already
written. The control laws of law-driven data and the closed-loop comparison are
the control package's: they come in as arguments (``law_command``,
``closed_loop``), so this package never imports the one that depends on it.

Evaluation (:func:`evaluate_models`)
------------------------------------
Beside the paper's RMS current error on the test set: the current error
weighted by |dF/dI| and per |dF/dI| band; force tracking on every ISO 8608
class A-E at 10-30 m/s (``by_road_class``, ``force_tracking_relative_by_class``);
and the closed-loop loss of the recommended law against an exact inverse
(:mod:`.closed_loop`). Goals: force tracking at most ``FORCE_TRACKING_GOAL``
of the RMS requested force on every class, closed-loop loss at most
``CLOSED_LOOP_GOAL_POINTS``.

Shipped default (``train_inverse --out DIR``: 3-10-1 networks, the ``wide``
recipe, seed 0, 250 epochs, 11 min on the shared 2-core development machine,
4 min of it data): figures in ``weights/report.json``; they are reproduced
without training by ``train_inverse --out COPY --evaluate-only``. The
paper's 0.0236 A is not reached: the error sits where the force barely
depends on the current (|dF/dI| below 100 N/A, 15 % of the test samples).
"""
from __future__ import annotations

import json
from pathlib import Path
import platform
import time
from typing import Callable

from mr_common.progress import Progress
from mr_damper_plant import DamperParams, load_damper
from mr_damper_plant.spencer import damper_for
import torch

from .dataset import (combined_hash, DEFAULT_RECIPE, generate_dataset, generate_split,
                      InverseDataset, LawCommand, RECIPES)
from .evaluation import class_splits, evaluate_by_road_class, evaluate_weights
from .figures import plot_report
from .networks import HIDDEN_UNITS, Normalisation
from .train import (DEFAULT_EPOCHS, DEFAULT_SENSITIVITY_WEIGHT, network_weights, sample_weights,
                    train_bp, train_elman, TrainingConfig)
from ..state_model import state_model_for
from ..weight_files import ForceBandCoefficients, InverseWeights, load_weights, save_weights

__all__ = ['FORCE_TRACKING_GOAL', 'CLOSED_LOOP_GOAL_POINTS', 'CLASS_DURATION_S',
           'ClosedLoop', 'evaluate_models', 'run_training', 'run_evaluation']

#: ``closed_loop(weights)``: the closed-loop comparison of one model against an exact
#: inverse (a dict with ``loss_points``); the control package's
#: :func:`mr_suspension_control.sim.inverse_cost.closed_loop_loss` with its settings bound.
ClosedLoop = Callable[[InverseWeights], dict]
#: Goal of the force tracking on every road class: RMS error / RMS requested force.
FORCE_TRACKING_GOAL = 0.03
#: Goal of the closed-loop difference to the exact inverse (percentage points).
CLOSED_LOOP_GOAL_POINTS = 0.1
#: Length (s) of every per-class evaluation run.
CLASS_DURATION_S = 10.0
#: Notes of the report.
NOTES = [
    "Headline figures are the network alone, clamped to [0, I_max] (the paper's "
    'measure); with_force_band applies the run-time band rules.',
    'The error concentrates where the current hardly shows in the force: |stroke rate| '
    '< 0.01 m/s (hysteretic variable not settled after a reversal) and the first '
    'milliseconds after a current change; see rms_current_error_by_stroke_rate.',
    'The band rules set requests below the settled (quasi-static) 0 A force to 0 A; just '
    'after a reversal the real 0 A force is lower, so on this test set they override the '
    'current that drove the data in band_zero_fraction of the samples. That raises the '
    'current error but barely the force-tracking error, because there the force hardly '
    'depends on the current.',
    'sensitivity_weighted_current_error_A weights every squared current error by |dF/dI| '
    '(the force change per ampere over the step of that sample, from the true hysteretic '
    'state); '
    'rms_current_error_by_sensitivity splits the error by |dF/dI| band.',
    'by_road_class: the test figures on ISO 8608 classes A-E at 10, 20 and 30 m/s and both '
    'installation ratios (class_evaluation), road seeds no recipe uses; '
    'force_tracking_relative_by_class = RMS force-tracking error / RMS requested force.',
    'closed_loop_loss_vs_exact_inverse_points: the recommended law (gains of the '
    'paper_calibrated profile) on class C roads, RMS body-acceleration reduction against '
    'passive with the exact inverse of the damper model minus that with the network '
    '(closed_loop).',
]
#: Paper's reported test RMS current errors (A).
PAPER_RMS_A = {'elman': 0.0236, 'bp': 0.0301}


def _public(figures: dict) -> dict:
    return {k: v for k, v in figures.items() if k != 'arrays'}


def evaluate_models(weights: dict[str, InverseWeights], test: InverseDataset,
                    damper_params: DamperParams, class_duration_s: float = CLASS_DURATION_S,
                    closed_loop: ClosedLoop | None = None,
                    progress: Progress | None = None) -> dict:
    """
    Every figure of every model: test set, road classes A-E, closed loop against the exact inverse.

    Parameters
    ----------
    weights : dict
        ``{'elman': InverseWeights, 'bp': InverseWeights}``.
    test : InverseDataset
        The recipe's test split.
    damper_params : DamperParams
        The damper the data came from.
    class_duration_s : float
        Length (s) of every per-class run (:func:`~.evaluation.evaluate_by_road_class`).
    closed_loop : ClosedLoop, optional
        The closed-loop comparison against an exact inverse; None: not measured (its
        figures are then None).
    progress : Progress, optional
        Counts three steps per model (test set, road classes, closed loop).

    Returns
    -------
    dict
        Per model: :func:`~.evaluation.evaluate_weights`' figures (with
        ``arrays``), ``by_road_class``, ``force_tracking_relative_by_class``,
        ``closed_loop_loss_vs_exact_inverse_points`` and ``closed_loop`` (its details).

    """
    shown = Progress('', '', enabled=False) if progress is None else progress
    shown.add_total(3 * len(weights))
    shown.stage('evaluation: the road-class runs')
    shared = class_splits(class_duration_s, damper_params)
    results = {}
    for name, model in weights.items():
        shown.stage(f'evaluation: {name} on the test set')
        figures = evaluate_weights(model, test, damper_params)
        shown.update(1)
        shown.stage(f'evaluation: {name} on road classes A-E')
        by_class = evaluate_by_road_class(model, class_duration_s, damper_params, splits=shared)
        figures['by_road_class'] = by_class['by_road_class']
        figures['force_tracking_relative_by_class'] = by_class['force_tracking_relative_by_class']
        shown.update(1)
        shown.stage(f'evaluation: {name} in the closed loop')
        loop = closed_loop(model) if closed_loop is not None else None
        shown.update(1)
        figures['closed_loop_loss_vs_exact_inverse_points'] = \
            loop['loss_points'] if loop is not None else None
        figures['closed_loop'] = loop
        results[name] = figures
    results['class_scenarios'] = by_class['scenarios']
    return results


def _evaluation_report(results: dict, class_duration_s: float) -> dict:
    """Return the report's evaluation part (everything :func:`evaluate_models` measured)."""
    elman, bp = results['elman'], results['bp']
    improvement = 1.0 - elman['rms_current_error_A'] / bp['rms_current_error_A']
    worst = max(elman['force_tracking_relative_by_class'].values())
    loop_points = elman['closed_loop_loss_vs_exact_inverse_points']
    return {
        'elman': _public(elman),
        'bp': _public(bp),
        'clamped_fraction': elman['clamped_fraction'],
        'clamped_fraction_of': 'elman (the shipped default); bp: bp.clamped_fraction',
        'closed_loop_loss_vs_exact_inverse_points':
            elman['closed_loop_loss_vs_exact_inverse_points'],
        'closed_loop_loss_of': 'elman (the shipped default); bp: '
                               'bp.closed_loop_loss_vs_exact_inverse_points',
        'elman_improvement_over_bp': improvement,
        'paper': {'elman.rms_current_error_A': PAPER_RMS_A['elman'],
                  'bp.rms_current_error_A': PAPER_RMS_A['bp'],
                  'elman_improvement_over_bp': 0.2159},
        'goal': {
            'elman_at_or_below_paper': bool(elman['rms_current_error_A']
                                            <= PAPER_RMS_A['elman']),
            'elman_better_than_bp': bool(elman['rms_current_error_A']
                                         < bp['rms_current_error_A']),
            'force_tracking_relative_max': FORCE_TRACKING_GOAL,
            'elman_force_tracking_within_goal_every_class': bool(worst <= FORCE_TRACKING_GOAL),
            'closed_loop_loss_max_points': CLOSED_LOOP_GOAL_POINTS,
            'elman_closed_loop_within_goal': None if loop_points is None else bool(
                abs(loop_points) <= CLOSED_LOOP_GOAL_POINTS),
        },
        'class_evaluation': {'run_duration_s': float(class_duration_s),
                             'scenarios': results['class_scenarios']},
        'notes': NOTES,
    }


def run_training(out: str | Path, epochs: int = DEFAULT_EPOCHS, seed: int = 0,
                 duration_s: float | None = None, plots: bool = True, progress: bool = True,
                 threads: int = 1, hidden_units: int = HIDDEN_UNITS,
                 sensitivity_weight: float = DEFAULT_SENSITIVITY_WEIGHT,
                 recipe_name: str = DEFAULT_RECIPE, class_duration_s: float = CLASS_DURATION_S,
                 law_command: LawCommand | None = None,
                 closed_loop: ClosedLoop | None = None,
                 damper_params: DamperParams | None = None) -> dict:
    """
    Generate data, train both networks, evaluate, write weights, figures and report.json.

    Parameters
    ----------
    out : str or Path
        Output directory.
    epochs, seed : int
        Training epochs of each network and the training seed.
    duration_s : float, optional
        Length of every data run (s); None: the recipe's default.
    plots, progress : bool
        Write the figures; show the progress of the data, of each network's epochs and of
        the evaluation (:class:`mr_common.progress.Progress`).
    threads : int
        torch CPU threads.
    hidden_units : int
        H of both 3-H-1 networks (the paper's 10).
    sensitivity_weight : float
        Blend of the force-relative loss weight (:func:`sample_weights`; 0: the paper's MSE).
    recipe_name : str
        Key of :data:`~.dataset.RECIPES`.
    class_duration_s : float
        Length of every per-class evaluation run (s).
    law_command : LawCommand, optional
        Commands of the recipe's law-driven runs (:func:`~.dataset.generate_split`).
    closed_loop : ClosedLoop, optional
        The closed-loop comparison (:func:`evaluate_models`).
    damper_params : DamperParams, optional
        The damper of the data's plant, either family; None: the paper's Table 2.

    Returns
    -------
    dict
        The report (also written to ``out/report.json``).

    """
    if epochs < 1:
        raise ValueError(f'epochs must be >= 1, got {epochs}')
    if recipe_name not in RECIPES:
        raise ValueError(f'recipe must be one of {sorted(RECIPES)}, got {recipe_name!r}')
    started = time.perf_counter()
    torch.set_num_threads(int(threads))
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    damper_params = load_damper() if damper_params is None else damper_params
    make_recipe = RECIPES[recipe_name]
    recipe = make_recipe() if duration_s is None else make_recipe(duration_s)
    with Progress('train_inverse', 'data', 0, 'runs', enabled=progress) as shown:
        splits = generate_dataset(recipe, damper_params, law_command, shown)
    data_hash = combined_hash(splits)
    train, validation, test = splits['train'], splits['validation'], splits['test']
    norm = Normalisation.fit(train.inputs(), train.current_A)
    band = ForceBandCoefficients.from_band(damper_for(damper_params).quasi_static_band())
    loss_weights = (sample_weights(train, sensitivity_weight, damper_params),
                    sample_weights(validation, sensitivity_weight, damper_params))
    data_seconds = time.perf_counter() - started

    t0 = time.perf_counter()
    current_max = damper_params.current_max_A
    bp, bp_history = train_bp(train, validation, norm, epochs, seed, progress, current_max,
                              hidden_units, loss_weights)
    bp_seconds = time.perf_counter() - t0
    t0 = time.perf_counter()
    elman, elman_history = train_elman(train, validation, norm, epochs, seed, start_from=bp,
                                       progress=progress, current_max_A=current_max,
                                       hidden_units=hidden_units, weights=loss_weights)
    elman_seconds = time.perf_counter() - t0

    training_meta = {'seed': int(seed), 'epochs': int(epochs), 'data_hash': data_hash,
                     'dt_s': recipe.dt_s, 'window': TrainingConfig.WINDOW,
                     'burn_in': TrainingConfig.BURN_IN,
                     'windows_per_batch': TrainingConfig.WINDOWS_PER_BATCH,
                     'train_samples': train.n_samples, 'torch': torch.__version__,
                     'recipe': recipe_name, 'hidden_units': int(hidden_units),
                     'sensitivity_weight': float(sensitivity_weight)}
    weights, histories = {}, {'elman': elman_history, 'bp': bp_history}
    for name, net in (('elman', elman), ('bp', bp)):
        weights[name] = network_weights(net, damper_params.current_max_A, band, {
            'training': dict(training_meta, best_epoch=histories[name]['best_epoch'])},
            state_model_for(damper_params, recipe.dt_s))
        save_weights(out / f'{name}_default', weights[name])
    t0 = time.perf_counter()
    with Progress('train_inverse', 'evaluation', 0, 'steps', enabled=progress) as shown:
        results = evaluate_models(weights, test, damper_params, class_duration_s, closed_loop,
                                  shown)
    evaluation_seconds = time.perf_counter() - t0
    for name, history in histories.items():
        results[name]['validation_score_A'] = history['validation_rms_A'][-1][1] \
            if history['validation_rms_A'] else None
        results[name]['best_epoch'] = history['best_epoch']
    figures = plot_report(out, test, results) if plots else []
    report = {
        **_evaluation_report(results, class_duration_s),
        'dataset': {
            'recipe': recipe_name,
            'train_samples': train.n_samples, 'validation_samples': validation.n_samples,
            'test_samples': test.n_samples, 'train_runs': train.n_runs,
            'validation_runs': validation.n_runs, 'test_runs': test.n_runs,
            'run_duration_s': recipe.duration_s, 'dt_s': recipe.dt_s,
            'current_hold_range_s': list(recipe.hold_range_s), 'data_hash': data_hash,
            'split_hashes': {k: v.data_hash for k, v in splits.items()},
            'train_scenarios': [vars(s) for s in train.scenarios],
            'test_scenarios': [vars(s) for s in test.scenarios],
        },
        'training': {'hidden_units': int(hidden_units),
                     'sensitivity_weight': float(sensitivity_weight),
                     'validation_score': 'RMS current error (A) on the validation runs, '
                                         'weighted by the loss weights'},
        'seed': int(seed),
        'epochs': int(epochs),
        'wall_time_s': {'total': time.perf_counter() - started, 'data': data_seconds,
                        'bp': bp_seconds, 'elman': elman_seconds,
                        'evaluation': evaluation_seconds},
        'machine': {'python': platform.python_version(), 'torch': torch.__version__,
                    'threads': int(threads)},
        'figures': figures,
        'weights': ['elman_default.npz', 'elman_default.json', 'bp_default.npz',
                    'bp_default.json'],
        'damper': _damper_entry(damper_params),
        'state_model': _state_model_entry(weights['elman']),
    }
    (out / 'report.json').write_text(json.dumps(report, indent=2) + '\n')
    return report


def _state_model_entry(weights: InverseWeights) -> str | None:
    """Return what the report says about the state model the weights carry (None: none)."""
    if weights.state_model is None:
        return None
    return ("spencer: the figures are the network with the damper's state model "
            '(mr_inverse_model.state_model): the command whose force at the reconstructed '
            "(z, w) is the request, the network's answer where the force hardly depends on it")


def _damper_entry(damper_params: DamperParams) -> dict:
    """Return what the report says about the data's damper (family, command, maximum)."""
    return {'model': damper_params.model, 'command': damper_params.command,
            'command_max': float(damper_params.current_max_A)}


def run_evaluation(out: str | Path, plots: bool = True,
                   class_duration_s: float = CLASS_DURATION_S,
                   law_command: LawCommand | None = None,
                   closed_loop: ClosedLoop | None = None,
                   damper_params: DamperParams | None = None, progress: bool = True) -> dict:
    """
    Re-evaluate the weights in ``out`` without training and rewrite the report's figures.

    The test split is regenerated from the recipe and run length named in
    ``out/report.json``; ``evaluated_without_training`` records its hash and
    whether it equals the training-time one (the plant may have changed since).
    The dataset, training and timing entries of the report are kept; ``progress`` shows the
    evaluation's (:class:`mr_common.progress.Progress`).

    Returns
    -------
    dict
        The updated report (also written to ``out/report.json``).

    """
    out = Path(out)
    previous = json.loads((out / 'report.json').read_text())
    damper_params = load_damper() if damper_params is None else damper_params
    weights = {name: load_weights(out / f'{name}_default') for name in ('elman', 'bp')}
    dataset = previous['dataset']
    make_recipe = RECIPES[dataset.get('recipe', 'class_c')]
    recipe = make_recipe(dataset['run_duration_s'])
    test = generate_split(recipe.test, recipe.duration_s, recipe.dt_s, recipe.hold_range_s,
                          damper_params, law_command)
    # The plant may have changed since training: say whether the test data are the same.
    regenerated = {'test_split_hash': test.data_hash,
                   'same_as_training': test.data_hash == dataset['split_hashes']['test']}
    t0 = time.perf_counter()
    with Progress('train_inverse', 'evaluation', 0, 'steps', enabled=progress) as shown:
        results = evaluate_models(weights, test, damper_params, class_duration_s, closed_loop,
                                  shown)
    for name in weights:
        for key in ('validation_rms_A', 'validation_score_A', 'best_epoch'):
            if key in previous[name]:
                results[name][key] = previous[name][key]
    figures = plot_report(out, test, results) if plots else previous.get('figures', [])
    report = {**previous, **_evaluation_report(results, class_duration_s), 'figures': figures,
              'evaluated_without_training': regenerated,
              'state_model': _state_model_entry(weights['elman'])}
    report['wall_time_s'] = dict(previous.get('wall_time_s', {}),
                                 evaluation=time.perf_counter() - t0)
    (out / 'report.json').write_text(json.dumps(report, indent=2) + '\n')
    return report
