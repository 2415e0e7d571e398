# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Shared helpers of the graph tests (imported by test_graph_*.py and test_recording.py).

* ``ros_env`` fixture: localhost-only discovery and a ROS domain id of its
  own per test (in turn from a block of ids this session holds a lock on,
  ``mr_common.testing.claim_domains``), so parallel test runs on this machine
  do not hear each other.
* ``InProcessGraph``: a fresh rclpy context for nodes built in the test's process, one
  EventsExecutor to spin them, and their clean-up in the right order.
* ``weights`` fixture: '' (the shipped Elman weights) if they are there,
  else a random Elman file of the same format, so the force path runs the
  real run time and the inverse node loads it itself; ``make_inverse``
  loads the same model for the offline side.
"""
from __future__ import annotations

import itertools
import os
import subprocess

from mr_common import testing
import numpy as np
import pytest

_counter = itertools.count()
_block: list[int] = []


def next_domain() -> int:
    """Return the next domain id of this session's own block (``testing.claim_domains``)."""
    if not _block:
        _block.extend(testing.claim_domains(testing.GRAPH_DOMAINS, 4))
    return _block[next(_counter) % len(_block)]


@pytest.fixture
def ros_env(monkeypatch):
    """Set ROS_DOMAIN_ID (fresh) and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST; yield the id."""
    domain = next_domain()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    yield domain


class InProcessGraph:
    """
    A context manager: a fresh rclpy context and, once :meth:`spin` is called, an executor.

    On exit, whatever happened: every node in :attr:`nodes` is destroyed, then the
    executor shut down, then the context.
    """

    def __init__(self) -> None:
        import rclpy
        from rclpy.context import Context
        self.context = Context()
        rclpy.init(context=self.context)
        self.nodes: list = []   #: destroyed on exit (append as they are built)
        self.executor = None

    def spin(self, *nodes):
        """Add ``nodes`` to :attr:`nodes`, put all on a new EventsExecutor; return it."""
        from rclpy.experimental import EventsExecutor
        self.nodes.extend(nodes)
        self.executor = EventsExecutor(context=self.context)
        for node in self.nodes:
            self.executor.add_node(node)
        return self.executor

    def __enter__(self) -> 'InProcessGraph':
        return self

    def __exit__(self, *exc) -> None:
        import rclpy
        for node in self.nodes:
            node.destroy_node()
        if self.executor is not None:
            self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


def shm_clean() -> None:
    """Remove Fast DDS shared-memory files left by killed processes."""
    try:
        subprocess.run(['fastdds', 'shm', 'clean'], capture_output=True, timeout=20)
    except (OSError, subprocess.SubprocessError):
        pass


#: A Fast DDS profile with a 2 s lease (20 s by default): a killed process stops being a DDS
#: peer within about 2 s, so what waits for it (acknowledgements, a recorder watching the
#: plant) is not held up for 20 s.
SHORT_LEASE_PROFILE = """<?xml version="1.0" encoding="UTF-8" ?>
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="mrsus_short_lease" is_default_profile="true">
    <rtps><builtin><discovery_config>
      <leaseDuration><sec>2</sec></leaseDuration>
      <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
    </discovery_config></builtin></rtps>
  </participant>
</profiles>
"""


def use_short_lease(tmp_path, monkeypatch) -> None:
    """Make the processes a test starts from now on use :data:`SHORT_LEASE_PROFILE`."""
    profile = tmp_path / 'fastdds_short_lease.xml'
    profile.write_text(SHORT_LEASE_PROFILE)
    monkeypatch.setenv('FASTRTPS_DEFAULT_PROFILES_FILE', str(profile))


@pytest.fixture
def procs():
    """Name -> Popen of the processes a test starts; every one still running is killed after."""
    started: dict = {}
    yield started
    for proc in started.values():
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    shm_clean()


def write_test_weights(directory) -> str:
    """
    Write a random (untrained) Elman weight file of the shipped format; return its stem path.

    Lets the force path (fuzzy -> inverse node -> plant) and the Elman context run the real
    run time before trained weights are shipped.
    """
    from mr_damper_plant.damper import BoucWenDamper
    from mr_damper_plant.params import load_damper
    from mr_inverse_model.weight_files import ForceBandCoefficients, InverseWeights, save_weights
    rng = np.random.default_rng(7)
    hidden = 10
    arrays = {'W1': rng.normal(0, 0.8, (hidden, 3)), 'W2': rng.normal(0, 0.3, (hidden, hidden)),
              'b_h': rng.normal(0, 0.3, hidden), 'W3': rng.normal(0, 0.8, (1, hidden)),
              'b_o': np.zeros(1), 'input_mean': np.zeros(3),
              'input_std': np.array([0.01, 0.1, 500.0]), 'output_mean': np.array(0.5),
              'output_std': np.array(0.3)}
    weights = InverseWeights.from_arrays(
        'elman', arrays, current_max_A=1.0,
        force_band=ForceBandCoefficients.from_band(
            BoucWenDamper(load_damper()).quasi_static_band()))
    stem = os.path.join(str(directory), 'elman_test')
    save_weights(stem, weights)
    return stem


def has_shipped_weights() -> bool:
    try:
        from mr_inverse_model.runtime import load_inverse
        load_inverse()
        return True
    except Exception:  # noqa: BLE001
        return False


@pytest.fixture(scope='session')
def weights(tmp_path_factory) -> str:
    """'' (the shipped Elman weights) if they exist, else the path of a random Elman file."""
    if has_shipped_weights():
        return ''
    return write_test_weights(tmp_path_factory.mktemp('weights'))


def make_inverse(weights: str = ''):
    """Return a fresh run-time inverse model of ``weights`` ('' = shipped)."""
    from mr_inverse_model.runtime import load_inverse
    return load_inverse(weights or None)
