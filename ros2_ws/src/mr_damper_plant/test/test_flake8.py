# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The ament flake8 linter over this package (as ros2/examples runs it)."""
from pathlib import Path

from mr_common.testing import flake8_in_fresh_interpreter
import pytest


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    rc, output = flake8_in_fresh_interpreter(Path(__file__).resolve().parents[1])
    assert rc == 0, 'Found code style errors / warnings:\n' + output[-20000:]
