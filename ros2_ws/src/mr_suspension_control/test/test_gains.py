# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The tuned-gains file: round trip, the shipped file, and clear errors."""
from mr_damper_plant.params import ParameterError
from mr_suspension_control.laws.gains import (default_gains_path, load_gains_file,
                                              load_tuned_gains, write_gains_file)
import pytest

PROFILE = {'speed_m_per_s': 16.0, 'installation_ratio': 0.6, 'laws': {
    'passive': {}, 'skyhook': {'on_current_A': 1.0},
    'fuzzy': {'k_a': 2.0, 'k_v': 3.0, 'k_u': 4.0, 'skyhook_damping_N_s_per_m': 2000.0},
    'ours': {'skyhook_damping_N_s_per_m': 5000.0, 'groundhook_damping_N_s_per_m': 10.0,
             'negative_stiffness_N_per_m': 20000.0}}}


def test_round_trip(tmp_path):
    path = tmp_path / 'gains.yaml'
    write_gains_file(path, {'a': PROFILE, 'b': PROFILE}, 'b', header='made by a test')
    assert path.read_text().startswith('# made by a test')
    gains = load_tuned_gains(path=path)
    assert gains['fuzzy'] == {'k_a': 2.0, 'k_v': 3.0, 'k_u': 4.0,
                              'skyhook_damping_N_s_per_m': 2000.0}
    # via the alias 'ours'
    assert load_tuned_gains('a', path)['band_skyhook']['groundhook_damping_N_s_per_m'] == 10.0


def test_shipped_file_is_valid_and_tuned():
    data = load_gains_file(default_gains_path())
    assert set(data['profiles']) == {'as_printed', 'paper_calibrated'}
    fuzzy = load_tuned_gains()['fuzzy']
    assert all(1.0 <= fuzzy[k] <= 10.0 for k in ('k_a', 'k_v', 'k_u'))


@pytest.mark.parametrize('text, message', [
    ('default_profile: a\nprofiles: {a: {laws: {fuzzy: {K_a: 1}}}}', 'needs keys'),
    ('default_profile: a\nprofiles: {a: {laws: {warp: {}}}}', 'unknown law'),
    ('default_profile: a\nprofiles: {a: {laws: {skyhook: {on_current_A: -1}}}}',
     'must be a number in'),
    ('[1, 2', 'not valid YAML'),
    ('just text', 'expected keys'),
])
def test_bad_files_are_refused_with_the_field_named(tmp_path, text, message):
    path = tmp_path / 'gains.yaml'
    path.write_text(text)
    with pytest.raises(ParameterError, match=message):
        load_gains_file(path)


def test_missing_file_and_unknown_profile(tmp_path):
    with pytest.raises(ParameterError, match='not found'):
        load_gains_file(tmp_path / 'nope.yaml')
    path = tmp_path / 'gains.yaml'
    write_gains_file(path, {'a': PROFILE}, 'a')
    with pytest.raises(ParameterError, match='not in'):
        load_tuned_gains('zzz', path)
