# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Identification from long records: switching command through a driver lag, both families.

Short records (8 s at 2 kHz, quick mode) keep this fast; the full-size case of
issue 17 (20-60 s at 3 kHz) is benchmarks/bench_identify_records.py.
"""
from __future__ import annotations

import json
from pathlib import Path

from mr_damper_plant.identification.bench import bench_conditions, write_bench
from mr_damper_plant.identification.bench_records import (paper_damper_in_volts,
                                                          spencer_1997_params, synthetic_record)
from mr_damper_plant.identification.identify import main
from mr_damper_plant.identification.record_fit import score
from mr_damper_plant.identification.records import (
    clip_command, load_records, parse_holdout, read_record_csv, write_record_csv)
from mr_damper_plant.params import load_damper
import numpy as np
import pytest

RATE_HZ = 2000.0
DURATION_S = 8.0


def _record_dir(root: Path, truth, seed: int) -> tuple[Path, object]:
    record, _ = synthetic_record(truth, duration_s=DURATION_S, rate_hz=RATE_HZ, seed=seed,
                                 name='rec')
    root.mkdir(parents=True)
    write_record_csv(root / 'rec.csv', record)
    return root, record


@pytest.fixture(scope='module', params=['spencer', 'bouc_wen'])
def run(request, tmp_path_factory):
    truth = spencer_1997_params() if request.param == 'spencer' else paper_damper_in_volts()
    root = tmp_path_factory.mktemp(f'records_{request.param}')
    data, record = _record_dir(root / 'data', truth, seed=3)
    out = root / 'fit' / 'damper.yaml'
    code = main(['--data', str(data), '--out', str(out), '--model', 'both', '--holdout',
                 'tail:0.3', '--quick', '--plot', str(root / 'plots')])
    report = json.loads(out.with_name('damper_report.json').read_text())
    rec = clip_command(record)
    n = rec.time_s.size
    truth_score = score(truth, [rec], [(0, int(round(0.7 * n)), n)], 0.5)
    return {'name': request.param, 'truth': truth, 'code': code, 'report': report, 'out': out,
            'truth_score': truth_score, 'record': record, 'root': root}


def test_the_true_family_wins_and_scores_like_the_truth(run) -> None:
    report = run['report']
    assert run['code'] == 0
    assert report['model'] == run['name']
    assert set(report['families']) == {'bouc_wen', 'spencer'}
    held = report['holdout']
    truth = run['truth_score']
    # 1 % force noise: the truth itself scores about 1 %; the fit must come close.
    assert 0.005 < truth['nrmse_rms'] < 0.02
    assert held['nrmse_rms'] < 1.3 * truth['nrmse_rms']
    assert held['nrmse_range'] < 1.3 * truth['nrmse_range']
    assert report['lag_rate_per_s'] == pytest.approx(run['truth'].lag_rate_per_s, rel=0.15)
    fitted = load_damper(run['out'])
    assert fitted.model == run['name'] and fitted.command == 'voltage_V'
    assert fitted.lag_rate_per_s == pytest.approx(report['lag_rate_per_s'])


def test_report_carries_the_issue_fields(run) -> None:
    report = run['report']
    negatives = int(np.count_nonzero(run['record'].command < 0))
    assert negatives > 100  # the reading noise does go below 0 around 0 V
    assert report['command_clipped_samples'] == negatives
    for family in report['families'].values():
        assert {'model', 'lag_rate_per_s', 'holdout'} <= set(family)
        assert family['holdout']['nrmse_rms'] > 0 and family['holdout']['nrmse_range'] > 0
    # The losing family is visibly worse on the other's data only where it cannot fit it.
    other = 'bouc_wen' if run['name'] == 'spencer' else 'spencer'
    assert report['families'][other]['holdout']['nrmse_rms'] >= report['holdout']['nrmse_rms']
    plots = [Path(p) for p in report['plots']]
    assert len(plots) == 2 and all(p.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n' for p in plots)


def test_reader_clips_counts_and_refuses(tmp_path: Path) -> None:
    t = np.arange(200) / 1000.0
    x = 0.005 * np.sin(2 * np.pi * 2 * t)
    v = 0.005 * 2 * np.pi * 2 * np.cos(2 * np.pi * 2 * t)
    command = np.where(np.arange(200) < 100, -0.003, 1.5)
    good = tmp_path / 'good.csv'
    np.savetxt(good, np.column_stack([t, x, v, command, 100 * v]), delimiter=',',
               header='time_s,displacement_m,velocity_m_per_s,voltage_V,force_N', comments='')
    record = read_record_csv(good)
    assert record.command_kind == 'voltage_V' and record.clipped == 100
    assert record.command.min() == 0.0 and record.command_min == pytest.approx(-0.003)
    cases = {
        'both.csv': ('time_s,displacement_m,velocity_m_per_s,voltage_V,current_A,force_N',
                     np.column_stack([t, x, v, command, command, v]), 'found both'),
        'negative.csv': ('time_s,displacement_m,velocity_m_per_s,current_A,force_N',
                         np.column_stack([t, x, v, -np.ones(200), v]), 'is negative in'),
        'jitter.csv': ('time_s,displacement_m,velocity_m_per_s,current_A,force_N',
                       np.column_stack([t + np.r_[0, 0.0004, np.zeros(198)], x, v, command, v]),
                       'not a constant rate'),
        'huge.csv': ('time_s,displacement_m,velocity_m_per_s,current_A,force_N',
                     np.column_stack([t, x, v, command, np.r_[np.zeros(50), 1e308, v[51:]]]),
                     'force_N = 1e\\+308 at file line 52'),
        'kilovolts.csv': ('time_s,displacement_m,velocity_m_per_s,voltage_V,force_N',
                          np.column_stack([t, x, v, 1e4 * np.abs(command), v]), 'voltage_V = '),
    }
    for name, (header, table, message) in cases.items():
        folder = tmp_path / name.replace('.csv', '')
        folder.mkdir()
        np.savetxt(folder / name, table, delimiter=',', header=header, comments='')
        out = tmp_path / f'{name}.yaml'
        assert main(['--data', str(folder), '--out', str(out), '--model', 'spencer']) == 2
        assert not out.exists() and not out.with_name(f'{name}_report.json').exists()
        with pytest.raises(Exception, match=message):
            load_records(folder)


def test_bad_options_exit_2(run, capsys) -> None:
    data = run['root'] / 'data'
    out = run['root'] / 'bad' / 'x.yaml'
    for extra, message in ((['--holdout', 'tail:1.5'], 'tail:F with 0 < F < 1'),
                           (['--holdout', 'tail:0.3', '--burn-in', '10'], 'longer than the '
                                                                          'burn-in'),
                           (['--A0', '41.96'], '--A0 applies to')):
        assert main(['--data', str(data), '--out', str(out), '--quick'] + extra) == 2
        assert message in capsys.readouterr().err
        assert not out.exists()
    assert parse_holdout('tail:0.25') == ('tail', 0.25)


def test_condition_sets_still_take_both_families(tmp_path: Path) -> None:
    # The paper's protocol at 100 Hz, three currents: --model both uses today's split.
    write_bench(tmp_path / 'data', load_damper(), sample_rate_hz=100.0, plot=False,
                conditions=bench_conditions([0.0, 0.5, 1.0]))
    out = tmp_path / 'fit.yaml'
    assert main(['--data', str(tmp_path / 'data'), '--out', str(out), '--model', 'both',
                 '--quick']) == 0
    report = json.loads((tmp_path / 'fit_report.json').read_text())
    assert report['split'].startswith('fit on amplitude 5 mm, validate on 10 mm')
    # Constant commands say nothing about the driver lag: none is written.
    assert report['burn_in_s'] == 0.0 and report['lag_rate_per_s'] == 0.0
    # No noise: the paper's own family fits its own data to well under 1 % of range.
    assert report['families']['bouc_wen']['holdout']['nrmse_range'] < 0.01
