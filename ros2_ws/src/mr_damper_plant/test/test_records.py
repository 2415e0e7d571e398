# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Records as they come: rate from a rounded or jittered time column, gaps, screening, offset."""
from __future__ import annotations

from dataclasses import replace
import gzip
import json
from pathlib import Path

from mr_damper_plant.identification.bench import BenchDataError
from mr_damper_plant.identification.bench_records import spencer_1997_params, synthetic_record
from mr_damper_plant.identification.record_fit import fit_family
from mr_damper_plant.identification.records import (clip_command, load_records,
                                                    read_record_csv, Record, write_record_csv)
from mr_damper_plant.identification.sampling import estimate_rate, printed_precision
from mr_damper_plant.identification.sampling import SamplingError
from mr_damper_plant.identification.screening import screen
from mr_damper_plant.identification.validate import main as validate_main
from mr_damper_plant.params import DamperParams, load_damper, ParameterError
from mr_damper_plant.spencer import driver_lag, simulate_record_force
import numpy as np
import pytest

RATE_HZ = 3004.8


def _rounded(values: np.ndarray, digits: int = 5) -> np.ndarray:
    """Print-and-read with ``digits`` significant digits, as the shared record's export."""
    return np.array([float(f'{v:.{digits}g}') for v in values])


def _write(path: Path, time: np.ndarray, n_cols: int = 4, seed: int = 0) -> Path:
    rng = np.random.default_rng(seed)
    x = 0.005 * np.sin(2 * np.pi * 2.0 * time)
    table = np.column_stack([time, x, np.gradient(x, time), np.abs(rng.normal(1, 0.1,
                                                                              time.size)),
                             rng.normal(0, 100, time.size)])
    np.savetxt(path, table, delimiter=',', comments='', fmt='%.10g',
               header='time_s,displacement_m,velocity_m_per_s,voltage_V,force_N')
    return path


def test_printed_precision_reads_the_last_digit() -> None:
    np.testing.assert_allclose(printed_precision(np.array([0.0003328, 1.0001, 12.0, 0.5])),
                               [1e-7, 1e-4, 1.0, 0.1])


def test_rounded_time_column_is_its_constant_rate() -> None:
    time = _rounded(np.arange(30000) / RATE_HZ)
    steps = np.round(np.diff(time), 6)
    assert steps.min() < 0.00033 < steps.max()  # reads as 0.3 and 0.4 ms, as the real export
    rate = estimate_rate(time, where='rec.csv')
    assert rate.kind == 'rounded' and 'consistent with a constant 3004.8 Hz' in rate.message
    assert rate.rate_hz == pytest.approx(RATE_HZ, rel=1e-6)
    assert rate.missing.size == 0
    # The same column with the rate given: accepted, and one a step off is refused.
    assert estimate_rate(time, RATE_HZ).kind == 'given'
    with pytest.raises(SamplingError, match='does not fit --rate-hz'):
        estimate_rate(time, 2000.0)


