"""Set-up of this package's tests: localhost-only DDS, a non-interactive matplotlib, numba's
cache in the repository's .cache (as tests/conftest.py does)."""
import os
from pathlib import Path

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(100 + os.getpid() % 2))
os.environ.setdefault('MPLBACKEND', 'Agg')
os.environ.setdefault('NUMBA_CACHE_DIR', str(Path(__file__).resolve().parents[4] / '.cache'
                                              / 'numba'))
