# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Modal law: twin equality, modal decomposition, band limits, registry entry."""
from __future__ import annotations

from mr_damper_plant import BoucWenDamper
from mr_damper_plant.full_vehicle import FullVehicleParams
from mr_suspension_control.laws import kernels as lk
from mr_suspension_control.laws.modal import modal_forces, modal_forces_kernel, modal_matrices
from mr_suspension_control.laws.registry import get_law
import numpy as np
import pytest

P = FullVehicleParams(cg_to_front_axle_m=1.1, cg_to_rear_axle_m=1.5, track_rear_m=1.5)
BANDS = np.stack([lk.band_vector(BoucWenDamper())] * 4)
RATIO = np.array([0.7, 0.7, 0.9, 0.9])


def wide():
    """Return a band so wide it never clips: the unclipped arithmetic shows."""
    b = BANDS.copy()
    b[:, 0:6] = 0.0
    b[:, 0], b[:, 3] = -1e9, 1e9  # [-1e9, 1e9] N at a unit stroke rate
    return b


def test_twin_equals_reference():
    _, est, spr = modal_matrices(P.lever_x(), P.lever_y())
    rng = np.random.default_rng(0)
    out = np.empty(4)
    for _ in range(200):
        v, x, r = rng.normal(0, 0.3, 4), rng.normal(0, 0.01, 4), rng.normal(0, 0.3, 4)
        g = rng.uniform(0, 2e4, 3)
        ref = modal_forces(v, x, r, g, est, spr, RATIO, BANDS)
        modal_forces_kernel(v, x, r, g, est, spr, RATIO, BANDS, out)
        assert np.allclose(ref, out, rtol=1e-12, atol=1e-9)


def test_modes_are_separated_and_opposed():
    jac, est, spr = modal_matrices(P.lever_x(), P.lever_y())
    gains = np.array([4000.0, 5000.0, 1500.0])
    rate = np.full(4, 1.0)  # any positive stroke rate; the band is wide
    for mode in range(3):
        qdot = np.zeros(3)
        qdot[mode] = 0.2
        v_b = jac @ qdot
        assert np.allclose(est @ v_b, qdot)
        req = modal_forces(v_b, np.zeros(4), rate, gains, est, spr, RATIO, wide())
        body_force = -RATIO * req              # on the body at each corner
        wrench = jac.T @ body_force
        expected = np.zeros(3)
        expected[mode] = -gains[mode] * 0.2
        assert np.allclose(wrench, expected, atol=1e-9)


def test_requests_stay_in_each_dampers_band():
    _, est, spr = modal_matrices(P.lever_x(), P.lever_y())
    rng = np.random.default_rng(1)
    dampers = [BoucWenDamper()] * 4
    for _ in range(100):
        v, x, r = rng.normal(0, 1.0, 4), rng.normal(0, 0.02, 4), rng.normal(0, 0.5, 4)
        req = modal_forces(v, x, r, np.array([3e4, 3e4, 1e4]), est, spr, RATIO, BANDS)
        for i, d in enumerate(dampers):
            lo = d.quasi_static_force(False, x[i], r[i])
            hi = d.quasi_static_force(True, x[i], r[i])
            assert min(lo, hi) - 1e-9 <= req[i] <= max(lo, hi) + 1e-9


def test_registry_holds_the_modal_law():
    law = get_law('modal_skyhook')
    assert law.force and law.scope == 'vehicle' and not law.in_node
    assert law.gain_names == ('heave_damping_N_s_per_m', 'pitch_damping_N_m_s_per_rad',
                              'roll_damping_N_m_s_per_rad')
    with pytest.raises(ValueError):
        law.make()
