# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Where a result came from: the SHA-256 of its input files and the source revision."""
from __future__ import annotations

import hashlib
from pathlib import Path
import subprocess

__all__ = ['file_sha256', 'source_revision']


def file_sha256(path: str | Path | None) -> str:
    """Return the SHA-256 (hex) of the file at ``path``, or '' for no path or an unreadable one."""
    if not path:
        return ''
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return ''


def source_revision() -> str:
    """Return the source revision (``git describe`` of this checkout), or 'unknown'."""
    try:
        out = subprocess.run(['git', 'describe', '--always', '--dirty', '--tags'],
                             cwd=Path(__file__).resolve().parent, capture_output=True,
                             text=True, timeout=5)
        return out.stdout.strip() or 'unknown'
    except (OSError, subprocess.SubprocessError):
        return 'unknown'
