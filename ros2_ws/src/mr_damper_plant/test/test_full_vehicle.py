# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Full vehicle: twin equality, symmetry, front/rear decoupling, dissipation, bad files."""
from __future__ import annotations

from dataclasses import replace

from mr_damper_plant import BoucWenDamper, load_damper, ParameterError, QuarterCar
from mr_damper_plant.full_vehicle import (CORNERS, FullVehicle, FullVehicleParams,
                                          load_full_vehicle, quarter_car_equivalent)
from mr_damper_plant.two_track import make_two_track_road, two_track_iso8608
import numpy as np
import pytest
import yaml

DT = 1e-3


def softer_damper() -> BoucWenDamper:
    """Return a second damper (rear) with other current laws, exercising per-corner tables."""
    p = load_damper()
    return BoucWenDamper(replace(p, c0_N_s_per_mm=(1.2, 2.5), alpha_N=(10.0, 40.0),
                                 lag_rate_per_s=80.0))


def drive(car: FullVehicle, road, commands):
    """Step along ``road`` (4, n + 1) with ``commands`` (n, 4); states after each step."""
    n = road.shape[-1] - 1
    states = np.empty((n, car.state.shape[0]))
    for k in range(n):
        car.step(commands[k], road[:, k], road[:, k + 1])
        states[k] = car.state[:, 0]
    return states


def test_numba_twin_equals_the_numpy_reference():
    params = FullVehicleParams(cg_to_front_axle_m=1.15, cg_to_rear_axle_m=1.45,
                               track_rear_m=1.5, anti_roll_front_N_per_m=12000.0,
                               anti_roll_rear_N_per_m=4000.0,
                               installation_ratio=(0.65, 0.65, 0.8, 0.8), seat_y_m=0.4)
    dampers = (BoucWenDamper(),) * 2 + (softer_damper(),) * 2
    road = make_two_track_road('pothole', 15.0, 1.5, DT, seed=4)
    commands = np.random.default_rng(1).uniform(-0.2, 1.3, (road.shape[1] - 1, 4))
    commands[::97] = np.nan
    ref = FullVehicle(params, dampers, backend='numpy')
    fast = FullVehicle(params, dampers, backend='numba')
    a, b = drive(ref, road, commands), drive(fast, road, commands)
    scale = np.abs(a).max(axis=0) + 1e-12
    assert np.max(np.abs(a - b) / scale) < 1e-9
    m_ref, m_fast = ref.measure(), fast.measure()
    for name in m_ref:
        assert np.allclose(m_ref[name], m_fast[name], rtol=1e-9, atol=1e-9), name
    one = fast.measure_one()
    assert np.allclose(one.body_acceleration, m_fast['body_acceleration'][:, 0])
    assert one.seat_acceleration == pytest.approx(float(m_fast['seat_acceleration'][0]))


def test_identical_left_and_right_tracks_give_no_roll():
    params = FullVehicleParams(anti_roll_front_N_per_m=20000.0)
    road = two_track_iso8608('D', 20.0, 2.0, DT, seed=2)
    road[1], road[3] = road[0], road[2]
    commands = np.tile(np.random.default_rng(0).uniform(0, 1, (road.shape[1] - 1, 2)), (1, 2))
    commands = commands[:, [0, 0, 1, 1]]
    states = drive(FullVehicle(params), road, commands)
    assert np.abs(states[:, 0]).max() > 1e-3     # it heaves
    assert np.abs(states[:, 2]).max() == 0.0     # roll, exactly
    assert np.abs(states[:, 5]).max() == 0.0


