# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
What every package's tests set up first: localhost-only DDS, their own domain, no screen.

Each package's ``test/conftest.py`` calls :func:`configure` before anything imports rclpy
and :func:`clean_shared_memory` when the session ends. ROS traffic stays on this machine
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``); a test session takes a domain id of its own
(100 or 101, by process id), never the default 0 nor the 42 of ``scripts/env.sh`` that a
demo may be using; the graph tests pick a fresh id per test from 60-99 on top of that.
"""
from __future__ import annotations

import os
from pathlib import Path
import subprocess
import sys
from typing import Sequence

__all__ = ['configure', 'register_markers', 'clean_shared_memory', 'SESSION_DOMAINS',
           'LICENSE_HEADER', 'files_without_license_header', 'flake8_in_fresh_interpreter',
           'run_on_terminal']

#: The first two lines of every Python file of mrsus (what ament_copyright would check; it is
#: not on PyPI, so :func:`files_without_license_header` stands in for it).
LICENSE_HEADER = ('# Copyright 2026 mrsus maintainers', '# SPDX-License-Identifier: Apache-2.0')
#: Domain ids a test session takes (by process id).
SESSION_DOMAINS = (100, 101)


def configure(package_dir: str | Path | None = None) -> None:
    """Set the test environment variables (call at the top of a conftest)."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ['ROS_DOMAIN_ID'] = str(SESSION_DOMAINS[os.getpid() % len(SESSION_DOMAINS)])
    os.environ.setdefault('MPLBACKEND', 'Agg')
    if package_dir is not None and 'NUMBA_CACHE_DIR' not in os.environ:
        os.environ['NUMBA_CACHE_DIR'] = str(Path(package_dir).resolve() / '.numba_cache')


def register_markers(config) -> None:
    """Register the linter markers ament_lint's pytest plugin would add (not on PyPI)."""
    for name in ('linter', 'flake8', 'pep257', 'copyright'):
        config.addinivalue_line('markers', f'{name}: a code-style check ({name})')


def clean_shared_memory() -> None:
    """Remove the Fast DDS shared-memory files of processes the tests killed."""
    try:
        subprocess.run(['fastdds', 'shm', 'clean'], capture_output=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        pass


def files_without_license_header(package_dir: str | Path) -> list[str]:
    """
    Python files under ``package_dir`` whose first lines are not :data:`LICENSE_HEADER`.

    A shebang line may come first. Build outputs and caches are skipped.
    """
    root = Path(package_dir).resolve()
    missing = []
    for path in sorted(root.rglob('*.py')):
        rel = path.relative_to(root)
        if any(part.startswith('.') or part in ('build', 'install', 'log', '__pycache__')
               or part.endswith('.egg-info') for part in rel.parts):
            continue
        lines = path.read_text(encoding='utf-8', errors='replace').splitlines()
        if lines and lines[0].startswith('#!'):
            lines = lines[1:]
        if tuple(line.rstrip() for line in lines[:2]) != LICENSE_HEADER:
            missing.append(str(rel))
    return missing


#: ament_flake8 over the current folder, in an interpreter of its own (see below).
_FLAKE8 = ('import sys\n'
           'from ament_flake8.main import main_with_errors\n'
           'rc, errors = main_with_errors(argv=sys.argv[1:])\n'
           'raise SystemExit(rc)\n')


def flake8_in_fresh_interpreter(package_dir: str | Path,
                                paths: Sequence[str] = ()) -> tuple[int, str]:
    """
    Run the ament flake8 linter in ``package_dir``; return its status and output.

    ``paths`` (relative to it) narrows the check; by default the whole folder.

    flake8 forks a pool of checkers. Forked from a test process whose earlier tests left
    threads (rclpy, bus readers), a checker can deadlock on a lock some thread held at the
    fork (seen once in CI: the suite hung), so the linter runs in a fresh interpreter.
    """
    done = subprocess.run([sys.executable, '-c', _FLAKE8, *paths], cwd=Path(package_dir),
                          capture_output=True, text=True, timeout=600)
    return done.returncode, done.stdout + done.stderr


def run_on_terminal(argv: Sequence[str], timeout_s: float = 300.0,
                    cwd: str | Path | None = None) -> str:
    """
    Run ``argv`` with stdout and stderr on a pseudo-terminal; return what it wrote.

    What a progress bar needs to be seen (``isatty()``). ``timeout_s`` (s) only bounds a hang;
    a non-zero exit status fails with the output.
    """
    import time
    master, slave = os.openpty()
    proc = subprocess.Popen(list(argv), stdout=slave, stderr=slave, stdin=subprocess.DEVNULL,
                            cwd=cwd)
    os.close(slave)
    chunks, deadline = [], time.monotonic() + timeout_s
    try:
        while time.monotonic() < deadline:
            try:
                data = os.read(master, 4096)
            except OSError:  # the child closed the terminal
                break
            if not data:
                break
            chunks.append(data)
    finally:
        os.close(master)
        if proc.poll() is None and time.monotonic() >= deadline:
            proc.kill()
    text = b''.join(chunks).decode(errors='replace')
    assert proc.wait(30) == 0, text
    return text
