# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Virtual damper bench: the paper's 30 conditions, exact CSV columns, seeded noise, Figure 4."""
from __future__ import annotations

import json
from pathlib import Path
import re

from mr_damper_plant.damper import BoucWenDamper, M_PER_MM
from mr_damper_plant.identification.bench import (BENCH_COLUMNS, bench_conditions, BenchDataError,
                                                  FIG4_PNG, last_cycle, main, MANIFEST_JSON,
                                                  read_bench_csv, run_bench, run_condition,
                                                  write_bench)
from mr_damper_plant.params import load_damper
import numpy as np
import pytest

HEADER = 'time_s,displacement_m,velocity_m_per_s,current_A,force_N'
PNG_MAGIC = b'\x89PNG\r\n\x1a\n'
#: A short bench for the tests that do not need the paper's full protocol.
FAST = {'sample_rate_hz': 100.0, 'cycles': 2}


@pytest.fixture(scope='module')
def paper_bench(tmp_path_factory) -> Path:
    """Run the default command line: 30 conditions at 1 kHz, no noise."""
    out = tmp_path_factory.mktemp('bench')
    assert main(['--out', str(out)]) == 0
    return out


def test_paper_bench_writes_30_csvs_with_the_exact_header(paper_bench: Path) -> None:
    csvs = sorted(paper_bench.glob('*.csv'))
    assert len(csvs) == 30
    expected = {f'I{i:.2f}A_a{a:02d}mm_f{f:.1f}Hz.csv' for i in (0, 0.25, 0.5, 0.75, 1)
                for a in (5, 10) for f in (0.5, 1, 2)}
    assert {p.name for p in csvs} == expected
    for path in csvs:
        assert path.read_text().split('\n', 1)[0] == HEADER
    assert ','.join(BENCH_COLUMNS) == HEADER
    manifest = json.loads((paper_bench / MANIFEST_JSON).read_text())
    assert len(manifest['conditions']) == 30 and manifest['sample_rate_hz'] == 1000.0


def test_paper_bench_protocol_and_figure_4_forces(paper_bench: Path) -> None:
    record = read_bench_csv(paper_bench / 'I1.00A_a05mm_f1.0Hz.csv')
    assert record.time_s.size == 3001  # 3 cycles at 1 kHz, both end points
    np.testing.assert_allclose(np.diff(record.time_s), 1e-3, rtol=1e-6)
    np.testing.assert_allclose(record.displacement_m,
                               5e-3 * np.sin(2 * np.pi * record.time_s), atol=1e-12)
    np.testing.assert_allclose(record.velocity_m_per_s,
                               5e-3 * 2 * np.pi * np.cos(2 * np.pi * record.time_s), atol=1e-11)
    assert np.all(record.current_A == 1.0)
    assert record.amplitude_m == pytest.approx(5e-3, rel=1e-6)
    assert record.frequency_hz == pytest.approx(1.0, rel=1e-6)
    # docs/architecture.md, section 6: peaks of 163 N at 0 A and 318 N at 1 A (5 mm, 1 Hz), the
    # preload -k0 x0 (about -175 N) being part of what the bench measures.
    params = load_damper()
    preload = -params.k0_N_per_mm[0] * params.x0_mm[0]
    for name, peak in (('I1.00A_a05mm_f1.0Hz', 318.0), ('I0.00A_a05mm_f1.0Hz', 163.0)):
        rec = read_bench_csv(paper_bench / f'{name}.csv')
        dynamic = rec.force_N[last_cycle(rec)] - preload
        assert np.max(np.abs(dynamic)) == pytest.approx(peak, abs=3.0)
        assert np.mean(rec.force_N) == pytest.approx(preload, abs=10.0)


def test_figure_4_png_is_written(paper_bench: Path) -> None:
    png = paper_bench / FIG4_PNG
    assert png.read_bytes()[:8] == PNG_MAGIC
    assert png.stat().st_size > 20_000  # two panels with five loops, not an empty canvas


