# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
What every package's tests set up first: localhost-only DDS, their own domain, no screen.

Each package's ``test/conftest.py`` calls :func:`configure` before anything imports rclpy
and :func:`clean_shared_memory` when the session ends. ROS traffic stays on this machine
(``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``); a test session takes a domain id of its own
from 100-139, never the default 0 nor the 42 of ``scripts/env.sh`` that a demo may be
using, and the graph tests take a block of ids from 60-99 on top of that, a fresh one per
test in turn. An id is claimed with an exclusive lock on a file (:func:`claim_domains`), held
until the process ends, so concurrent sessions on one host (two checkouts, pytest-xdist
workers) never share one.
"""
from __future__ import annotations

import fcntl
import os
from pathlib import Path
import subprocess
import sys
import tempfile
from typing import Sequence

__all__ = ['configure', 'register_markers', 'clean_shared_memory', 'SESSION_DOMAINS',
           'GRAPH_DOMAINS', 'claim_domains',
           'LICENSE_HEADER', 'files_without_license_header', 'flake8_in_fresh_interpreter',
           'run_on_terminal']

#: The first two lines of every Python file of mrsus (what ament_copyright would check; it is
#: not on PyPI, so :func:`files_without_license_header` stands in for it).
LICENSE_HEADER = ('# Copyright 2026 mrsus maintainers', '# SPDX-License-Identifier: Apache-2.0')
#: Domain ids test sessions take, one each (:func:`claim_domains`).
SESSION_DOMAINS = range(100, 140)
#: Domain ids the graph tests take, a block per session (:func:`claim_domains`).
GRAPH_DOMAINS = range(60, 100)
_claimed: dict[int, int] = {}   # domain id -> the descriptor of its lock file, kept open


def claim_domains(pool: Sequence[int], count: int = 1) -> list[int]:
    """
    Claim ``count`` ROS domain ids of ``pool`` for the rest of this process.

    Each id is claimed with an exclusive, non-blocking ``flock`` on
    ``$TMPDIR/mrsus-ros-domain-<id>.lock``; the kernel releases it when the process ends,
    however it ends, so an id of a killed session is free again at once. Ids this process
    already holds are not claimed twice. Where fewer than ``count`` ids are free (more
    concurrent sessions than the pool allows), the rest are taken by process id, as before
    these locks existed, and may be shared.

    Parameters
    ----------
    pool : sequence of int
        Candidate domain ids (0-232 for DDS).
    count : int
        How many ids are wanted.

    Returns
    -------
    list of int
        ``count`` distinct ids of ``pool``, in the pool's order.

    """
    got = []
    for domain in pool:
        if len(got) == count:
            break
        if domain in _claimed:
            continue
        path = Path(tempfile.gettempdir()) / f'mrsus-ros-domain-{domain}.lock'
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue
        _claimed[domain] = fd
        got.append(domain)
    start = os.getpid() % len(pool)
    rest = [pool[(start + k) % len(pool)] for k in range(len(pool))]
    got += [d for d in rest if d not in got][:count - len(got)]
    return got


def configure(package_dir: str | Path | None = None) -> None:
    """Set the test environment variables (call at the top of a conftest)."""
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    os.environ['ROS_DOMAIN_ID'] = str(claim_domains(SESSION_DOMAINS)[0])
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
