"""Shared helpers of the graph tests (imported by test_graph_*.py and test_recording.py).

* ``ros_env`` fixture: localhost-only discovery and a ROS domain id of its
  own per test (from a range, by process id and a counter), so parallel test
  runs on this machine do not hear each other.
* ``make_inverse()``: the shipped Elman run time if its weights are there,
  else a stateless numerical inverse with the same interface (the graph and
  the offline loop then use the same stand-in).
"""
from __future__ import annotations

import itertools
import os
import subprocess

import numpy as np
import pytest

_DOMAINS = range(60, 100)
_counter = itertools.count()


def next_domain() -> int:
    return _DOMAINS[(os.getpid() * 7 + next(_counter)) % len(_DOMAINS)]


@pytest.fixture
def ros_env(monkeypatch):
    """Set ROS_DOMAIN_ID (fresh) and ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST; yield the id."""
    domain = next_domain()
    monkeypatch.setenv('ROS_DOMAIN_ID', str(domain))
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    yield domain


def shm_clean() -> None:
    """Remove Fast DDS shared-memory files left by killed processes."""
    try:
        subprocess.run(['fastdds', 'shm', 'clean'], capture_output=True, timeout=20)
    except (OSError, subprocess.SubprocessError):
        pass


class StatelessInverse:
    """Stand-in inverse: the damper's numerical inverse with z saturated in the direction of
    motion (no hidden state), NaN-safe, clamped to [0, I_max]."""

    def __init__(self) -> None:
        from mr_damper_plant.damper import BoucWenDamper
        self.damper = BoucWenDamper()
        self.current_max_A = self.damper.current_max_A

    def predict(self, stroke_m, stroke_rate_m_per_s, force_request_N):
        x = np.asarray(stroke_m, dtype=float)
        v = np.asarray(stroke_rate_m_per_s, dtype=float)
        f = np.asarray(force_request_N, dtype=float)
        ok = np.isfinite(x) & np.isfinite(v) & np.isfinite(f)
        x, v, f = (np.where(ok, a, 0.0) for a in (x, v, f))
        z = np.sign(v) * self.damper.coefficients(0.0).z_saturation
        current = self.damper.invert(f, x, v, z, 1e-3)
        return np.where(ok, current, 0.0)

    def reset(self) -> None:
        pass


def make_inverse():
    """A fresh inverse model: the shipped Elman weights, else :class:`StatelessInverse`."""
    try:
        from mr_inverse_model.runtime import load_inverse
        return load_inverse()
    except Exception:  # noqa: BLE001 - weights not shipped yet
        return StatelessInverse()


def has_shipped_weights() -> bool:
    try:
        from mr_inverse_model.runtime import load_inverse
        load_inverse()
        return True
    except Exception:  # noqa: BLE001
        return False