def test_every_condition_dissipates_energy_and_more_with_current(paper_bench: Path) -> None:
    energy = {}
    for path in paper_bench.glob('*.csv'):
        rec = read_bench_csv(path)
        mask = last_cycle(rec)
        work = np.trapezoid(rec.force_N[mask], rec.displacement_m[mask])  # J per cycle
        assert work > 0, path.name
        energy[path.stem] = work
    for amp in ('05', '10'):
        for freq in ('0.5', '1.0', '2.0'):
            loop = [energy[f'I{i}A_a{amp}mm_f{freq}Hz'] for i in ('0.00', '0.25', '0.50', '0.75',
                                                                  '1.00')]
            assert np.all(np.diff(loop) > 0), (amp, freq, loop)


def test_csv_round_trip_matches_the_plant(tmp_path: Path) -> None:
    damper = BoucWenDamper()
    record = run_condition(damper, 0.75, 10e-3, 2.0, sample_rate_hz=500.0, cycles=2)
    paths = write_bench(tmp_path, damper, conditions=bench_conditions([0.75], [10.0], [2.0]),
                        sample_rate_hz=500.0, cycles=2, plot=False)
    back = read_bench_csv(paths[0])
    for name in BENCH_COLUMNS:
        np.testing.assert_allclose(getattr(back, name), getattr(record, name), rtol=1e-9,
                                   atol=1e-12)
    force, _ = damper.simulate(record.displacement_m, record.velocity_m_per_s, 0.75,
                               include_preload=True)
    np.testing.assert_allclose(back.force_N, force, rtol=1e-9, atol=1e-9)


def test_same_seed_same_files_and_noise_only_when_asked(tmp_path: Path) -> None:
    conditions = bench_conditions([0.0, 1.0], [5.0], [1.0, 2.0])

    def files(name: str, **kwargs) -> dict[str, bytes]:
        write_bench(tmp_path / name, conditions=conditions, plot=False, **FAST, **kwargs)
        return {p.name: p.read_bytes() for p in sorted((tmp_path / name).glob('*.csv'))}

    clean_seed0 = files('clean0', noise_N=0.0, seed=0)
    clean_seed7 = files('clean7', noise_N=0.0, seed=7)
    noisy_a = files('noisy_a', noise_N=5.0, seed=3)
    noisy_b = files('noisy_b', noise_N=5.0, seed=3)
    noisy_c = files('noisy_c', noise_N=5.0, seed=4)
    assert len(clean_seed0) == 4
    assert clean_seed0 == clean_seed7            # no noise: the seed changes nothing
    assert noisy_a == noisy_b                    # same seed: same bytes
    for name in clean_seed0:
        assert noisy_a[name] != clean_seed0[name]  # noise when asked
        assert noisy_a[name] != noisy_c[name]      # another seed, other noise
    # The noise has the asked standard deviation and differs between conditions.
    clean = read_bench_csv(tmp_path / 'clean0' / 'I1.00A_a05mm_f1.0Hz.csv').force_N
    noisy = read_bench_csv(tmp_path / 'noisy_a' / 'I1.00A_a05mm_f1.0Hz.csv').force_N
    other = read_bench_csv(tmp_path / 'noisy_a' / 'I0.00A_a05mm_f1.0Hz.csv').force_N
    other_clean = read_bench_csv(tmp_path / 'clean0' / 'I0.00A_a05mm_f1.0Hz.csv').force_N
    assert np.std(noisy - clean) == pytest.approx(5.0, rel=0.15)
    assert not np.allclose(noisy - clean, other - other_clean)


def test_a_condition_gets_the_same_noise_in_any_subset() -> None:
    damper = BoucWenDamper()
    alone = run_bench(damper, bench_conditions([0.5], [5.0], [1.0]), noise_N=4.0, seed=11,
                      **FAST)[0]
    among = run_bench(damper, bench_conditions([0.0, 0.5, 1.0], [5.0], [1.0]), noise_N=4.0,
                      seed=11, **FAST)[1]
    np.testing.assert_array_equal(alone.force_N, among.force_N)


