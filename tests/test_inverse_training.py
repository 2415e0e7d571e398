# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The inverse model's training with this stack's control laws (two packages together).

The inverse package never imports the control package (which depends on it): law-driven
data and the closed-loop comparison get the laws as arguments. These cases run them
together: an exact inverse gives no closed-loop loss and an inverse that always answers
0 A loses exactly the whole reduction, law-driven runs follow the law, training on the
widened recipe repeats under a seed, and the ``train_inverse`` command end to end.
"""
from __future__ import annotations

from dataclasses import replace
import json
import os
import subprocess
import sys

from mr_inverse_model.runtime import BPInverse
from mr_inverse_model.training.dataset import (default_recipe, generate_dataset, generate_split,
                                               ROAD_CLASSES, Scenario, wide_recipe)
from mr_inverse_model.training.evaluation import constant_weights, produced_force
from mr_inverse_model.training.networks import Normalisation
from mr_inverse_model.training.train import (network_weights, sample_weights, train_bp,
                                             train_elman)
from mr_inverse_model.weight_files import load_weights
from mr_suspension_control.sim.inverse_cost import closed_loop_loss, ClosedLoopSettings
from mr_suspension_control.tuning.train_inverse import law_command
import numpy as np
import pytest
import torch

#: Two short closed-loop roads: enough for a reduction, cheap to run twice.
TINY_LOOP = ClosedLoopSettings(seeds=(100, 101), duration_s=3.0, settle_s=0.5)


def test_closed_loop_loss_is_zero_for_the_exact_inverse_and_whole_for_zero_amps():
    exact = closed_loop_loss(None, TINY_LOOP)
    assert exact['loss_points'] == 0.0
    assert exact['reduction_pct_exact'] > 1.0  # the law does reduce acceleration here
    # An inverse that always answers 0 A (no band rules) turns the law into passive.
    zero = closed_loop_loss(BPInverse(constant_weights(-1.0), batch=1,
                                      enforce_force_band=False), TINY_LOOP)
    assert zero['reduction_pct'] == pytest.approx(0.0, abs=1e-9)
    assert zero['loss_points'] == pytest.approx(exact['reduction_pct_exact'], abs=1e-9)
    assert len(zero['per_seed_loss_points']) == 2
    # Half the current everywhere loses part of it.
    half = closed_loop_loss(constant_weights(0.5), TINY_LOOP)
    assert abs(half['loss_points']) > 0.1


def test_widened_training_is_deterministic_by_seed():
    torch.set_num_threads(1)
    recipe = wide_recipe(0.4)
    small = replace(recipe, train=recipe.train[::10], validation=recipe.validation[::5])
    assert {s.road_class for s in recipe.train} == set(ROAD_CLASSES)
    assert {s.speed_m_per_s for s in recipe.train} == {10.0, 15.0, 20.0, 25.0, 30.0}
    splits = generate_dataset(small, law_command=law_command)
    train, val = splits['train'], splits['validation']
    norm = Normalisation.fit(train.inputs(), train.current_A)
    weights = (sample_weights(train, 0.5), sample_weights(val, 0.5))
    assert np.mean(weights[0]) == pytest.approx(1.0) and np.all(weights[0] >= 0.5)

    def trained(seed):
        bp, _ = train_bp(train, val, norm, epochs=1, seed=seed, progress=False,
                         hidden_units=12, weights=weights)
        elman, _ = train_elman(train, val, norm, epochs=1, seed=seed, start_from=bp,
                               progress=False, hidden_units=12, weights=weights)
        return network_weights(elman, 1.0, None).arrays()

    first, second, other = trained(4), trained(4), trained(5)
    assert first['W2'].shape == (12, 12)
    for name in first:
        np.testing.assert_array_equal(first[name], second[name])
    assert not np.array_equal(first['W1'], other['W1'])


def test_law_driven_runs_follow_the_law_and_repeat():
    """A law-driven run: the recommended law's requests through the exact inverse."""
    runs = (Scenario('C', 20.0, 0.63, 51, 'band_skyhook'), Scenario('C', 20.0, 0.63, 51))
    data = generate_split(runs, 0.5, law_command=law_command)
    assert data.data_hash == generate_split(runs, 0.5, law_command=law_command).data_hash
    law, held = data.current_A
    assert np.all((law >= 0.0) & (law <= 1.0)) and not np.array_equal(law, held)
    # Part of the time the law asks for the least damping: exactly 0 A there, which random
    # held levels never give.
    assert 0.05 < np.mean(law == 0.0) < 0.95 and np.mean(held == 0.0) == 0.0
    assert np.max(np.abs(produced_force(data, data.current_A) - data.force_N)) < 1e-6
    with pytest.raises(ValueError, match='force law'):
        generate_split((Scenario('C', 20.0, 1.0, 52, 'skyhook'),), 0.2,
                       law_command=law_command)


