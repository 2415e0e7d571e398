# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Test set-up of the cross-package tests (mr_common.testing): localhost-only DDS, own domain."""
from pathlib import Path

from mr_common import testing

testing.configure(Path(__file__).parent)


def pytest_configure(config):
    testing.register_markers(config)


def pytest_sessionfinish(session, exitstatus):
    testing.clean_shared_memory()
