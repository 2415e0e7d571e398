"""Test set-up of mr_damper_plant's own tests: localhost-only DDS, Agg, numba's cache.

Same spirit as the repository's tests/conftest.py: ROS traffic, if any, stays on
this machine and off the default domain; matplotlib never opens a window.
"""
import os
from pathlib import Path

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
os.environ.setdefault('ROS_DOMAIN_ID', str(102 + os.getpid() % 2))
os.environ.setdefault('MPLBACKEND', 'Agg')
os.environ.setdefault('NUMBA_CACHE_DIR', str(Path(__file__).resolve().parents[4] / '.cache'
                                              / 'numba'))