def test_train_inverse_command_writes_weights_figures_and_report(tmp_path):
    out = tmp_path / 'run'
    env = dict(os.environ, OMP_NUM_THREADS='1')
    quick = ['--class-duration-s', '0.4', '--closed-loop-seeds', '1', '--no-progress']
    command = [sys.executable, '-m', 'mr_suspension_control.tuning.train_inverse']
    subprocess.run(command + ['--out', str(out), '--epochs', '1', '--duration-s', '1.2'] + quick,
                   check=True, timeout=600, env=env, capture_output=True)
    report = json.loads((out / 'report.json').read_text())
    for net in ('elman', 'bp'):
        for key in ('rms_current_error_A', 'force_tracking_rms_N', 'clamped_fraction',
                    'sensitivity_weighted_current_error_A',
                    'closed_loop_loss_vs_exact_inverse_points'):
            assert np.isfinite(report[net][key]), (net, key)
        for road_class in 'ABCDE':
            assert np.isfinite(report[net]['by_road_class'][road_class]['force_tracking_rms_N'])
            assert np.isfinite(report[net]['force_tracking_relative_by_class'][road_class])
        assert load_weights(out / f'{net}_default').metadata['training']['epochs'] == 1
    assert 0.0 <= report['clamped_fraction'] <= 1.0
    assert report['closed_loop_loss_vs_exact_inverse_points'] == \
        report['elman']['closed_loop_loss_vs_exact_inverse_points']
    for key in ('train_samples', 'validation_samples', 'test_samples', 'data_hash'):
        assert key in report['dataset']
    assert report['dataset']['train_samples'] == len(default_recipe().train) * 1200
    assert report['seed'] == 0 and report['epochs'] == 1 and report['wall_time_s']['total'] > 0
    for figure in ('fig11_current_prediction.png', 'fig12_current_error.png'):
        assert (out / figure).read_bytes()[:4] == b'\x89PNG'
    # --evaluate-only re-evaluates the written weights and reproduces their figures.
    subprocess.run(command + ['--out', str(out), '--evaluate-only', '--no-plots'] + quick,
                   check=True, timeout=600, env=env, capture_output=True)
    again = json.loads((out / 'report.json').read_text())
    for net in ('elman', 'bp'):
        for key in ('rms_current_error_A', 'sensitivity_weighted_current_error_A',
                    'force_tracking_relative_by_class',
                    'closed_loop_loss_vs_exact_inverse_points'):
            assert again[net][key] == report[net][key], (net, key)
    assert again['dataset'] == report['dataset'] and again['epochs'] == 1
    # A second training into the same folder is refused before any work: nothing replaced.
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    refused = subprocess.run(command + ['--out', str(out), '--epochs', '1', '--duration-s', '1.2']
                             + quick,
                             timeout=240, env=env, capture_output=True, text=True)
    assert refused.returncode == 2 and 'pass --force' in refused.stderr, refused.stderr
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before
