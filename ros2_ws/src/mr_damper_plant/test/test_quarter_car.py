# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Quarter car: convergence in dt, linear frequency response, backends, coil lag, ratio, energy."""
from __future__ import annotations

from mr_damper_plant import BoucWenDamper, DamperParams, QuarterCar, QuarterCarParams
from mr_damper_plant.damper import M_PER_MM
from mr_damper_plant.quarter_car import Measurement
from mr_damper_plant.roads import iso8608_road
import numpy as np
import pytest

FIELDS = tuple(Measurement.__dataclass_fields__)


def run(car: QuarterCar, road, command):
    """
    Step ``car`` along ``road`` (n + 1,) or (batch, n + 1), command(k) -> current (A).

    Returns a dict of measurement histories, each (n, batch), sampled after every step,
    and the state after every step, (n, 6, batch).
    """
    road = np.atleast_2d(road)
    n = road.shape[-1] - 1
    out = {name: np.empty((n, car.batch)) for name in FIELDS}
    states = np.empty((n, 6, car.batch))
    for k in range(n):
        car.step(command(k), road[:, k], road[:, k + 1])
        m = car.measure()
        for name in FIELDS:
            out[name][k] = getattr(m, name)
        states[k] = car.state_vector()
    return out, states


def rms(x, start):
    return np.sqrt(np.mean(x[start:] ** 2, axis=0))


def linear_damper(c_N_s_per_mm: float) -> DamperParams:
    """Return a plain viscous damper as a Bouc-Wen one: c0 constant, A = alpha = k0 = 0."""
    return DamperParams(c0_N_s_per_mm=(c_N_s_per_mm,), A=(0.0,), alpha_N=(0.0,),
                        beta=(0.0071,), gamma=(35.941,), n=(1.0,), k0_N_per_mm=(0.0,),
                        x0_mm=(0.0,), current_max_A=1.0)


def transmissibility(freq_hz, c_N_s_per_m, p: QuarterCarParams):
    """|X_b / X_r| of the linear 2-DOF quarter car (damper c between body and wheel)."""
    s = 2j * np.pi * np.asarray(freq_hz)
    mb, mw, ks, kt = (p.sprung_mass_kg, p.unsprung_mass_kg, p.spring_stiffness_N_per_m,
                      p.tire_stiffness_N_per_m)
    body = mb * s ** 2 + c_N_s_per_m * s + ks
    wheel = mw * s ** 2 + c_N_s_per_m * s + ks + kt
    return np.abs(kt * (c_N_s_per_m * s + ks) / (body * wheel - (c_N_s_per_m * s + ks) ** 2))


def sine_amplitude(t, x, freq_hz):
    """Amplitude of the freq_hz component of x(t) by least squares (sin, cos, offset)."""
    basis = np.column_stack([np.sin(2 * np.pi * freq_hz * t), np.cos(2 * np.pi * freq_hz * t),
                             np.ones_like(t)])
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    return float(np.hypot(coef[0], coef[1]))


# -- convergence in the step ------------------------------------------------------------------
def test_halving_the_step_changes_rms_figures_by_under_1_percent_on_class_c():
    duration, fine_dt = 4.0, 5e-4
    road_fine = iso8608_road('C', 20.0, duration, fine_dt, seed=1)
    road_coarse = road_fine[::2]  # the same road, sampled at 1 ms

    def switching(dt):  # passive plant and a 5 Hz on/off current, side by side
        return lambda k: np.array([0.0, 1.0 if (k * dt) % 0.2 < 0.1 else 0.0])

    coarse, _ = run(QuarterCar(batch=2, dt_s=1e-3), road_coarse, switching(1e-3))
    fine, _ = run(QuarterCar(batch=2, dt_s=fine_dt), road_fine, switching(fine_dt))
    for name in ('body_acceleration', 'deflection', 'tire_load'):
        r_coarse = rms(coarse[name], 1000)
        r_fine = rms(fine[name], 2000)
        assert np.all(np.abs(r_coarse / r_fine - 1) < 0.01), (name, r_coarse, r_fine)
    # the switching really switched the damper: the runs differ
    assert abs(rms(coarse['deflection'], 1000)[1] / rms(coarse['deflection'], 1000)[0] - 1) > 0.02


