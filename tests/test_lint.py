# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The packages' linters over the repository's own Python: tests/ and scripts/."""
from pathlib import Path

from ament_pep257.main import main as pep257
from mr_common.testing import (files_without_license_header, flake8_in_fresh_interpreter,
                               LICENSE_HEADER)
import pytest

ROOT = Path(__file__).resolve().parents[1]
CHECKED = ('tests', 'scripts')


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    rc, output = flake8_in_fresh_interpreter(ROOT, CHECKED)
    assert rc == 0, 'Found code style errors / warnings:\n' + output[-20000:]


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    assert pep257(argv=[str(ROOT / d) for d in CHECKED]) == 0, 'Found code style errors'


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright():
    for folder in CHECKED:
        missing = files_without_license_header(ROOT / folder)
        assert not missing, f'{folder}: files without the header {LICENSE_HEADER}: {missing}'
