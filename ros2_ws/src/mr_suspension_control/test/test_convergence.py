# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The clairvoyant window measurement's summary: when it says converged, and by how much."""
from mr_suspension_control.study.convergence import (CONVERGED_PT, reproduce_commands,
                                                     summarise)


def _entry(seed, window, reduction, max_iter=200, road='iso8608_C'):
    return {'profile': 'paper_calibrated', 'road': road, 'seed': seed, 'window': window,
            'commit': window // 2 if window < 11000 else window, 'terminal_weight': 0.0,
            'max_iter': max_iter, 'reduction_pct': reduction, 'wall_s': 1.0,
            'solver': {'ipopt_failures': 0, 'windows': 1}}


def _data(entries):
    return {'entries': entries, 'study_config': {'duration_s': 11.0, 'dt_s': 1e-3,
                                                 'clairvoyant_window': 600,
                                                 'clairvoyant_commit': 300}}


def test_converged_gap_and_settling_window():
    data = _data([_entry(1, 600, 10.0), _entry(1, 1200, 11.0), _entry(1, 2400, 11.45),
                  _entry(1, 11000, 11.5), _entry(2, 600, 12.0), _entry(2, 1200, 13.0),
                  _entry(2, 2400, 13.45), _entry(2, 11000, 13.5)])
    s = summarise(data)['iso8608_C']
    assert s['seeds'] == [1, 2] and s['converged']
    assert s['settles_at'] == (2400, 1200)
    assert abs(s['gap_pt'] - 1.5) < 1e-12 and abs(s['step_pt'] - 0.05) < 1e-12


def test_not_converged_and_variants_kept_apart():
    longest = 11.0 + 3 * CONVERGED_PT
    data = _data([_entry(1, 600, 10.0), _entry(1, 2400, 11.0), _entry(1, 11000, longest),
                  _entry(1, 11000, 20.0, max_iter=1000), _entry(2, 2400, 50.0)])
    s = summarise(data)['iso8608_C']
    assert not s['converged'] and s['seeds'] == [1]  # seed 2 lacks the study's window
    assert [r[0] for r in s['windows']] == [600, 2400, 11000]
    assert abs(s['windows'][-1][2] - longest) < 1e-12  # not the variant's
    commands = reproduce_commands(data)
    assert any('--max-iter 1000' in c for c in commands)
    assert any('--seeds 1 --windows 600:300 11000:11000' in c for c in commands)