def test_another_damper_yaml_is_benched(tmp_path: Path) -> None:
    params = load_damper()
    mapping = params.to_mapping()
    mapping['c0_N_s_per_mm'] = [2 * c for c in mapping['c0_N_s_per_mm']]
    yaml_path = tmp_path / 'stiffer.yaml'
    type(params).from_mapping(mapping).to_yaml(yaml_path)
    assert main(['--out', str(tmp_path / 'paper'), '--rate-hz', '100', '--cycles', '2',
                 '--currents-A', '0', '1', '--amplitudes-mm', '5', '--frequencies-hz', '1']) == 0
    assert main(['--out', str(tmp_path / 'other'), '--damper', str(yaml_path), '--rate-hz', '100',
                 '--cycles', '2', '--currents-A', '0', '1', '--amplitudes-mm', '5',
                 '--frequencies-hz', '1']) == 0
    paper = read_bench_csv(tmp_path / 'paper' / 'I1.00A_a05mm_f1.0Hz.csv')
    other = read_bench_csv(tmp_path / 'other' / 'I1.00A_a05mm_f1.0Hz.csv')
    # Twice the viscous coefficient: the force at peak velocity (x = 0) grows by c0 v.
    c0_1A = np.polyval(params.c0_N_s_per_mm, 1.0) / M_PER_MM
    k = int(np.argmax(paper.velocity_m_per_s))
    assert other.force_N[k] - paper.force_N[k] == pytest.approx(
        c0_1A * paper.velocity_m_per_s[k], rel=1e-6)
    assert (tmp_path / 'other' / FIG4_PNG).read_bytes()[:8] == PNG_MAGIC


def test_bad_damper_yaml_exits_2(tmp_path: Path, capsys) -> None:
    assert main(['--out', str(tmp_path), '--damper', str(tmp_path / 'nope.yaml')]) == 2
    assert 'nope.yaml' in capsys.readouterr().err


def test_read_bench_csv_validates_columns_and_rows(tmp_path: Path) -> None:
    good = tmp_path / 'good.csv'
    rows = np.column_stack([np.arange(20) * 0.01, np.sin(np.arange(20)) * 1e-3,
                            np.cos(np.arange(20)) * 1e-3, np.full(20, 0.5), np.arange(20.0)])
    np.savetxt(good, rows, delimiter=',', header=HEADER, comments='')
    assert read_bench_csv(good).time_s.size == 20
    # Columns in another order, plus an extra one, are accepted.
    shuffled = tmp_path / 'shuffled.csv'
    np.savetxt(shuffled, np.column_stack([rows[:, ::-1], np.zeros(20)]), delimiter=',',
               header=','.join(list(BENCH_COLUMNS)[::-1] + ['temperature_C']), comments='')
    np.testing.assert_array_equal(read_bench_csv(shuffled).force_N, rows[:, 4])

    cases = {
        'missing column(s) force_N': (HEADER.replace(',force_N', ''), rows[:, :4]),
        'NaN': (HEADER, np.where(np.arange(20)[:, None] == 5, np.nan, rows)),
        'not strictly increasing': (HEADER, rows[[0, 1, 3, 2] + list(range(4, 20))]),
        'only 3 data row': (HEADER, rows[:3]),
        'constant current': (HEADER, np.column_stack([rows[:, :3], np.linspace(0, 1, 20),
                                                      rows[:, 4]])),
    }
    for expected, (header, table) in cases.items():
        path = tmp_path / 'bad.csv'
        np.savetxt(path, table, delimiter=',', header=header, comments='')
        with pytest.raises(BenchDataError, match=re.escape(expected)):
            read_bench_csv(path)
