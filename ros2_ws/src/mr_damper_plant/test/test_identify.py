# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Bouc-Wen identification: recovers the paper's and two other dampers from noisy bench data.

The bench runs at 100 Hz (the full protocol is 1 kHz) to keep the suite fast;
the z update is exact for any monotone stroke increment, so the fit is as
well posed as at 1 kHz, only the noise averages over fewer samples.
"""
from __future__ import annotations

import json
from pathlib import Path

from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.identification.bench import (BENCH_COLUMNS, bench_conditions, BenchDataError,
                                                  run_bench, write_bench)
from mr_damper_plant.identification.condition_fit import (
    evaluate, hysteretic_force_N, identify, load_bench_dir, rescale_gauge, simulate_force)
from mr_damper_plant.identification.condition_report import run_identification
from mr_damper_plant.identification.identify import main
from mr_damper_plant.params import DamperParams, load_damper
import numpy as np
import pytest

RATE_HZ = 100.0
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'

#: Softer hysteresis (1/gamma ~ 0.2 mm), a large beta, steeper c0 and alpha laws.
DAMPER_B = DamperParams(
    c0_N_s_per_mm=(4.0, 2.0), A=(-10.0, 30.0, 20.0), alpha_N=(-30.0, 90.0, 60.0), beta=(2.0,),
    gamma=(6.0,), n=(1.0,), k0_N_per_mm=(1.5,), x0_mm=(40.0,), current_max_A=1.0)
#: n = 2, negative beta, a 2 A coil, a weak gas spring with a long preload stroke.
DAMPER_C = DamperParams(
    c0_N_s_per_mm=(0.8, 2.0), A=(-5.0, 20.0, 30.0), alpha_N=(-10.0, 50.0, 80.0), beta=(-1.5,),
    gamma=(4.0,), n=(2.0,), k0_N_per_mm=(0.8,), x0_mm=(80.0,), current_max_A=2.0)


def two_percent_noise_N(params: DamperParams) -> float:
    """2 % of the peak dynamic force at 5 mm, 1 Hz, I_max (6.4 N for the paper's damper)."""
    record = run_bench(BoucWenDamper(params),
                       bench_conditions([params.current_max_A], [5.0], [1.0]))[0]
    preload = -params.k0_N_per_mm[0] * params.x0_mm[0]
    return 0.02 * float(np.max(np.abs(record.force_N - preload)))


def make_bench(directory: Path, params: DamperParams, noise_N: float, seed: int = 0,
               currents=None) -> Path:
    currents = np.linspace(0, params.current_max_A, 5) if currents is None else currents
    write_bench(directory, params, noise_N=noise_N, seed=seed, sample_rate_hz=RATE_HZ,
                conditions=bench_conditions(currents), plot=False)
    return directory


@pytest.fixture(scope='module')
def paper_run(tmp_path_factory):
    """identify_damper on the paper's damper, bench with 2 % force noise."""
    root = tmp_path_factory.mktemp('identify_paper')
    truth = load_damper()
    noise = two_percent_noise_N(truth)
    data = make_bench(root / 'data', truth, noise, seed=5)
    clean = run_bench(BoucWenDamper(truth), bench_conditions(), sample_rate_hz=RATE_HZ)
    code = main(['--data', str(data), '--out', str(root / 'fit' / 'damper.yaml'),
                 '--plot', str(root / 'plots')])
    report = json.loads((root / 'fit' / 'damper_report.json').read_text())
    return {'root': root, 'code': code, 'truth': truth, 'noise': noise, 'clean': clean,
            'report': report, 'fitted': load_damper(root / 'fit' / 'damper.yaml')}


def test_paper_damper_recovered_from_noisy_bench(paper_run) -> None:
    assert paper_run['code'] == 0
    assert paper_run['noise'] == pytest.approx(6.4, abs=0.2)
    report = paper_run['report']
    # The paper's Figure 8 check: fitted on 5 mm, validated on 10 mm.
    assert report['holdout']['split'] == 'fit on amplitude 5 mm, validate on 10 mm'
    held = report['holdout']['heldout_nrmse']
    assert len(held) == 15 and all('a10mm' in name for name in held)
    assert max(held.values()) < 0.03
    assert len(report['conditions']) == 30
    assert max(row['nrmse'] for row in report['conditions']) < 0.03
    # Against the noise-free truth the model error is far below the noise.
    model_error = [row['nrmse'] for row in evaluate(paper_run['fitted'], paper_run['clean'])]
    assert max(model_error) < 0.005
    # Reduced data: the identification (twice, with the held-out fit) is quick.
    assert report['identification_wall_time_s'] < 30


def test_paper_damper_gauge_free_parameters(paper_run) -> None:
    truth, fitted = paper_run['truth'], paper_run['fitted']
    currents = np.linspace(0, 1, 5)
    np.testing.assert_allclose(np.polyval(fitted.c0_N_s_per_mm, currents),
                               np.polyval(truth.c0_N_s_per_mm, currents), rtol=0.02)
    np.testing.assert_allclose(hysteretic_force_N(fitted, currents),
                               hysteretic_force_N(truth, currents), rtol=0.02)
    assert fitted.k0_N_per_mm[0] == pytest.approx(truth.k0_N_per_mm[0], rel=0.02)
    assert fitted.k0_N_per_mm[0] * fitted.x0_mm[0] == pytest.approx(
        truth.k0_N_per_mm[0] * truth.x0_mm[0], abs=2.0)
    # The fit's gauge: z saturates at 1 at 0 A, so A(0) = gamma + beta.
    assert np.polyval(fitted.A, 0.0) == pytest.approx(fitted.gamma[0] + fitted.beta[0])
    assert len(fitted.c0_N_s_per_mm) == 2 and len(fitted.A) == 3 and len(fitted.alpha_N) == 3


def test_report_table_and_plots(paper_run, capsys) -> None:
    root = paper_run['root']
    for name in ('fig7_identified_loops.png', 'fig8_holdout_loops.png'):
        png = root / 'plots' / name
        assert png.read_bytes()[:8] == PNG_MAGIC and png.stat().st_size > 20_000
    report = paper_run['report']
    assert 'max(F_measured) - min(F_measured)' in report['nrmse_definition']
    assert set(report['stages']) == {'per_current', 'current_laws', 'joint'}
    assert len(report['stages']['per_current']['c0_N_s_per_mm']) == 5
    yaml_text = (root / 'fit' / 'damper.yaml').read_text()
    assert yaml_text.startswith('# Bouc-Wen damper identified')


def test_main_prints_the_nrmse_table(tmp_path: Path, capsys) -> None:
    data = make_bench(tmp_path / 'data', load_damper(), 0.0, currents=[0, 0.5, 1])
    assert main(['--data', str(data), '--out', str(tmp_path / 'd.yaml'), '--quick',
                 '--holdout', 'frequency']) == 0
    out = capsys.readouterr().out
    held_rows = [line for line in out.splitlines()
                 if line.startswith('I') and ' held-out ' in line]
    assert len(held_rows) == 6 and all('f2.0Hz' in line for line in held_rows)  # 3 I x 2 a
    assert 'I0.50A_a10mm_f2.0Hz' in out and 'NRMSE' in out
    report = json.loads((tmp_path / 'd_report.json').read_text())
    assert report['holdout']['split'] == 'fit on frequency 0.5, 1 Hz, validate on 2 Hz'
    assert max(report['holdout']['heldout_nrmse'].values()) < 0.005  # no noise


@pytest.mark.parametrize('truth', [DAMPER_B, DAMPER_C], ids=['soft-hysteresis', 'n2-2A'])
def test_other_dampers_fitted_as_well(tmp_path: Path, truth: DamperParams) -> None:
    noise = two_percent_noise_N(truth)
    data = make_bench(tmp_path / 'data', truth, noise, seed=2)
    report = run_identification(data, tmp_path / 'fit.yaml', quick=True, echo=False)
    held = report['holdout']['heldout_nrmse']
    assert len(held) == 15 and all('a10mm' in name for name in held)
    # These dampers span a wider force range, so 2 % of the peak force is up to 3.3 % of the
    # range of their 0 A conditions: the floor any model has on the noisy data. The fit must
    # reach the true damper's own score there within 0.2 percentage points.
    records = {r.name: r for r in load_bench_dir(data)}
    floor = {row['name']: row['nrmse'] for row in evaluate(truth, list(records.values()))}
    for name, value in held.items():
        assert value < floor[name] + 0.002, (name, value, floor[name])
    assert max(held.values()) < 0.035
    fitted = load_damper(tmp_path / 'fit.yaml')
    assert fitted.current_max_A == truth.current_max_A
    currents = np.linspace(0, truth.current_max_A, 5)
    clean = run_bench(BoucWenDamper(truth), bench_conditions(currents), sample_rate_hz=RATE_HZ)
    assert max(row['nrmse'] for row in evaluate(fitted, clean)) < 0.01
    np.testing.assert_allclose(hysteretic_force_N(fitted, currents),
                               hysteretic_force_N(truth, currents), rtol=0.03)
    # The fit is not trivial: the paper's damper does not describe these data.
    assert max(row['nrmse'] for row in evaluate(load_damper(), list(records.values()))) > 0.1


def test_model_force_is_the_plants_and_gauge_is_free() -> None:
    record = run_bench(BoucWenDamper(DAMPER_C), bench_conditions([1.5], [10.0], [2.0]),
                       sample_rate_hz=RATE_HZ)[0]
    plant, _ = BoucWenDamper(DAMPER_C).simulate(record.displacement_m, record.velocity_m_per_s,
                                                1.5, include_preload=True)
    np.testing.assert_allclose(simulate_force(DAMPER_C, [record])[0], plant, rtol=1e-9,
                               atol=1e-9)
    # Rescaling z leaves the force unchanged (n = 1: exactly, the update is homogeneous).
    record = run_bench(BoucWenDamper(DAMPER_B), bench_conditions([0.7], [10.0], [2.0]),
                       sample_rate_hz=RATE_HZ)[0]
    rescaled = rescale_gauge(DAMPER_B, 7.0)
    assert np.polyval(rescaled.A, 0.0) == pytest.approx(7.0)
    assert rescaled.alpha_N[-1] == pytest.approx(DAMPER_B.alpha_N[-1] * 20.0 / 7.0)
    np.testing.assert_allclose(simulate_force(rescaled, [record])[0], record.force_N, rtol=1e-9,
                               atol=1e-8)
    # n = 2: the same up to the plant's rounding near z = 0 (a few mN here).
    record = run_bench(BoucWenDamper(DAMPER_C), bench_conditions([1.0], [5.0], [1.0]),
                       sample_rate_hz=RATE_HZ)[0]
    rescaled = rescale_gauge(DAMPER_C, 7.0)
    assert rescaled.gamma[0] == pytest.approx(DAMPER_C.gamma[0] * 30.0 / 7.0)
    np.testing.assert_allclose(simulate_force(rescaled, [record])[0], record.force_N, atol=0.05)


def test_identify_api_on_records() -> None:
    truth = DAMPER_B
    records = run_bench(BoucWenDamper(truth), bench_conditions([0, 0.5, 1], [5.0], [1.0, 2.0]),
                        sample_rate_hz=RATE_HZ)
    result = identify(records, quick=True)
    np.testing.assert_allclose(result.levels_A, [0, 0.5, 1])
    assert max(row['nrmse'] for row in evaluate(result.params, records)) < 0.002
    assert result.stage1['c0_N_s_per_mm'] == pytest.approx(
        np.polyval(truth.c0_N_s_per_mm, [0, 0.5, 1]), rel=0.01)


# ------------------------------------------------------------------------------------------
# Bad input: a message on stderr naming the problem, exit status 2, no YAML written
# ------------------------------------------------------------------------------------------

@pytest.fixture()
def small_bench(tmp_path: Path) -> Path:
    write_bench(tmp_path / 'data', conditions=bench_conditions([0, 0.5, 1], [5.0], [1.0]),
                sample_rate_hz=50.0, cycles=1, plot=False)
    return tmp_path / 'data'


def _rewrite(path: Path, header: str, table: np.ndarray) -> None:
    np.savetxt(path, table, delimiter=',', header=header, comments='', fmt='%.10g')


def _table(path: Path) -> np.ndarray:
    return np.loadtxt(path, delimiter=',', skiprows=1)


def _corrupt_missing_column(data: Path) -> None:
    path = data / 'I0.50A_a05mm_f1.0Hz.csv'
    _rewrite(path, ','.join(BENCH_COLUMNS[:3] + BENCH_COLUMNS[4:]), _table(path)[:, [0, 1, 2, 4]])


def _corrupt_time(data: Path) -> None:
    path = data / 'I0.50A_a05mm_f1.0Hz.csv'
    table = _table(path)
    table[[10, 11], 0] = table[[11, 10], 0]
    _rewrite(path, ','.join(BENCH_COLUMNS), table)


def _corrupt_nan(data: Path) -> None:
    path = data / 'I1.00A_a05mm_f1.0Hz.csv'
    table = _table(path)
    table[7, 4] = np.nan
    _rewrite(path, ','.join(BENCH_COLUMNS), table)


def _corrupt_huge_force(data: Path) -> None:
    # Finite, so the NaN check passes it; before the range check it gave "NRMSE max inf %".
    path = data / 'I1.00A_a05mm_f1.0Hz.csv'
    table = _table(path)
    table[7, 4] = 1e308
    _rewrite(path, ','.join(BENCH_COLUMNS), table)


def _corrupt_stroke_units(data: Path) -> None:
    # A stroke written in millimetres under a metre header.
    path = data / 'I0.50A_a05mm_f1.0Hz.csv'
    table = _table(path)
    table[:, 1] *= 1e3
    _rewrite(path, ','.join(BENCH_COLUMNS), table)


def _one_level(data: Path) -> None:
    for name in ('I0.00A_a05mm_f1.0Hz.csv', 'I1.00A_a05mm_f1.0Hz.csv'):
        (data / name).unlink()


def _two_levels(data: Path) -> None:
    (data / 'I1.00A_a05mm_f1.0Hz.csv').unlink()


def _empty(data: Path) -> None:
    for path in data.iterdir():
        path.unlink()


def _missing(data: Path) -> None:
    _empty(data)
    data.rmdir()


@pytest.mark.parametrize('corrupt, message', [
    (_corrupt_missing_column, 'missing column(s) current_A'),
    (_corrupt_time, 'time_s is not strictly increasing'),
    (_corrupt_nan, 'NaN'),
    (_corrupt_huge_force, 'force_N = 1e+308 at file line 9 is beyond ±1e+06'),
    (_corrupt_stroke_units, 'displacement_m = '),
    (_one_level, '1 current level(s) (0.5 A); the quadratic current laws'),
    (_two_levels, '2 current level(s) (0 A, 0.5 A)'),
    (_empty, 'no *.csv bench files'),
    (_missing, 'directory not found'),
], ids=['missing-column', 'time', 'nan', 'huge-force', 'stroke-units', 'one-level', 'two-levels',
        'empty', 'missing-dir'])
def test_bad_input_exits_2_with_a_message(small_bench: Path, tmp_path: Path, capsys, corrupt,
                                          message: str) -> None:
    corrupt(small_bench)
    out = tmp_path / 'fit' / 'damper.yaml'
    assert main(['--data', str(small_bench), '--out', str(out)]) == 2
    err = capsys.readouterr().err
    assert err.startswith('identify_damper: ') and message in err
    assert not out.exists()


def test_the_valid_small_bench_itself_is_accepted(small_bench: Path, tmp_path: Path) -> None:
    # The bad-input cases above differ from this one only by their defect.
    assert main(['--data', str(small_bench), '--out', str(tmp_path / 'ok.yaml'), '--quick']) == 0
    assert (tmp_path / 'ok.yaml').exists()


def test_identify_api_raises_bench_data_error() -> None:
    records = run_bench(BoucWenDamper(), bench_conditions([0.0, 1.0], [5.0], [1.0]),
                        sample_rate_hz=RATE_HZ)
    with pytest.raises(BenchDataError, match='at least 3'):
        identify(records)
    with pytest.raises(BenchDataError, match='no bench records'):
        identify([])


def test_missing_required_argument_exits_2(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        main(['--out', 'x.yaml'])
    assert exc.value.code == 2
    assert '--data' in capsys.readouterr().err
