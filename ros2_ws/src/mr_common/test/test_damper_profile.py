# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""A damper profile folder: written, read back, and refused in one line when it is not whole."""
import json

from mr_common.damper_profile import (assemble_profile, MANIFEST_FILE, ProfileError,
                                      read_profile, REQUIRED_FILES, write_manifest)
from mr_common.provenance import file_sha256
import pytest


def _sources(tmp_path):
    src = tmp_path / 'src'
    src.mkdir()
    for name, text in (('d.yaml', 'model: spencer\n'), ('w.npz', 'npz'), ('w.json', '{}'),
                       ('g.yaml', 'default_profile: damper\n'), ('r.json', '{"a": 1}')):
        (src / name).write_text(text)
    return src


def _profile(tmp_path):
    src = _sources(tmp_path)
    return assemble_profile(tmp_path / 'p', src / 'd.yaml', src / 'w', src / 'g.yaml', 'damper',
                            reports={'r.json': src / 'r.json'}, inputs={'record': 'ab' * 32},
                            notes={'command': 'calibrate_damper ...'})


def test_round_trip_every_file_with_its_sha256(tmp_path):
    profile = _profile(tmp_path)
    assert profile.gains_profile == 'damper'
    assert profile.damper.read_text() == 'model: spencer\n'
    assert profile.weights.with_suffix('.npz').read_text() == 'npz'
    assert profile.gains.name == 'gains.yaml'
    files = profile.manifest['files']
    assert set(files) == set(REQUIRED_FILES) | {'reports/r.json'}
    assert all(file_sha256(profile.root / n) == h for n, h in files.items())
    assert profile.manifest['inputs'] == {'record': 'ab' * 32}
    # Hidden work folders (calibrate_damper's .work) are not part of the profile.
    (profile.root / '.work').mkdir()
    (profile.root / '.work' / 'x.json').write_text('{}')
    write_manifest(profile.root, 'damper')
    assert '.work/x.json' not in read_profile(profile.root).manifest['files']


@pytest.mark.parametrize('damage, words', [
    (lambda root: (root / 'inverse.npz').write_text('changed'), 'does not match the manifest'),
    (lambda root: (root / 'gains.yaml').unlink(), 'missing or unreadable'),
    (lambda root: (root / MANIFEST_FILE).unlink(), 'missing; a profile folder needs'),
    (lambda root: (root / MANIFEST_FILE).write_text('{not json'), 'unreadable'),
    (lambda root: (root / MANIFEST_FILE).write_text('{"format": 7}'), 'not a format-1'),
])
def test_a_damaged_profile_is_one_line_naming_the_file(tmp_path, damage, words):
    profile = _profile(tmp_path)
    damage(profile.root)
    with pytest.raises(ProfileError) as err:
        read_profile(profile.root)
    assert words in str(err.value) and '\n' not in str(err.value)


def test_a_manifest_without_a_required_file_or_leaving_the_folder(tmp_path):
    profile = _profile(tmp_path)
    manifest = json.loads((profile.root / MANIFEST_FILE).read_text())
    del manifest['files']['damper.yaml']
    (profile.root / MANIFEST_FILE).write_text(json.dumps(manifest))
    with pytest.raises(ProfileError, match='does not list damper.yaml'):
        read_profile(profile.root)
    manifest['files']['damper.yaml'] = file_sha256(profile.damper)
    manifest['files']['../outside'] = '0' * 64
    (profile.root / MANIFEST_FILE).write_text(json.dumps(manifest))
    with pytest.raises(ProfileError, match='leaves the folder'):
        read_profile(profile.root)
    with pytest.raises(ProfileError, match='no such profile folder'):
        read_profile(tmp_path / 'nowhere')
    with pytest.raises(ProfileError, match='cannot write a profile without'):
        write_manifest(tmp_path / 'src', 'damper')
