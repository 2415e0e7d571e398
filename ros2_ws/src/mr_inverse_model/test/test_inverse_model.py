# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Inverse model of the MR damper: data, networks, run time, weight files, training command.

Fast on a 2-core machine: the networks trained here are 1-2 epoch models on a
tiny data set (equality and determinism do not need a good model); the
shipped weights are checked against their report on freshly generated data.
"""
from __future__ import annotations

import json
import pickle
import subprocess
import sys

from mr_damper_plant import BoucWenDamper, load_damper
from mr_inverse_model.runtime import (bp_step, BPInverse, DECISION_BAND_MAX, DECISION_BAND_ZERO,
                                      DECISION_NOT_FINITE, elman_step, ElmanInverse, load_inverse,
                                      QuasiStaticForceBand)
from mr_inverse_model.training.dataset import (check_disjoint, DatasetRecipe, default_recipe,
                                               generate_dataset, generate_split,
                                               held_random_current, Scenario)
from mr_inverse_model.training.evaluation import evaluate_weights, produced_force, rms
from mr_inverse_model.training.networks import Normalisation
from mr_inverse_model.training.train import network_weights, train_bp, train_elman
from mr_inverse_model.weight_files import (default_weights_path, ForceBandCoefficients,
                                           InverseModelError, load_weights, save_weights,
                                           weight_paths)
from mr_inverse_model.weight_files import weights_dir
import numpy as np
import pytest
import torch

WEIGHTS_DIR = weights_dir()
I_MAX = 1.0


@pytest.fixture(scope='module')
def tiny_splits():
    """Two short training runs, one validation and one test run (1.5 s each)."""
    recipe = DatasetRecipe(
        train=(Scenario('C', 20.0, 1.0, 11), Scenario('C', 15.0, 0.63, 12)),
        validation=(Scenario('C', 20.0, 1.0, 21),),
        test=(Scenario('C', 20.0, 1.0, 31), Scenario('B', 25.0, 0.63, 32)),
        duration_s=1.5)
    return generate_dataset(recipe)


@pytest.fixture(scope='module')
def tiny_models(tiny_splits):
    """(bp, elman) torch networks after 2 epochs, and their run-time weights."""
    torch.set_num_threads(1)
    train, val = tiny_splits['train'], tiny_splits['validation']
    norm = Normalisation.fit(train.inputs(), train.current_A)
    bp, _ = train_bp(train, val, norm, epochs=2, seed=3, progress=False)
    elman, _ = train_elman(train, val, norm, epochs=2, seed=3, start_from=bp, progress=False)
    # Two epochs leave nearly constant networks; spread the weights so the equality tests
    # exercise every unit, the context (W2) and both clamps.
    with torch.no_grad():
        for net in (bp, elman):
            net.W1.mul_(4.0)
            net.W3.add_(torch.linspace(-3.0, 3.0, 10, dtype=torch.float64))
        elman.W2.add_(torch.linspace(-1.5, 1.5, 100, dtype=torch.float64).reshape(10, 10))
    band = ForceBandCoefficients.from_band(BoucWenDamper(load_damper()).quasi_static_band())
    return {'bp': bp, 'elman': elman,
            'bp_weights': network_weights(bp, I_MAX, band),
            'elman_weights': network_weights(elman, I_MAX, band)}


def _sequence(split, run_count=None):
    """Return the inputs (runs, T, 3) of a split."""
    inputs = split.inputs()
    return inputs if run_count is None else inputs[:run_count]


# -- data ---------------------------------------------------------------------------------------
def test_held_current_levels_and_hold_times():
    rng = np.random.default_rng(0)
    current = held_random_current(20000, 1e-3, (0.010, 0.100), I_MAX, rng)
    assert current.min() >= 0.0 and current.max() <= I_MAX
    change = np.flatnonzero(np.diff(current) != 0.0) + 1
    holds = np.diff(np.concatenate([[0], change]))
    assert holds.min() >= 10 and holds.max() <= 100
    # Uniform levels: the mean is near I_max / 2 and both ends of the range are visited.
    assert abs(current.mean() - 0.5) < 0.05 and current.min() < 0.05 and current.max() > 0.95


def test_splits_have_disjoint_seeds_and_refuse_overlap():
    check_disjoint(default_recipe())
    shared = DatasetRecipe(train=(Scenario('C', 20.0, 1.0, 5),), validation=(),
                           test=(Scenario('C', 20.0, 1.0, 5),))
    with pytest.raises(ValueError, match='share road seeds'):
        check_disjoint(shared)
    with pytest.raises(ValueError, match='share road seeds'):
        generate_dataset(shared)


def test_dataset_is_reproducible_and_hashed(tiny_splits):
    again = generate_split(tiny_splits['test'].scenarios, 1.5)
    assert again.data_hash == tiny_splits['test'].data_hash
    np.testing.assert_array_equal(again.force_N, tiny_splits['test'].force_N)
    other = generate_split((Scenario('C', 20.0, 1.0, 99),), 1.5)
    assert other.data_hash != generate_split((Scenario('C', 20.0, 1.0, 98),), 1.5).data_hash


def test_force_tracking_with_true_current_reproduces_the_data(tiny_splits):
    split = tiny_splits['test']
    force = produced_force(split, split.current_A)
    assert np.max(np.abs(force - split.force_N)) < 1e-6
    # A constant wrong current does not.
    assert rms(produced_force(split, np.full(split.current_A.shape, 0.5)) - split.force_N) > 5.0


# -- networks and run time ---------------------------------------------------------------------
def test_fused_elman_kernel_equals_the_papers_loop(tiny_models, tiny_splits):
    net = tiny_models['elman']
    inputs = torch.as_tensor(_sequence(tiny_splits['test'])[:, :300])
    with torch.no_grad():
        fused, last_fused = net(inputs)
        reference, last_reference = net.forward_reference(inputs)
    assert torch.max(torch.abs(fused - reference)) < 1e-12
    assert torch.max(torch.abs(last_fused - last_reference)) < 1e-12


def test_numpy_runtime_equals_torch_over_a_sequence(tiny_models, tiny_splits):
    net = tiny_models['elman']
    inputs = _sequence(tiny_splits['test'])[:, :600]
    with torch.no_grad():
        expected = net(torch.as_tensor(inputs))[0].numpy()
    assert np.ptp(expected) > 0.3, 'the test model must not be constant'
    assert np.any(expected < 0.0) or np.any(expected > I_MAX), 'exercise the clamp'
    model = ElmanInverse(tiny_models['elman_weights'], batch=inputs.shape[0],
                         enforce_force_band=False)
    raw, current = [], []
    for k in range(inputs.shape[1]):
        current.append(model.predict(inputs[:, k, 0], inputs[:, k, 1], inputs[:, k, 2]))
        raw.append(model.last_raw_output)
    raw, current = np.array(raw).T, np.array(current).T
    assert np.max(np.abs(raw - expected)) < 1e-6
    assert np.max(np.abs(current - np.clip(expected, 0.0, I_MAX))) < 1e-6
    # The paper-form reference step on plain arrays agrees too.
    arrays = tiny_models['elman_weights'].arrays()
    hidden = np.zeros((inputs.shape[0], 10))
    for k in range(inputs.shape[1]):
        out, hidden = elman_step(inputs[:, k], hidden, arrays)
        assert np.max(np.abs(out - expected[:, k])) < 1e-6
    np.testing.assert_allclose(model.context, hidden, atol=1e-9)


def test_numpy_bp_equals_torch(tiny_models, tiny_splits):
    inputs = _sequence(tiny_splits['test'])[0, :500]
    with torch.no_grad():
        expected = tiny_models['bp'](torch.as_tensor(inputs)).numpy()
    model = BPInverse(tiny_models['bp_weights'], batch=len(inputs), enforce_force_band=False)
    model.predict(inputs[:, 0], inputs[:, 1], inputs[:, 2])
    assert np.max(np.abs(model.last_raw_output - expected)) < 1e-6
    assert np.max(np.abs(bp_step(inputs, tiny_models['bp_weights'].arrays()) - expected)) < 1e-6


@pytest.mark.parametrize('band', [False, True])
def test_batch_and_single_calls_agree(tiny_models, tiny_splits, band):
    inputs = np.concatenate([_sequence(tiny_splits['test']), _sequence(tiny_splits['train'])])
    inputs = inputs[:, :400]
    runs = inputs.shape[0]
    batch = ElmanInverse(tiny_models['elman_weights'], batch=runs, enforce_force_band=band)
    singles = [ElmanInverse(tiny_models['elman_weights'], batch=1, enforce_force_band=band)
               for _ in range(runs)]
    for k in range(inputs.shape[1]):
        together = batch.predict(inputs[:, k, 0], inputs[:, k, 1], inputs[:, k, 2])
        # Alternate float and array arguments: both single-call paths must agree.
        alone = np.array([
            m.predict(*(float(a) for a in inputs[r, k])) if k % 2 else
            m.predict(inputs[r, k, :1], inputs[r, k, 1:2], inputs[r, k, 2:3])
            for r, m in enumerate(singles)])[:, 0]
        np.testing.assert_allclose(together, alone, rtol=0, atol=1e-12)
        np.testing.assert_array_equal(batch.last_decision,
                                      [m.last_decision[0] for m in singles])


def test_reset_restores_the_initial_context(tiny_models, tiny_splits):
    inputs = _sequence(tiny_splits['test'])[:, :200]
    model = ElmanInverse(tiny_models['elman_weights'], batch=2, enforce_force_band=False)

    def run():
        return np.array([model.predict(*inputs[:, k].T) for k in range(inputs.shape[1])])

    first = run()
    assert np.any(run() != first), 'a warm context must change the answer'
    model.reset()
    np.testing.assert_array_equal(run(), first)
    # Resetting one row leaves the other row's context alone.
    model.reset()
    run()
    other_context = model.context[0].copy()
    model.reset(rows=[1])
    np.testing.assert_array_equal(model.context[0], other_context)
    np.testing.assert_array_equal(model.context[1], np.zeros(10))
    model.reset(rows=np.array([True, False]))
    np.testing.assert_array_equal(model.context, np.zeros((2, 10)))


def test_training_is_deterministic_by_seed(tiny_splits):
    torch.set_num_threads(1)
    train, val = tiny_splits['train'], tiny_splits['validation']
    norm = Normalisation.fit(train.inputs(), train.current_A)

    def weights(seed):
        bp, _ = train_bp(train, val, norm, epochs=1, seed=seed, progress=False)
        elman, _ = train_elman(train, val, norm, epochs=1, seed=seed, start_from=None,
                               progress=False)
        return bp.to_arrays(), elman.to_arrays()

    first, second, other = weights(5), weights(5), weights(6)
    for a, b, c in zip(first, second, other):
        for name in a:
            np.testing.assert_array_equal(a[name], b[name])
        assert any(not np.array_equal(a[n], c[n]) for n in ('W1', 'W3'))


@pytest.mark.parametrize('band', [False, True])
def test_outputs_stay_in_range_and_bad_inputs_fail_safe(tiny_models, band):
    model = ElmanInverse(tiny_models['elman_weights'], batch=6, enforce_force_band=band)
    clean = ElmanInverse(tiny_models['elman_weights'], batch=6, enforce_force_band=band)
    rng = np.random.default_rng(1)
    bad_values = [np.nan, np.inf, -np.inf]
    for k in range(300):
        x = rng.normal(0, 0.01, 6)
        v = rng.normal(0, 0.2, 6)
        f = rng.normal(0, 800, 6)
        if k % 3 == 0:  # huge but finite inputs
            x[0], v[1], f[2] = 1e300, -1e308, 1e308
        current = model.predict(x, v, f)
        assert np.all(np.isfinite(current)) and current.min() >= 0 and current.max() <= I_MAX
        clean.predict(x, v, f)
    # Non-finite rows get exactly 0 A and leave their context (and other rows) untouched.
    x, v, f = np.full(6, 0.001), np.full(6, 0.1), np.full(6, 400.0)
    expected = clean.predict(x, v, f)
    x_bad, v_bad, f_bad = x.copy(), v.copy(), f.copy()
    x_bad[0], v_bad[1], f_bad[2] = bad_values
    before = model.context
    current = model.predict(x_bad, v_bad, f_bad)
    assert np.all(current[:3] == 0.0)
    assert np.all(model.last_decision[:3] == DECISION_NOT_FINITE)
    np.testing.assert_array_equal(model.context[:3], before[:3])
    np.testing.assert_allclose(current[3:], expected[3:], atol=1e-12)
    assert np.all(np.isfinite(model.context))
    single = ElmanInverse(tiny_models['elman_weights'], batch=1, enforce_force_band=band)
    context = single.context
    for bad in bad_values:
        assert single.predict(bad, 0.1, 100.0)[0] == 0.0
        assert single.predict(0.0, 0.1, bad)[0] == 0.0
    np.testing.assert_array_equal(single.context, context)
    for huge in (1e300, -1e300, 1.7e308):
        out = single.predict(huge, huge, -huge)[0]
        assert np.isfinite(out) and 0.0 <= out <= I_MAX
    assert np.all(np.isfinite(single.context))


def test_force_band_gives_exact_zero_and_max(tiny_models):
    model = ElmanInverse(tiny_models['elman_weights'], batch=7, enforce_force_band=True)
    band = model.force_band
    stroke = np.array([0.002, -0.004, 0.0, 0.001, 0.003, -0.002, 0.0])
    rate = np.array([0.2, -0.15, 0.0, 0.3, 0.05, -0.1, 1e-4])
    low, high = band.bounds(stroke, rate)
    request = np.array([0.0,            # 0 N while extending: no dissipation asked -> 0 A
                        +300.0,         # pushes while compressing: negative work -> 0 A
                        500.0,          # at zero stroke rate -> 0 A
                        low[3] - 1.0,   # just below the 0 A force -> 0 A
                        high[4] + 1.0,  # beyond the I_max force -> I_max
                        high[5] - 1e4,  # far beyond (compression side) -> I_max
                        0.5 * (low[6] + high[6])])
    for _ in range(3):
        current = model.predict(stroke, rate, request)
    assert list(current[:4]) == [0.0] * 4
    assert list(current[4:6]) == [I_MAX] * 2
    assert list(model.last_decision[:6]) == [DECISION_BAND_ZERO] * 4 + [DECISION_BAND_MAX] * 2
    # Without the flag the network answers (clamped) instead.
    free = ElmanInverse(tiny_models['elman_weights'], batch=7, enforce_force_band=False)
    out = free.predict(stroke, rate, request)
    assert np.all((out >= 0) & (out <= I_MAX))
    # Scalar path, same rules.
    single = ElmanInverse(tiny_models['elman_weights'], batch=1, enforce_force_band=True)
    assert single.predict(0.002, 0.2, 0.0)[0] == 0.0
    assert single.predict(0.003, 0.05, float(high[4]) + 1.0)[0] == I_MAX


def test_quasi_static_band_matches_the_damper_in_steady_motion():
    params = load_damper()
    band = QuasiStaticForceBand.from_band(BoucWenDamper(params).quasi_static_band(),
                                          params.current_max_A)
    damper = BoucWenDamper(params)
    # Constant-rate strokes long enough for z to saturate.
    t = np.arange(0, 0.2, 1e-3)
    for rate in (0.05, -0.2):
        stroke = rate * t
        for current, column in ((0.0, 0), (params.current_max_A, 1)):
            force, _ = damper.simulate(stroke, np.full_like(t, rate), current)
            expected = band.bounds(stroke[-1:], np.array([rate]))[column][0]
            assert abs(force[-1] - expected) < 0.5, (rate, current, force[-1], expected)


def test_auto_batch_follows_the_first_call(tiny_models):
    model = ElmanInverse(tiny_models['elman_weights'], enforce_force_band=True)
    assert model.predict(np.zeros(4), np.full(4, 0.1), np.full(4, 500.0)).shape == (4,)
    assert model.batch == 4
    strict = ElmanInverse(tiny_models['elman_weights'], batch=3)
    with pytest.raises(ValueError, match='shape'):
        strict.predict(np.zeros(4), np.zeros(4), np.zeros(4))


def test_runtime_imports_no_torch(tiny_models, tmp_path):
    save_weights(tmp_path / 'model', tiny_models['elman_weights'])
    code = ('import sys, mr_inverse_model, mr_inverse_model.runtime, '
            'mr_inverse_model.weight_files;'
            f"m = mr_inverse_model.load_inverse({str(tmp_path / 'model')!r});"
            'm.predict(0.0, 0.1, 400.0);'
            "assert 'torch' not in sys.modules, 'runtime imported torch'")
    subprocess.run([sys.executable, '-c', code], check=True, timeout=60)


@pytest.mark.parametrize('name', ['elman', 'bp'])
def test_compiled_one_sample_step_equals_the_numpy_reference(tiny_models, name):
    """kernels.network_current (node, fused loop) against elman_step + band.decide (batches)."""
    from mr_inverse_model import kernels
    weights = tiny_models[f'{name}_weights']
    cls = ElmanInverse if name == 'elman' else BPInverse
    one, batch = cls(weights, batch=1), cls(weights, batch=2)
    assert one.arrays.w_in is not None and one.arrays.gate is True
    if name == 'bp':
        assert np.array_equal(one.arrays.w_ctx, np.zeros((10, 10)))
    rng = np.random.default_rng(11)
    inputs = rng.normal(size=(600, 3)) * [0.01, 0.2, 600.0]
    inputs[::97] = [np.nan, 0.1, 100.0]          # a bad sample keeps the context
    inputs[5::50, 1] = 0.0                         # rate 0: nothing to dissipate
    decisions = set()
    for k, (x, v, f) in enumerate(inputs):
        a = one.predict_one(float(x), float(v), float(f))
        b = batch.predict(np.array([x, 0.0]), np.array([v, 0.1]), np.array([f, 50.0]))[0]
        assert abs(a - b) <= 1e-12, k
        assert one.last_decision[0] == batch.last_decision[0], k
        assert abs(one.last_raw_output[0] - batch.last_raw_output[0]) <= 1e-12, k
        decisions.add(int(one.last_decision[0]))
    np.testing.assert_allclose(one.context[0], batch.context[0], atol=1e-12)
    # The sample set exercised every rule, so the comparison covers each branch.
    assert {DECISION_BAND_ZERO, DECISION_BAND_MAX, DECISION_NOT_FINITE} <= decisions
    band = one.force_band
    for x, v, f in inputs[:200]:
        if np.isfinite(x):
            zero, full = band.decide(np.array([x]), np.array([v]), np.array([f]))
            code = kernels.band_decision(band.vector(), x, v, f)
            assert code == (1 if zero[0] else 2 if full[0] else 0)


@pytest.mark.parametrize('name', ['elman', 'bp'])
def test_the_packed_kernel_equals_the_tuple_kernel_bit_for_bit(tiny_models, name):
    """kernels.network_current_packed (what predict_one calls) against network_current."""
    from mr_inverse_model import kernels
    cls = ElmanInverse if name == 'elman' else BPInverse
    model = cls(tiny_models[f'{name}_weights'], batch=1)
    packed = kernels.pack(model.arrays)
    assert packed.dtype == np.float64 and packed.flags.c_contiguous
    h_a, h_b = np.zeros(10), np.zeros(10)
    rng = np.random.default_rng(12)
    inputs = rng.normal(size=(500, 3)) * [0.01, 0.2, 900.0]
    inputs[::61] = [0.0, np.inf, 10.0]
    for gate in (True, False):
        arrays = model.arrays._replace(gate=gate)
        packed = kernels.pack(arrays)
        for k, (x, v, f) in enumerate(inputs):
            a = kernels.network_current(arrays, h_a, np.zeros(10), x, v, f)
            b = kernels.network_current_packed(packed, h_b, np.zeros(10), x, v, f)
            assert a == b, (gate, k)
        assert np.array_equal(h_a, h_b)


# -- weight files ------------------------------------------------------------------------------
def test_weights_round_trip(tiny_models, tmp_path):
    for name in ('elman', 'bp'):
        weights = tiny_models[f'{name}_weights']
        npz, js = save_weights(tmp_path / name, weights, {'training': {'seed': 3}})
        loaded = load_weights(npz)
        for key, value in weights.arrays().items():
            np.testing.assert_array_equal(loaded.arrays()[key], value)
        assert loaded.force_band == weights.force_band
        meta = json.loads(js.read_text())
        assert meta['format_version'] == 1 and meta['architecture'] == name
        assert meta['training']['seed'] == 3
        assert npz.stat().st_size < 8000


def _bad_files(tiny_models, tmp_path):
    """Return (description, stem) of broken model files, each next to its own JSON."""
    good_npz, good_json = save_weights(tmp_path / 'good', tiny_models['elman_weights'])
    meta = json.loads(good_json.read_text())
    cases = []

    def write(name, payload: bytes, metadata=None, arrays_hash=True):
        npz, js = weight_paths(tmp_path / name)
        npz.write_bytes(payload)
        m = dict(meta if metadata is None else metadata)
        if arrays_hash:
            import hashlib
            m['arrays_sha256'] = hashlib.sha256(payload).hexdigest()
        js.write_text(json.dumps(m))
        cases.append((name, tmp_path / name))

    arrays = tiny_models['elman_weights'].arrays()

    def npz_bytes(**kw):
        import io
        buffer = io.BytesIO()
        np.savez(buffer, **kw)
        return buffer.getvalue()

    payload = good_npz.read_bytes()
    write('truncated_hash_mismatch', payload[: len(payload) // 2], arrays_hash=False)
    write('truncated', payload[: len(payload) // 2])
    write('random_binary', np.random.default_rng(0).bytes(3000))
    write('a_pickle', pickle.dumps({'W1': np.zeros((10, 3))}))
    write('object_array', npz_bytes(**{**arrays, 'W1': np.array([None] * 30, dtype=object)}))
    write('wrong_shape', npz_bytes(**{**arrays, 'W2': np.zeros((10, 9))}))
    write('missing_array', npz_bytes(**{k: v for k, v in arrays.items() if k != 'W3'}))
    write('extra_array', npz_bytes(**arrays, secret=np.zeros(3)))
    write('nan_weight', npz_bytes(**{**arrays, 'b_h': np.full(10, np.nan)}))
    write('zero_scale', npz_bytes(**{**arrays, 'input_std': np.zeros(3)}))
    np.save(tmp_path / 'single.npy', np.zeros(3))
    write('single_npy', (tmp_path / 'single.npy').read_bytes())
    write('foreign_json', payload, {**meta, 'format': 'something/else'})
    write('future_version', payload, {**meta, 'format_version': 99})
    write('bad_architecture', payload, {**meta, 'architecture': 'lstm'})
    write('bp_label_on_elman_arrays', payload, {**meta, 'architecture': 'bp'})
    npz, js = weight_paths(tmp_path / 'json_garbage')
    npz.write_bytes(payload)
    js.write_bytes(b'\x00\xff not json')
    cases.append(('json_garbage', tmp_path / 'json_garbage'))
    npz, _ = weight_paths(tmp_path / 'no_json')
    npz.write_bytes(payload)
    cases.append(('no_json', tmp_path / 'no_json'))
    cases.append(('missing', tmp_path / 'does_not_exist'))
    return cases


def test_every_bad_file_raises_a_clear_error(tiny_models, tmp_path):
    cases = _bad_files(tiny_models, tmp_path)
    assert len(cases) >= 18
    for description, stem in cases:
        with pytest.raises(InverseModelError) as info:
            load_inverse(stem)
        message = str(info.value)
        assert stem.name in message, (description, message)
        assert isinstance(info.value, ValueError)
    # A directory or a wrong architecture for the class is refused too.
    with pytest.raises(InverseModelError, match='bp network'):
        ElmanInverse(tiny_models['bp_weights'])


# -- the shipped model -------------------------------------------------------------------------
@pytest.fixture(scope='module')
def shipped_report():
    return json.loads((WEIGHTS_DIR / 'report.json').read_text())


def test_shipped_files_exist_and_load(shipped_report):
    for name in ('elman_default', 'bp_default'):
        assert (WEIGHTS_DIR / f'{name}.npz').stat().st_size < 8000
        weights = load_weights(WEIGHTS_DIR / name)
        assert weights.metadata['training']['data_hash'] == shipped_report['dataset']['data_hash']
        assert weights.metadata['training']['seed'] == shipped_report['seed']
    for figure in shipped_report['figures']:
        assert (WEIGHTS_DIR / figure).stat().st_size > 10000
    assert default_weights_path('elman').name == 'elman_default'
    assert isinstance(load_inverse(), ElmanInverse)


def test_shipped_weights_meet_their_report_on_fresh_data(shipped_report):
    """New road seeds (never used by the training recipe), class C mainly, 12 s runs."""
    fresh = generate_split((Scenario('C', 20.0, 1.0, 7001), Scenario('C', 20.0, 0.63, 7002),
                            Scenario('C', 14.0, 1.0, 7003), Scenario('C', 26.0, 0.63, 7004),
                            Scenario('B', 20.0, 1.0, 7005), Scenario('D', 15.0, 1.0, 7006)), 12.0)
    used = {s.seed for name in ('train', 'validation', 'test')
            for s in getattr(default_recipe(), name)}
    assert not used & {s.seed for s in fresh.scenarios}
    figures = {name: evaluate_weights(load_weights(WEIGHTS_DIR / f'{name}_default'), fresh)
               for name in ('elman', 'bp')}
    for name in ('elman', 'bp'):
        claimed = shipped_report[name]
        got = figures[name]
        # Within 20 % of the report's test-set figures (another realisation of the same roads).
        assert got['rms_current_error_A'] < 1.2 * claimed['rms_current_error_A'], (name, got)
        assert got['rms_current_error_A'] > 0.8 * claimed['rms_current_error_A'], (name, got)
        assert got['force_tracking_rms_N'] < 1.2 * claimed['force_tracking_rms_N'], (name, got)
    assert figures['elman']['rms_current_error_A'] < 0.8 * figures['bp']['rms_current_error_A']
    assert figures['elman']['clamped_fraction'] < 0.05


# -- the command -------------------------------------------------------------------------------
