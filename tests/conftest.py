"""Shared test set-up: localhost-only DDS, a non-interactive matplotlib, numba's cache.

ROS traffic stays on this machine (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST). The graph
tests take a ROS domain id of their own per test (``ros_env`` in test_graph_support.py,
60-99); anything else that touches ROS gets this session's id (100 or 101, by process id),
never the default 0 or env.sh's 42 that a demo may be using. At the end of the session,
``fastdds shm clean`` removes the shared-memory files of processes the tests killed.
"""
import os
import subprocess
from pathlib import Path

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ['ROS_DOMAIN_ID'] = str(100 + os.getpid() % 2)
os.environ.setdefault('MPLBACKEND', 'Agg')
os.environ.setdefault('NUMBA_CACHE_DIR', str(Path(__file__).resolve().parent.parent / '.cache'
                                              / 'numba'))


def pytest_sessionfinish(session, exitstatus):
    try:
        subprocess.run(['fastdds', 'shm', 'clean'], capture_output=True, timeout=30)
    except (OSError, subprocess.SubprocessError):
        pass