def test_jitter_and_a_missing_sample_are_accepted_and_said(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    time = np.arange(4000) / 1000.0 + rng.normal(0, 2e-5, 4000)
    time = np.delete(time, 1234)
    rate = estimate_rate(time)
    assert rate.kind == 'jitter' and 'jitter up to' in rate.message
    assert rate.rate_hz == pytest.approx(1000.0, rel=1e-5)
    assert rate.missing.tolist() == [1234]
    record = read_record_csv(_write(tmp_path / 'jit.csv', time))
    assert record.filled_samples == 1 and record.time_s.size == 4000
    np.testing.assert_allclose(np.diff(record.time_s), 1e-3, rtol=1e-5)
    assert '1 missing sample' in record.rate_message


def test_irregular_time_and_long_gaps_are_refused_with_where(tmp_path: Path) -> None:
    time = np.cumsum(np.random.default_rng(2).uniform(0.5e-3, 1.5e-3, 500))
    with pytest.raises(BenchDataError, match='file line'):
        read_record_csv(_write(tmp_path / 'irregular.csv', time))
    gap = np.delete(np.arange(2000) / 1000.0, np.arange(700, 720))
    with pytest.raises(BenchDataError, match='20 samples missing after 0.699 s'):
        read_record_csv(_write(tmp_path / 'gap.csv', gap))


def test_gzip_record_file_is_read_as_a_file_or_in_a_folder(tmp_path: Path) -> None:
    plain = _write(tmp_path / 'r.csv', np.arange(300) / 500.0)
    packed = tmp_path / 'data' / 'r.csv.gz'
    packed.parent.mkdir()
    packed.write_bytes(gzip.compress(plain.read_bytes()))
    one = load_records(packed)
    folder = load_records(packed.parent)
    assert one[0].name == folder[0].name == 'r'
    np.testing.assert_array_equal(one[0].force_N, read_record_csv(plain).force_N)
    assert one[0].command_kind == 'voltage_V'


def test_screening_marks_the_excursion_and_the_rail_and_says_why() -> None:
    n = 6000
    time = np.arange(n) / 1000.0
    x = 0.004 * np.sin(2 * np.pi * 1.5 * time)
    x[5000:5500] = 0.011  # to an end stop, far beyond the rest
    force = 500 * np.sin(2 * np.pi * 1.5 * time + 0.3)
    force[5100:5400] = 4545.4545  # a load cell at its rail
    rec = Record(time_s=time, displacement_m=x, velocity_m_per_s=np.gradient(x, time),
                 command=np.ones(n), force_N=force, command_kind='voltage_V', name='r')
    usable, segments = screen([rec], [(0, 0, 4000)])
    assert len(segments) == 1
    seg = segments[0]
    assert seg['start_s'] == pytest.approx(4.95, abs=2e-3)
    assert seg['stop_s'] == pytest.approx(5.599, abs=2e-3)
    assert any('stroke outside' in r for r in seg['reasons'])
    assert any('rail' in r for r in seg['reasons'])
    # np.gradient's central difference sees each jump one sample early and late.
    assert usable[0][:4948].all() and not usable[0][4950:5600].any() and usable[0][5602:].all()


def test_new_damper_fields_round_trip_and_are_checked() -> None:
    params = replace(spencer_1997_params(), lag_fall_rate_per_s=40.0, tanh_force_N=(100.0, 50.0),
                     tanh_velocity_m_per_s=0.03, force_offset_N=-140.0)
    again = DamperParams.from_mapping(params.to_mapping())
    assert again == params
    assert 'tanh_force_N' not in spencer_1997_params().to_mapping()
    with pytest.raises(ParameterError, match='tanh_force_N'):
        replace(params, tanh_force_N=(-100.0, 50.0))
    with pytest.raises(ParameterError, match='lag_fall_rate_per_s'):
        replace(params, lag_fall_rate_per_s=-1.0)


def test_driver_lag_falls_at_its_own_rate() -> None:
    dt = 1e-4
    command = np.r_[np.zeros(10), np.ones(2000), np.zeros(2000)]
    u = driver_lag(command, dt, 300.0, 30.0)
    rise = u[10:2010]
    fall = u[2010:]
    np.testing.assert_allclose(rise, 1 - np.exp(-300.0 * dt * np.arange(1, 2001)), atol=1e-12)
    np.testing.assert_allclose(fall, rise[-1] * np.exp(-30.0 * dt * np.arange(1, 2001)),
                               atol=1e-12)
    np.testing.assert_array_equal(driver_lag(command, dt, 300.0, 0.0),
                                  driver_lag(command, dt, 300.0, 300.0))


def test_tanh_element_and_offset_are_in_the_record_force() -> None:
    base = spencer_1997_params()
    params = replace(base, tanh_force_N=(200.0, 100.0), tanh_velocity_m_per_s=0.05,
                     force_offset_N=-150.0)
    time = np.arange(3000) / 3000.0
    x = 0.005 * np.sin(2 * np.pi * 2.0 * time)
    v = 0.005 * 2 * np.pi * 2.0 * np.cos(2 * np.pi * 2.0 * time)
    u = np.full(time.size, 1.0)
    extra = simulate_record_force(params, time, x, v, u) - simulate_record_force(base, time, x,
                                                                                 v, u)
    np.testing.assert_allclose(extra, 300.0 * np.tanh(v / 0.05) - 150.0, atol=1e-6)


def test_offset_is_identified_as_a_parameter() -> None:
    truth = replace(spencer_1997_params(), force_offset_N=-300.0)
    record, _ = synthetic_record(truth, duration_s=5.0, rate_hz=2000.0, seed=4, name='r')
    record = clip_command(record)
    n = record.time_s.size
    params, _ = fit_family('spencer', [record], [(0, 0, n)], 0.5, float(record.command.max()),
                           quick=True)
    # The constant the data hold is the offset plus Spencer's accumulator preload -k1 x0.
    constant = -300.0 - truth.k1_N_per_mm[0] * truth.x0_mm[0]
    assert params.force_offset_N == pytest.approx(constant, abs=15.0)
    assert params.x0_mm == (0.0,)


def test_validate_damper_scores_a_file_on_a_record(tmp_path: Path, capsys) -> None:
    truth = spencer_1997_params()
    record, _ = synthetic_record(truth, duration_s=3.0, rate_hz=2000.0, seed=5, name='r')
    data = write_record_csv(tmp_path / 'r.csv', record)
    yaml_path = tmp_path / 'truth.yaml'
    truth.to_yaml(yaml_path)
    out = tmp_path / 'check.json'
    assert validate_main(['--damper', str(yaml_path), '--data', str(data), '--out', str(out),
                          '--plot', str(tmp_path / 'plots')]) == 0
    report = json.loads(out.read_text())
    held = report['holdout']
    assert 0.005 < held['nrmse_rms'] < 0.02  # the truth scores its 1 % force noise
    assert {'nrmse_rms', 'nrmse_range', 'samples', 'per_record', 'with_screened', 'screened',
            'per_segment'} <= set(held)
    bands = held['per_segment']['by_velocity']
    assert sum(b['samples'] for b in bands) == held['samples']
    assert sum(b['share_of_squared_error'] for b in bands) == pytest.approx(1.0)
    assert Path(report['plots'][0]).read_bytes()[:4] == b'\x89PNG'
    # Another test of the same damper, its load cell zeroed 200 N off: its own zero is found
    # and reported; the file's offset as it is scores worse.
    shifted = write_record_csv(tmp_path / 's.csv', replace(record, force_N=record.force_N + 200))
    assert validate_main(['--damper', str(yaml_path), '--data', str(shifted), '--out',
                          str(tmp_path / 's.json')]) == 0
    rezeroed = json.loads((tmp_path / 's.json').read_text())
    assert rezeroed['record_force_zero_N']['s'] == pytest.approx(200.0, abs=10.0)
    assert rezeroed['holdout']['nrmse_rms'] == pytest.approx(held['nrmse_rms'], rel=0.05)
    assert rezeroed['with_file_offset']['nrmse_rms'] > 3 * held['nrmse_rms']
    # A file of another drive is refused in one line, nothing written.
    other = tmp_path / 'amps.yaml'
    replace(truth, command='current_A').to_yaml(other)
    assert validate_main(['--damper', str(other), '--data', str(data), '--out',
                          str(tmp_path / 'x.json')]) == 2
    assert 'takes current_A' in capsys.readouterr().err
    assert not (tmp_path / 'x.json').exists()
    assert load_damper(yaml_path) == truth


def test_residual_outliers_mark_a_burst_of_error_only() -> None:
    from mr_damper_plant.identification.screening import residual_outliers
    n = 4000
    time = np.arange(n) / 1000.0
    force = 500 * np.sin(2 * np.pi * time)
    model = force + np.random.default_rng(6).normal(0, 20, n)
    model[3000:3100] += 2000.0  # an end-stop event the model does not know
    rec = Record(time_s=time, displacement_m=0.001 * np.sin(time), velocity_m_per_s=np.ones(n),
                 command=np.ones(n), force_N=force, name='r')
    scored = np.ones(n, dtype=bool)
    usable, segments = residual_outliers([rec], [(0, 0, n, model, scored)], [scored])
    assert len(segments) == 1 and 'residual' in segments[0]['reasons'][0]
    assert not usable[0][3000:3100].any()
    assert usable[0][:2900].all() and usable[0][3250:].all()


def test_a_family_without_a_valid_damper_leaves_the_other(tmp_path: Path, monkeypatch,
                                                          capsys) -> None:
    from mr_damper_plant.identification import record_report
    truth = spencer_1997_params()
    record, _ = synthetic_record(truth, duration_s=4.0, rate_hz=2000.0, seed=7, name='r')
    data = write_record_csv(tmp_path / 'r.csv', record)
    real_fit = record_report.fit_family

    def fit(name, *args, **kwargs):
        if name == 'bouc_wen':
            raise BenchDataError('the identified bouc_wen laws are not physical (test)')
        return real_fit(name, *args, **kwargs)

    monkeypatch.setattr(record_report, 'fit_family', fit)
    report = record_report.run_record_identification(data, tmp_path / 'd.yaml', quick=True)
    assert report['model'] == 'spencer' and set(report['families']) == {'spencer'}
    assert 'not physical' in report['failed_families']['bouc_wen']
    assert 'bouc_wen: no valid damper' in capsys.readouterr().out
    assert load_damper(tmp_path / 'd.yaml').model == 'spencer'
