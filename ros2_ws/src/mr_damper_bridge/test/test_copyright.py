# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Every Python file of this package starts with the project's copyright and license lines."""
from pathlib import Path

from mr_common.testing import files_without_license_header, LICENSE_HEADER
import pytest


@pytest.mark.copyright
@pytest.mark.linter
def test_copyright():
    missing = files_without_license_header(Path(__file__).resolve().parent.parent)
    assert not missing, f'files without the header {LICENSE_HEADER}: {missing}'
