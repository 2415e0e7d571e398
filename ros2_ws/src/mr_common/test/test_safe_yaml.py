# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""YAML files are untrusted: aliases, huge files and binary data are refused in one line."""
from mr_common import safe_yaml
import pytest

BOMB = ('a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n'
        + ''.join(f'{c}: &{c} [*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p},*{p}]\n'
                  for p, c in zip('abcdefgh', 'bcdefghi')))


def test_an_alias_bomb_is_refused_before_it_expands(tmp_path):
    path = tmp_path / 'bomb.yaml'
    path.write_text(BOMB)
    assert len(BOMB) < 600
    with pytest.raises(safe_yaml.YamlFileError, match='aliases'):
        safe_yaml.load(path)


def test_size_binary_and_syntax(tmp_path):
    big = tmp_path / 'big.yaml'
    big.write_text('x: ' + '1' * (safe_yaml.MAX_BYTES + 10))
    with pytest.raises(safe_yaml.YamlFileError, match='larger than'):
        safe_yaml.load(big)
    binary = tmp_path / 'bin.yaml'
    binary.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(safe_yaml.YamlFileError):
        safe_yaml.load(binary)
    broken = tmp_path / 'broken.yaml'
    broken.write_text('a: [1, 2')
    with pytest.raises(safe_yaml.YamlFileError, match='not valid YAML') as info:
        safe_yaml.load(broken)
    assert '\n' not in str(info.value) and str(broken) in str(info.value)


def test_ordinary_files_load_as_safe_load_would(tmp_path):
    path = tmp_path / 'ok.yaml'
    path.write_text('a: 1\nb: [1.5, two]\nc: {d: true}\n')
    assert safe_yaml.load(path) == {'a': 1, 'b': [1.5, 'two'], 'c': {'d': True}}