# -- linear frequency response ----------------------------------------------------------------
@pytest.mark.parametrize('ratio', [1.0, 0.63])
def test_linear_damper_quarter_car_matches_analytic_transmissibility(ratio):
    """With ratio r the wheel sees a damper of c r^2 (stroke r x, force r F)."""
    c_N_s_per_mm = 1.5
    p = QuarterCarParams(installation_ratio=ratio)
    freqs = np.array([0.5, 1.5, 4.0, 10.0, 15.0])  # below, at body and at wheel resonance
    dt, duration, amplitude = 1e-3, 14.0, 0.01  # body mode at r = 0.63 decays at ~0.7 1/s
    car = QuarterCar(p, BoucWenDamper(linear_damper(c_N_s_per_mm)), batch=freqs.size, dt_s=dt)
    t = np.arange(int(round(duration / dt)) + 1) * dt
    road = amplitude * np.sin(2 * np.pi * freqs[:, None] * t[None, :])
    _, states = run(car, road, lambda k: 0.0)
    x_b = states[:, 0, :]
    settled = t[1:] >= duration - 2.0
    measured = np.array([sine_amplitude(t[1:][settled], x_b[settled, i], f) / amplitude
                         for i, f in enumerate(freqs)])
    expected = transmissibility(freqs, c_N_s_per_mm / M_PER_MM * ratio ** 2, p)
    np.testing.assert_allclose(measured, expected, rtol=0.01)
    # not trivially close: the response varies by a factor ~100 over these frequencies
    assert measured.max() / measured.min() > 50


def test_linear_damper_parameters_pass_the_validator():
    params = linear_damper(1.5)
    coeffs = BoucWenDamper(params).coefficients([0.0, 0.5, 1.0])
    assert np.all(coeffs.alpha_N == 0) and np.all(coeffs.k0_N_per_m == 0)
    assert np.all(coeffs.z_saturation == 0)


