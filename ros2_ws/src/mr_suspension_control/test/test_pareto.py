# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The trade-off study: the front of a grid, the comfort-tuned pick, and the command."""
import json

from mr_suspension_control.study.pareto import main, nondominated
import numpy as np
import pytest


def test_nondominated_keeps_exactly_the_rows_nothing_beats():
    values = np.array([[1.0, 1.0], [2.0, 0.0], [0.0, 2.0], [0.5, 0.5], [1.0, 1.0], [2.0, -1.0]])
    # (0.5, 0.5) is beaten by (1, 1); (2, -1) by (2, 0); equal rows do not beat each other.
    assert nondominated(values).tolist() == [True, True, True, False, True, False]
    assert nondominated(np.zeros((1, 4))).tolist() == [True]


def test_quick_study_writes_the_front_and_a_comfort_setting(tmp_path):
    assert main(['--out', str(tmp_path), '--quick']) == 0
    study = json.loads((tmp_path / 'pareto.json').read_text())
    assert (tmp_path / 'figures' / 'pareto.png').read_bytes()[:4] == b'\x89PNG'
    settings = study['settings']
    assert len(settings) == 5 and study['front_size'] == sum(s['on_front'] for s in settings)
    assert [s['law'] for s in settings].count('fuzzy') == 1
    assert set(study['laws']) == {'band_skyhook', 'fuzzy'}
    for law, entry in study['laws'].items():  # each law's own front lies within its grid
        mine = [s for s in settings if s['law'] == law]
        assert entry['front_size'] == sum(s['on_law_front'] for s in mine) >= 1
    # Every point on the front over all laws is on its own law's front.
    assert all(s['on_law_front'] for s in settings if s['on_front'])
    # A fuzzy setting the grid leaves a gain out of takes the profile's value.
    fuzzy = next(s for s in settings if s['law'] == 'fuzzy')
    assert set(fuzzy['gains']) == {'k_a', 'k_v', 'k_u', 'skyhook_damping_N_s_per_m'}
    # c_sky = c_gnd = k_neg = 0 asks for no force: the law is passive (0 A), reductions 0.
    zero = next(s for s in settings if s['law'] == 'band_skyhook' and not any(
        s['gains'].values()))
    assert all(abs(v) < 1e-9 for v in zero['reduction_pct'].values()), zero
    comfort = study['comfort_tuned']
    if comfort is not None:  # it respects its own rule: deflection, tyre load no worse
        assert comfort['reduction_pct']['rms_deflection'] >= 0
        assert comfort['reduction_pct']['rms_tire_load'] >= 0
        safe = [s for s in settings if s['reduction_pct']['rms_deflection'] >= 0
                and s['reduction_pct']['rms_tire_load'] >= 0]
        assert comfort['reduction_pct']['wk_rms_accel'] == max(
            s['reduction_pct']['wk_rms_accel'] for s in safe)
    # A second run into the same folder is refused (nothing overwritten unasked).
    before = (tmp_path / 'pareto.json').read_bytes()
    with pytest.raises(SystemExit) as refused:
        main(['--out', str(tmp_path), '--quick'])
    assert refused.value.code == 2
    assert (tmp_path / 'pareto.json').read_bytes() == before