def test_dynamic_index_one_decouples_into_four_quarter_cars():
    # a != b, so front and rear quarter cars differ (m b / 2L and m a / 2L).
    a, b, m = 1.15, 1.45, 1600.0
    params = FullVehicleParams(body_mass_kg=m, cg_to_front_axle_m=a, cg_to_rear_axle_m=b,
                               pitch_inertia_kg_m2=m * a * b,
                               installation_ratio=(0.7, 0.7, 0.9, 0.9),
                               tire_stiffness_N_per_m=(200e3, 200e3, 180e3, 180e3))
    assert params.dynamic_index == pytest.approx(1.0)
    dampers = (BoucWenDamper(),) * 2 + (softer_damper(),) * 2
    road = two_track_iso8608('C', 20.0, 3.0, DT, seed=9)
    road[1], road[3] = road[0], road[2]  # no roll input
    n = road.shape[1] - 1
    rng = np.random.default_rng(3)
    front_cmd, rear_cmd = rng.uniform(0, 1, n), rng.uniform(0, 1, n)
    commands = np.column_stack([front_cmd, front_cmd, rear_cmd, rear_cmd])
    car = FullVehicle(params, dampers)
    for k in range(n):
        car.step(commands[k], road[:, k], road[:, k + 1])
        if k == n // 2:
            mid = car.measure()
    final = car.measure()
    for corner in (0, 2):
        qc = QuarterCar(quarter_car_equivalent(params, corner), dampers[corner])
        for k in range(n):
            qc.step(commands[k, corner], road[corner, k], road[corner, k + 1])
            if k == n // 2:
                qmid = qc.measure()
        qend = qc.measure()
        for got, want in ((mid, qmid), (final, qend)):
            for name in ('body_velocity', 'deflection', 'tire_load', 'damper_force',
                         'body_acceleration'):
                value, expected = got[name][corner, 0], getattr(want, name)[0]
                scale = max(abs(expected), 1e-3)
                assert abs(value - expected) / scale < 1e-8, (CORNERS[corner], name)


def test_every_damper_dissipates_on_every_closed_cycle():
    freq, periods, dt = 1.5, 8, DT
    n = int(round(periods / freq / dt))
    t = np.arange(n + 1) * dt
    phases = np.array([0.0, 0.5 * np.pi, 0.3, 0.5 * np.pi + 0.3])
    road = 0.02 * np.sin(2 * np.pi * freq * t[None, :] + phases[:, None])
    params = FullVehicleParams(anti_roll_front_N_per_m=8000.0)
    car = FullVehicle(params, (BoucWenDamper(),) * 2 + (softer_damper(),) * 2)
    currents = np.array([0.0, 0.3, 0.7, 1.0])
    strokes, forces = np.empty((n, 4)), np.empty((n, 4))
    for k in range(n):
        car.step(currents, road[:, k], road[:, k + 1])
        m = car.measure()
        strokes[k], forces[k] = m['stroke'][:, 0], m['damper_force'][:, 0]
    per = int(round(1.0 / freq / dt))
    for c in range(2, periods):  # closed cycles after the start transient
        seg = slice(c * per, (c + 1) * per + 1)
        s, f = strokes[seg], forces[seg]
        work = np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(s, axis=0), axis=0)  # J per cycle
        assert np.all(work > 0), (c, work)


def write(tmp_path, data, name='fv.yaml'):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(data))
    return path


def test_shipped_file_is_the_paper_quarter_car_on_four_corners():
    p = load_full_vehicle()
    assert p.body_mass_kg == 1600.0 and p.unsprung_mass_kg == (50.0,) * 4
    assert p.spring_stiffness_N_per_m == (35e3,) * 4 and p.tire_stiffness_N_per_m == (200e3,) * 4
    for corner in range(4):
        assert quarter_car_equivalent(p, corner).sprung_mass_kg == pytest.approx(400.0)


@pytest.mark.parametrize('edit, words', [
    (lambda d: d.pop('roll_inertia_kg_m2'), 'missing key'),
    (lambda d: d.update(body_mass_kg=-1600.0), 'body_mass_kg must be > 0'),
    (lambda d: d.update(spring_stiffness_N_per_m=[35e3, 35e3, -1.0, 35e3]), 'rear_left'),
    (lambda d: d.update(unsprung_mass_kg=[50.0, 50.0]), 'list of 4'),
    (lambda d: d.update(anti_roll_rear_N_per_m=-5.0), 'anti_roll_rear_N_per_m'),
    (lambda d: d.update(tire_stiffnes=1.0), 'unknown key'),
])
def test_bad_full_vehicle_files_are_refused_naming_the_value(tmp_path, edit, words):
    data = yaml.safe_load(open(load_full_vehicle.__globals__['default_full_vehicle_path']()))
    edit(data)
    with pytest.raises(ParameterError, match=words):
        load_full_vehicle(write(tmp_path, data))


def test_a_foreign_damper_file_names_its_corner(tmp_path):
    data = yaml.safe_load(open(load_full_vehicle.__globals__['default_full_vehicle_path']()))
    write(tmp_path, {'sprung_mass_kg': 400.0}, 'foreign.yaml')
    data['damper_yaml'] = ['', '', 'foreign.yaml', '']
    params = load_full_vehicle(write(tmp_path, data))
    with pytest.raises(ParameterError, match='rear_left damper'):
        FullVehicle(params)