# -- backends ---------------------------------------------------------------------------------
def random_current_command(seed, batch):
    """Random currents, some outside [0, 1] and some NaN, changing every 7 ms."""
    rng = np.random.default_rng(seed)
    table = rng.uniform(-0.3, 1.3, (400, batch))
    table[rng.random(table.shape) < 0.03] = np.nan
    return lambda k: table[(k // 7) % table.shape[0]]


def test_numba_and_numpy_backends_agree_with_lag_and_ratio():
    p = QuarterCarParams(installation_ratio=0.63, coil_time_constant_s=0.012)
    batch, duration = 3, 1.2
    road = iso8608_road('D', 16.0, duration, 1e-3, seed=[2, 3, 4])
    results = {}
    for backend in ('numba', 'numpy'):
        car = QuarterCar(p, batch=batch, backend=backend)
        results[backend] = run(car, road, random_current_command(9, batch))
    (fast, fast_states), (ref, ref_states) = results['numba'], results['numpy']
    for name in FIELDS:
        scale = np.max(np.abs(ref[name]))
        assert scale > 0 or name == 'current'
        assert np.max(np.abs(fast[name] - ref[name])) <= 1e-9 * scale, name
    scale = np.max(np.abs(ref_states), axis=(0, 2), keepdims=True)
    assert np.all(np.abs(fast_states - ref_states) <= 1e-9 * scale)
    # the run exercised the damper: z saturated both ways, currents spanned the range
    assert ref['z'].max() > 1.0 and ref['z'].min() < -1.0
    assert ref['current'].min() < 0.1 and ref['current'].max() > 0.9


def test_cubic_current_law_runs_identically_in_both_backends():
    """Laws of mixed degree (cubic A, linear c0, constants) pack into the numba table right."""
    data = BoucWenDamper().params.to_mapping()
    data['A'] = [12.0, -30.0, 47.3, 41.96]   # positive on [0, 1]
    damper = BoucWenDamper(DamperParams.from_mapping(data))
    road = iso8608_road('C', 20.0, 0.5, 1e-3, seed=5)
    hist = {b: run(QuarterCar(damper=damper, backend=b), road, lambda k: (k % 50) / 49)[0]
            for b in ('numba', 'numpy')}
    for name in FIELDS:
        scale = max(np.max(np.abs(hist['numpy'][name])), 1e-300)
        assert np.max(np.abs(hist['numba'][name] - hist['numpy'][name])) <= 1e-9 * scale


def test_nan_and_out_of_range_commands_are_clamped_in_both_backends():
    for backend in ('numba', 'numpy'):
        car = QuarterCar(batch=4, backend=backend)
        car.step(np.array([np.nan, -1.0, 0.4, 3.0]), 0.0, 0.0)
        np.testing.assert_array_equal(car.measure().current, [0.0, 0.0, 0.4, 1.0])


# -- coil lag ---------------------------------------------------------------------------------
@pytest.mark.parametrize('backend', ['numba', 'numpy'])
def test_coil_lag_is_first_order_and_reaches_63_percent_at_tau(backend):
    tau, dt = 0.02, 1e-3
    car = QuarterCar(QuarterCarParams(coil_time_constant_s=tau), backend=backend, dt_s=dt)
    up, _ = run(car, np.zeros(201), lambda k: 1.0)
    t = (np.arange(200) + 1) * dt
    np.testing.assert_allclose(up['current'][:, 0], 1.0 - np.exp(-t / tau), atol=1e-12)
    k63 = int(np.argmax(up['current'][:, 0] >= 1.0 - np.exp(-1.0) - 1e-12))
    assert t[k63] == pytest.approx(tau, abs=dt / 2)
    # and back down from 1 A: the same exponential
    down, _ = run(car, np.zeros(101), lambda k: 0.0)
    start = up['current'][-1, 0]
    np.testing.assert_allclose(down['current'][:, 0], start * np.exp(-t[:100] / tau),
                               atol=1e-12)


def test_no_coil_lag_applies_the_command_at_once():
    car = QuarterCar()
    car.step(0.7, 0.0, 0.0)
    assert car.measure().current[0] == 0.7


# -- installation ratio -----------------------------------------------------------------------
@pytest.mark.parametrize('backend', ['numba', 'numpy'])
def test_installation_ratio_scales_stroke_and_wheel_force_as_documented(backend):
    """
    Check that stroke = r (x_b - x_w) and that the body feels -k_s d - r F.

    F is the bench damper's force along that stroke history.
    """
    r = 0.63
    p = QuarterCarParams(installation_ratio=r)
    car = QuarterCar(p, backend=backend)
    road = iso8608_road('C', 20.0, 0.6, 1e-3, seed=8)
    hist, states = run(car, road, random_current_command(4, 1))
    d = states[:, 0, 0] - states[:, 2, 0]
    np.testing.assert_allclose(hist['deflection'][:, 0], d, rtol=0, atol=1e-15)
    np.testing.assert_allclose(hist['stroke'][:, 0], r * d, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(hist['stroke_rate'][:, 0],
                               r * (states[:, 1, 0] - states[:, 3, 0]), rtol=1e-12, atol=1e-15)
    accel = (-p.spring_stiffness_N_per_m * d - r * hist['damper_force'][:, 0]) / p.sprung_mass_kg
    np.testing.assert_allclose(hist['body_acceleration'][:, 0], accel, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(hist['tire_load'][:, 0],
                               p.tire_stiffness_N_per_m * (states[:, 2, 0] - road[1:]),
                               rtol=1e-12, atol=1e-9)
    # the same stroke and current on the bench give the same force
    stroke = np.concatenate([[0.0], hist['stroke'][:, 0]])
    rate = np.concatenate([[0.0], hist['stroke_rate'][:, 0]])
    current = np.concatenate([[0.0], hist['current'][:, 0]])
    bench, _ = BoucWenDamper().simulate(stroke, rate, current)
    np.testing.assert_allclose(hist['damper_force'][:, 0], bench[1:], rtol=1e-9, atol=1e-9)


# -- rest and energy --------------------------------------------------------------------------
@pytest.mark.parametrize('backend', ['numba', 'numpy'])
@pytest.mark.parametrize('current', [0.0, 1.0])
def test_static_equilibrium_stays_at_rest_on_a_flat_road(backend, current):
    car = QuarterCar(QuarterCarParams(coil_time_constant_s=0.01), batch=2, backend=backend)
    height = np.array([0.0, 0.07])
    car.reset(height)
    for _ in range(400):
        car.step(current, height, height)
    state = car.state_vector()
    np.testing.assert_allclose(state[0], height, atol=1e-12)
    np.testing.assert_allclose(state[2], height, atol=1e-12)
    assert np.all(np.abs(state[[1, 3, 4]]) < 1e-12)
    m = car.measure()
    assert np.all(np.abs(m.body_acceleration) < 1e-9) and np.all(np.abs(m.tire_load) < 1e-9)


@pytest.mark.parametrize('ratio', [1.0, 0.63])
def test_mechanical_energy_of_a_free_oscillation_at_0A_never_increases(ratio):
    """
    E = kinetic + springs + damper k0 spring + Bouc-Wen storage alpha z^2 / (2 A).

    With gamma >= |beta| the storage alpha z^2 / (2 A) makes the hysteretic element
    passive, so E may only fall; sampled every step of a 3 s release from 5 cm.
    """
    p = QuarterCarParams(installation_ratio=ratio)
    car = QuarterCar(p)
    car.set_state_vector([0.05, 0.0, 0.0, 0.0, 0.0, 0.0])
    c = car.damper.coefficients(0.0)
    k0, alpha, amp = float(c.k0_N_per_m), float(c.alpha_N), float(c.A_per_mm)

    def energy(s):
        x_b, v_b, x_w, v_w, z = s[:5, 0]
        d = x_b - x_w
        return (0.5 * p.sprung_mass_kg * v_b ** 2 + 0.5 * p.unsprung_mass_kg * v_w ** 2
                + 0.5 * p.spring_stiffness_N_per_m * d ** 2
                + 0.5 * p.tire_stiffness_N_per_m * x_w ** 2
                + 0.5 * k0 * (ratio * d) ** 2 + 0.5 * alpha * z ** 2 / amp * M_PER_MM)

    energies = [energy(car.state_vector())]
    for _ in range(3000):
        car.step(0.0, 0.0, 0.0)
        energies.append(energy(car.state_vector()))
    energies = np.array(energies)
    assert np.all(np.diff(energies) <= 1e-9 * energies[0])
    assert energies[-1] < 1e-3 * energies[0]  # and it did dissipate


def test_bad_construction_arguments_raise():
    with pytest.raises(ValueError, match='backend'):
        QuarterCar(backend='fortran')
    with pytest.raises(ValueError, match='batch'):
        QuarterCar(batch=0)
    with pytest.raises(ValueError, match='dt_s'):
        QuarterCar(dt_s=0.0)


def test_one_sample_path_equals_the_batch_step():
    """QuarterCar.step_one / measure_one (what the plant node calls) against step / measure."""
    from mr_damper_plant.quarter_car import Sample
    from mr_damper_plant.roads import make_road
    road = make_road('iso8608_C', 20.0, 0.5, 1e-3, 3)
    one = QuarterCar(batch=1)
    ref = QuarterCar(batch=1)
    one.reset(road[0])
    ref.reset(road[0])
    rng = np.random.default_rng(2)
    for k in range(road.size - 1):
        m, s = ref.measure(), one.measure_one()
        assert isinstance(s, Sample)
        for field in Sample._fields:
            assert getattr(s, field) == float(getattr(m, field)[0]), (k, field)
        current = float(rng.uniform(0.0, 1.0))
        ref.step(current, road[k], road[k + 1])
        one.step_one(current, road[k], road[k + 1])
    np.testing.assert_array_equal(one.state, ref.state)


def test_the_fused_step_and_sample_equals_step_then_measure():
    """QuarterCar.step_measure_one (one compiled call) against step_one then measure_one."""
    from mr_damper_plant.roads import make_road
    road = make_road('iso8608_C', 20.0, 0.5, 1e-3, 4)
    fused, ref = QuarterCar(batch=1), QuarterCar(batch=1)
    fused.reset(road[0])
    ref.reset(road[0])
    rng = np.random.default_rng(3)
    for k in range(road.size - 1):
        current = float(rng.uniform(-0.2, 1.2))  # out of range too: both clip alike
        ref.step_one(current, road[k], road[k + 1])
        assert tuple(fused.step_measure_one(current, road[k], road[k + 1])) == tuple(
            ref.measure_one()), k
    np.testing.assert_array_equal(fused.state, ref.state)
    python = QuarterCar(batch=1, backend='numpy')
    python.reset(road[0])
    sample = python.step_measure_one(0.5, road[0], road[1])
    assert sample == python.measure_one()
