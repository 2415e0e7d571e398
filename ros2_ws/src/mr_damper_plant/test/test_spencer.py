# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Spencer (modified Bouc-Wen) model: NumPy reference = numba twin, physics, YAML, dispatch."""
from __future__ import annotations

from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.identification.bench_records import paper_damper_in_volts, spencer_1997_params
from mr_damper_plant.params import DamperParams, load_damper, ParameterError
from mr_damper_plant.quarter_car import QuarterCar
from mr_damper_plant.spencer import (damper_for, driver_lag, driver_lag_reference,
                                     quasi_static_band, quasi_static_force, simulate_record_force,
                                     SpencerDamper)
import numpy as np
import pytest

RATE_HZ = 3000.0


def _stroke(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    t = np.arange(n) / RATE_HZ
    phase = rng.uniform(0, 6)
    x = 0.008 * np.sin(2 * np.pi * 3.0 * t + phase) + 0.002 * np.sin(2 * np.pi * 11 * t)
    v = (0.008 * 2 * np.pi * 3.0 * np.cos(2 * np.pi * 3.0 * t + phase)
         + 0.002 * 2 * np.pi * 11 * np.cos(2 * np.pi * 11 * t))
    return t, x, v


def test_numba_twin_equals_numpy_reference() -> None:
    params = spencer_1997_params()
    t, x, v = _stroke(3000)
    command = np.clip(np.random.default_rng(1).uniform(-0.2, 2.5, t.size), 0, None)
    u = driver_lag(command, 1 / RATE_HZ, params.lag_rate_per_s)
    ref, z_ref, w_ref = SpencerDamper(params).simulate(x, v, u, 1 / RATE_HZ, z0=0.3, w0_mm=0.1,
                                                       include_preload=True)
    fast = simulate_record_force(params, t, x, v, u, z0=0.3, w0_mm=0.1, apply_lag=False)
    np.testing.assert_allclose(fast, ref, rtol=1e-10, atol=1e-8)
    assert np.ptp(ref) > 1000  # a real force history, not zeros
    assert np.max(np.abs(z_ref)) < 1.0 and np.ptp(w_ref) > 1.0


def test_lag_twins_agree_and_are_a_first_order_step_response() -> None:
    command = np.r_[np.zeros(10), np.full(600, 2.0)]
    dt, rate = 1 / RATE_HZ, 150.0
    lagged = driver_lag(command, dt, rate)
    np.testing.assert_allclose(lagged, driver_lag_reference(command, dt, rate), atol=1e-12)
    k = np.arange(1, 600)
    np.testing.assert_allclose(lagged[10 + k - 1], 2.0 * (1 - np.exp(-rate * dt * k)),
                               rtol=1e-12)
    np.testing.assert_array_equal(driver_lag(command, dt, 0.0), command)
    rows = np.stack([command, command[::-1]])
    np.testing.assert_allclose(driver_lag(rows, dt, rate), driver_lag_reference(rows, dt, rate),
                               atol=1e-12)


def test_spencer_rolls_off_at_low_velocity_and_matches_its_quasi_static_force() -> None:
    params = spencer_1997_params()
    rates = np.array([0.002, 0.01, 0.1, 0.3])
    # Steady constant-velocity run, long enough for z to saturate; the slow k0 spring's
    # share c1 k0 w / (c0 + c1), which the quasi-static force leaves out, is added back.
    c = SpencerDamper(params).coefficients(1.0)
    for rate in rates:
        n = 600
        t = np.arange(n) / RATE_HZ
        x = rate * t
        force, _, w = SpencerDamper(params).simulate(x, np.full(n, rate), np.full(n, 1.0),
                                                     1 / RATE_HZ)
        spring = c.c1_N_s_per_mm * c.k0_N_per_mm * w[-1] / (c.c0_N_s_per_mm + c.c1_N_s_per_mm)
        expected = quasi_static_force(params, rate, 1.0) + c.k1_N_per_mm * x[-1] * 1e3 + spring
        assert force[-1] == pytest.approx(float(expected), rel=0.01)
    low, high = quasi_static_band(params, rates)
    assert np.all(high > low) and np.all(low > 0)
    # Pre-yield: the force is c1 x' (the internal damper), far below alpha z_sat.
    assert quasi_static_force(params, 0.002, 1.0) == pytest.approx(
        np.polyval(params.c1_N_s_per_mm, 1.0) * 2.0, rel=1e-9)


def test_bouc_wen_quasi_static_force_is_c0_v_plus_saturated_hysteresis() -> None:
    params = load_damper()
    coeffs = BoucWenDamper(params).coefficients(0.5)
    got = quasi_static_force(params, np.array([-0.2, 0.2]), 0.5)
    want = coeffs.c0_N_s_per_m * 0.2 + coeffs.alpha_N * coeffs.z_saturation
    np.testing.assert_allclose(got, [-want, want], rtol=1e-12)


def test_yaml_round_trip_and_validation(tmp_path) -> None:
    params = spencer_1997_params()
    path = tmp_path / 'spencer.yaml'
    params.to_yaml(path, header='test')
    back = load_damper(path)
    assert back == params and back.model == 'spencer' and back.command == 'voltage_V'
    # The paper's YAML form is unchanged: no optional keys written for it.
    assert set(load_damper().to_mapping()) == {
        'c0_N_s_per_mm', 'A', 'alpha_N', 'beta', 'gamma', 'n', 'k0_N_per_mm', 'x0_mm',
        'current_max_A'}
    mapping = params.to_mapping()
    for key, value, message in (('model', 'spencr', 'model must be one of'),
                                ('command', 'volts', 'command must be one of'),
                                ('lag_rate_per_s', -1.0, 'lag_rate_per_s must be >= 0'),
                                ('c1_N_s_per_mm', [0.0], 'c1_N_s_per_mm must stay > 0')):
        with pytest.raises(ParameterError, match=message):
            DamperParams.from_mapping({**mapping, key: value}, 'x.yaml')


def test_dispatch_and_the_plant_takes_the_identified_lag() -> None:
    assert isinstance(damper_for(spencer_1997_params()), SpencerDamper)
    bw = paper_damper_in_volts(lag_rate_per_s=200.0)
    assert isinstance(damper_for(bw), BoucWenDamper)
    with pytest.raises(ValueError, match='bouc_wen parameter set'):
        BoucWenDamper(spencer_1997_params())
    car = QuarterCar(damper=BoucWenDamper(bw))
    assert car.params.coil_time_constant_s == pytest.approx(1 / 200.0)
    car.step(np.array([2.25]), np.zeros(1), np.zeros(1))
    # One 1 ms step of a 5 ms lag: 1 - exp(-0.2) of the command.
    assert car.current[0] == pytest.approx(2.25 * (1 - np.exp(-0.2)), rel=1e-9)
    assert QuarterCar().params.coil_time_constant_s == 0.0


def test_spencer_plant_force_is_the_bench_models_along_its_own_stroke() -> None:
    from mr_damper_plant.params import QuarterCarParams
    from mr_damper_plant.spencer_car import SpencerQuarterCar, quarter_car_for
    params = spencer_1997_params(lag_rate_per_s=100.0)
    car = quarter_car_for(QuarterCarParams(), params, batch=2, dt_s=1e-3)
    assert isinstance(car, SpencerQuarterCar)
    rng = np.random.default_rng(4)
    n = 1500
    road = np.cumsum(rng.normal(0, 4e-4, (n + 1, 2)), axis=0)
    commands = np.repeat(rng.uniform(0, 2.25, (n // 100, 2)), 100, axis=0)
    rows = []
    for k in range(n):
        car.step(commands[k], road[k], road[k + 1])
        m = car.measure()
        rows.append((m.stroke, m.stroke_rate, m.current, m.damper_force))
    stroke, rate, current, force = (np.array(col).T for col in zip(*rows))
    # The lag is the damper YAML's: the effective command follows the held one through it.
    np.testing.assert_allclose(current, driver_lag(np.r_[np.zeros((1, 2)), commands].T, 1e-3,
                                                   100.0)[:, 1:], atol=1e-12)
    # Along the plant's own stroke, from the plant's first state, the bench model agrees.
    # The plant starts at rest (z = w = 0); its first sample is after one step, so prepend it.
    ref, _, _ = SpencerDamper(params).simulate(np.c_[np.zeros(2), stroke],
                                               np.c_[np.zeros(2), rate],
                                               np.c_[current[:, :1], current], 1e-3)
    assert np.ptp(force) > 100 and np.ptp(stroke) > 1e-3
    np.testing.assert_allclose(force, ref[:, 1:], rtol=0, atol=1e-9 * np.ptp(force))


def test_condition_bench_and_record_bench_take_a_spencer_yaml(tmp_path) -> None:
    from mr_damper_plant.identification.bench import bench_conditions, read_bench_csv, write_bench
    from mr_damper_plant.identification.bench_records import main as records_main
    from mr_damper_plant.identification.records import read_record_csv
    params = spencer_1997_params()
    yaml_path = tmp_path / 'spencer.yaml'
    params.to_yaml(yaml_path)
    paths = write_bench(tmp_path / 'bench', load_damper(yaml_path), plot=False,
                        conditions=bench_conditions([0.0, 2.25], [5.0], [2.0]))
    low, high = (read_bench_csv(p) for p in paths)
    t = low.time_s
    want, _, _ = SpencerDamper(params).simulate(high.displacement_m, high.velocity_m_per_s,
                                                2.25, t[1] - t[0], include_preload=True)
    np.testing.assert_allclose(high.force_N, want, rtol=1e-6, atol=1e-3)  # CSV: 10 digits
    assert np.ptp(high.force_N) > 1.5 * np.ptp(low.force_N)  # the command does stiffen it
    assert records_main(['--out', str(tmp_path / 'rec'), '--damper', str(yaml_path),
                         '--duration-s', '2', '--rate-hz', '1000', '--seed', '3']) == 0
    record = read_record_csv(tmp_path / 'rec' / 'record.csv')
    assert record.command_kind == 'voltage_V' and record.clipped > 0
    assert record.time_s.size == 2001 and np.max(np.abs(record.velocity_m_per_s)) <= 1.0 + 1e-9
    assert records_main(['--out', str(tmp_path / 'bad'), '--duration-s', '-1']) == 2
    assert not (tmp_path / 'bad').exists()


@pytest.mark.parametrize('extras', [{}, {'lag_fall_rate_per_s': 30.0,
                                         'tanh_force_N': (200.0, 80.0),
                                         'tanh_velocity_m_per_s': 0.03}])
def test_compiled_spencer_car_equals_the_numpy_reference(extras) -> None:
    from dataclasses import replace
    from mr_damper_plant.params import QuarterCarParams
    from mr_damper_plant.spencer_car import SpencerQuarterCar
    params = replace(spencer_1997_params(lag_rate_per_s=150.0), **extras)
    cars = {b: SpencerQuarterCar(QuarterCarParams(), SpencerDamper(params), batch=3, dt_s=1e-3,
                                 backend=b) for b in ('numpy', 'numba')}
    rng = np.random.default_rng(8)
    n = 800
    road = np.cumsum(rng.normal(0, 5e-4, (n + 1, 3)), axis=0)
    commands = np.repeat(rng.uniform(-0.2, 2.5, (n // 40, 3)), 40, axis=0)
    commands[100, 1] = np.nan  # the fail-safe: 0
    out = {b: [] for b in cars}
    for k in range(n):
        for b, car in cars.items():
            car.step(commands[k], road[k], road[k + 1])
            m = car.measure()
            out[b].append(np.stack([m.stroke, m.stroke_rate, m.damper_force, m.current, m.z,
                                    m.body_acceleration, car.w]))
    ref, twin = (np.array(out[b]) for b in ('numpy', 'numba'))
    assert np.ptp(ref[:, 2]) > 500  # the force does move
    np.testing.assert_allclose(twin, ref, rtol=1e-9, atol=1e-9)


def _identified_like_params():
    """Spencer's damper with the identified record's extras: falling lag and tanh element."""
    from dataclasses import replace
    return replace(spencer_1997_params(lag_rate_per_s=250.0), lag_fall_rate_per_s=64.0,
                   tanh_force_N=(261.0, 74.0), tanh_velocity_m_per_s=0.0285)


def test_the_one_sample_path_of_the_plant_node_equals_the_numpy_reference() -> None:
    from mr_damper_plant.params import QuarterCarParams
    from mr_damper_plant.spencer_car import quarter_car_for
    params = _identified_like_params()
    cars = {b: quarter_car_for(QuarterCarParams(), params, batch=1, backend=b)
            for b in ('numpy', 'numba')}
    rng = np.random.default_rng(3)
    road = np.cumsum(rng.normal(0, 5e-4, 1201))
    for car in cars.values():
        car.reset(road[0])
    first = {b: car.measure_one() for b, car in cars.items()}
    np.testing.assert_allclose(first['numba'], first['numpy'], rtol=0, atol=1e-12)
    worst, forces, command = 0.0, [], 0.0
    for k in range(1200):
        command = float(rng.uniform(0.0, 2.5)) if k % 30 == 0 else command
        ref = cars['numpy'].step_measure_one(command, road[k], road[k + 1])
        twin = cars['numba'].step_measure_one(command, road[k], road[k + 1])
        worst = max(worst, max(abs(a - b) for a, b in zip(ref, twin)))
        forces.append(ref.damper_force)
    assert np.ptp(forces) > 300  # the force does move
    assert worst < 1e-8


def test_the_laws_band_and_the_command_inverse_of_a_spencer_damper() -> None:
    damper = SpencerDamper(_identified_like_params())
    band = damper.quasi_static_band()
    assert band.shape == (6,) and not band.flags.writeable
    assert band[3] > band[0] > 0 and band[5] > band[2] > 0  # more damping at the maximum
    rate = np.array([-0.3, -0.1, 0.05, 0.2])
    low = damper.quasi_static_force(False, 0.0, rate)
    high = damper.quasi_static_force(True, 0.0, rate)
    assert np.all(np.abs(high) > np.abs(low)) and np.all(np.sign(high) == np.sign(rate))
    # Well above the yield rate the band is the model's quasi-static force (tanh in).
    p = damper.params
    fast = np.array([-0.3, 0.3])
    model = quasi_static_force(p, fast, p.current_max_A) + np.polyval(
        p.tanh_force_N, p.current_max_A) * np.tanh(fast / p.tanh_velocity_m_per_s)
    np.testing.assert_allclose(damper.quasi_static_force(True, 0.0, fast), model, rtol=0.02)
    # invert: the command whose quasi-static force is the request, clamped to [0, max].
    commands = np.array([0.3, 1.0, 2.0, 2.2])
    stroke = np.array([0.002, -0.001, 0.0, 0.003])
    request = (quasi_static_force(p, rate, commands)
               + np.polyval(p.k1_N_per_mm, commands) * stroke * 1e3
               + np.polyval(p.tanh_force_N, commands) * np.tanh(rate / p.tanh_velocity_m_per_s))
    np.testing.assert_allclose(damper.invert(request, stroke, rate, 0.0, 1e-3), commands,
                               atol=0.02)
    assert np.all(damper.invert(10 * request, stroke, rate, 0.0, 1e-3) == p.current_max_A)
    assert np.all(damper.invert(0 * request, stroke, rate, 0.0, 1e-3) == 0.0)
