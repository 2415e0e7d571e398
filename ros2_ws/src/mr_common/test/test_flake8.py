# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The ament flake8 linter over this package (as ros2/examples runs it)."""
from pathlib import Path
import subprocess
import sys

import pytest

#: flake8 forks a pool of checkers. Forked from this test process, whose earlier tests may
#: have left threads (rclpy, bus readers), a checker can deadlock on a lock some thread
#: held at the fork (seen once in CI: the suite hung), so the linter runs in a fresh
#: interpreter.
_LINT = ('from ament_flake8.main import main_with_errors\n'
         'rc, errors = main_with_errors(argv=[])\n'
         'raise SystemExit(rc)\n')


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    done = subprocess.run([sys.executable, '-c', _LINT], cwd=Path(__file__).resolve().parents[1],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, \
        'Found code style errors / warnings:\n' + (done.stdout + done.stderr)[-20000:]
