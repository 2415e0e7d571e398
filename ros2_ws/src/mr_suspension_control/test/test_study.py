# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The study end to end in its --quick form: files, keys, and the figures it must hold."""
import json

from mr_suspension_control.laws.registry import RECOMMENDED
from mr_suspension_control.study.config import (CONTROLLERS, HEADLINE_LAW, METRICS,
                                                REFERENCE_ROADS, REFERENCES, ROADS)
from mr_suspension_control.study.pipeline import main
import pytest


@pytest.fixture(scope='module')
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp('study')
    assert main(['--quick', '--out', str(out), '--no-progress']) == 0
    return out, json.loads((out / 'study.json').read_text())


def test_study_json_has_every_cell_with_seed_means_and_reductions(study):
    out, data = study
    for profile in ('as_printed', 'paper_calibrated', 'paper_calibrated_c0'):
        entry = data['profiles'][profile]
        assert entry['speed_m_per_s'] > 0 and 0 < entry['installation_ratio'] <= 1
        assert entry['c0_scale'] > 0
        gwo = entry['gwo']
        assert all(1.0 <= gwo[k] <= 10.0 for k in ('k_a', 'k_v', 'k_u'))
        assert len(gwo['history']) == gwo['iterations'] + 1 and gwo['wall_s'] > 0
        assert all(a >= b for a, b in zip(gwo['history'], gwo['history'][1:]))
        for road in ROADS:
            cells = dict(entry['roads'][road])
            assert cells.pop('headline') == RECOMMENDED
            # The project's law under its registry name is the cell of its old key.
            assert cells.pop(RECOMMENDED) == cells[HEADLINE_LAW]
            laws = set(CONTROLLERS) | (set(REFERENCES) if road in REFERENCE_ROADS else set())
            assert set(cells) == laws
            for name, cell in cells.items():
                seeds = cell['seeds'] if name == 'clairvoyant' else data['config']['eval_seeds']
                for metric in METRICS:
                    assert cell[metric] > 0
                    assert len(cell['per_seed'][metric]) == len(seeds)
                    if name == 'passive':
                        assert cell['reduction_pct'][metric] == pytest.approx(0.0, abs=1e-9)
        # The optimiser's compiled loop and the reference loop agree.
        assert all(v < 1e-6 for v in entry['fast_loop_relative_difference'].values())
    assert data['profiles']['as_printed']['installation_ratio'] == 1.0


def test_calibrated_profile_matches_the_paper_passive_row_better(study):
    _, data = study

    def worst(profile):
        errs = data['profiles'][profile]['fit']['relative_error_vs_paper_passive'].values()
        return max(abs(e) for e in errs)
    assert worst('paper_calibrated') < worst('as_printed')
    assert worst('paper_calibrated') < 0.2


def test_report_and_figures_are_written(study):
    out, _ = study
    report = (out / 'report.md').read_text()
    assert 'Table 4' in report and 'Table 5' in report and '1.3816' in report
    for name in ('gwo_convergence.png', 'fuzzy_surface.png', 'reductions.png',
                 'time_paper_calibrated_iso8608_C.png', 'time_as_printed_pothole.png'):
        path = out / 'figures' / name
        assert path.read_bytes()[:8] == b'\x89PNG\r\n\x1a\n'
        assert f'figures/{name}' in report
