"""Bouc-Wen MR damper: dissipation, current law, z bounds, exact update, paper peaks, inverse."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mr_damper_plant.damper import M_PER_MM, BoucWenDamper, z_update
from mr_damper_plant.params import DamperParams, load_damper

DT = 1e-3
CURRENTS = np.linspace(0.0, 1.0, 5)


@pytest.fixture(scope='module')
def damper() -> BoucWenDamper:
    return BoucWenDamper()


def sine_bench(damper, amplitude_m, frequency_hz, currents, cycles=3, dt=DT,
               include_preload=False):
    """Drive the damper with x = X sin(2 pi f t) at each current (one row per current).

    Returns t, x, v, force, z with force and z of shape (len(currents), n_samples).
    """
    t = np.arange(0.0, cycles / frequency_hz + dt / 2, dt)
    w = 2 * np.pi * frequency_hz
    x = amplitude_m * np.sin(w * t)
    v = amplitude_m * w * np.cos(w * t)
    currents = np.asarray(currents, dtype=float)[:, None]
    shape = (currents.shape[0], t.size)
    force, z = damper.simulate(np.broadcast_to(x, shape), np.broadcast_to(v, shape),
                               np.broadcast_to(currents, shape), include_preload=include_preload)
    return t, x, v, force, z


def last_cycle(t, frequency_hz, cycles):
    """Mask of the samples of the last full cycle (closed: first and last sample coincide)."""
    start = (cycles - 1) / frequency_hz
    return t >= start - 1e-12


def loop_work(force, x):
    """Closed-loop integral of F dx by the trapezoid rule along the sampled path (J)."""
    return np.sum(0.5 * (force[..., 1:] + force[..., :-1]) * np.diff(x), axis=-1)


# -- dissipation ------------------------------------------------------------------------------
@pytest.mark.parametrize('amplitude_mm, frequency_hz', [(1.0, 0.5), (5.0, 1.0), (20.0, 2.0),
                                                         (2.0, 8.0)])
def test_every_closed_cycle_dissipates_at_every_current(damper, amplitude_mm, frequency_hz):
    cycles = 3
    t, x, v, force, z = sine_bench(damper, amplitude_mm * M_PER_MM, frequency_hz,
                                   np.linspace(0, 1, 11), cycles)
    m = last_cycle(t, frequency_hz, cycles)
    assert abs(x[m][0] - x[m][-1]) < 1e-12  # the cycle is closed
    work = loop_work(force[:, m], x[m])
    assert np.all(work > 0), work
    # The hysteretic part alone must dissipate too (gamma >= |beta|), not only the viscous one.
    alpha = damper.coefficients(np.linspace(0, 1, 11)).alpha_N[:, None]
    hysteretic = loop_work(alpha * z[:, m], x[m])
    assert np.all(hysteretic > 0), hysteretic
    # And the work grows with current (more damping at more current).
    assert np.all(np.diff(work) > 0)


# -- current law ------------------------------------------------------------------------------
@pytest.mark.parametrize('rate_m_per_s', [-1.0, -0.1, -0.001, 0.001, 0.05, 1.0])
def test_force_rises_with_current_at_constant_velocity(damper, rate_m_per_s):
    """At any nonzero constant rate, once z has settled, |F| grows strictly with I."""
    currents = np.linspace(0.0, 1.0, 21)
    n = 400
    dt = 2e-3 / abs(rate_m_per_s) * 1e-3 * 10  # 10 um steps, so 4 mm of travel in all
    t = np.arange(n) * dt
    stroke = rate_m_per_s * t
    shape = (currents.size, n)
    force, _ = damper.simulate(np.broadcast_to(stroke, shape),
                               np.full(shape, rate_m_per_s),
                               np.broadcast_to(currents[:, None], shape))
    resisting = np.sign(rate_m_per_s) * force[:, -1]
    assert np.all(resisting > 0)
    assert np.all(np.diff(resisting) > 0), resisting


@pytest.mark.parametrize('amplitude_mm, frequency_hz', [(5.0, 1.0), (10.0, 0.5), (3.0, 5.0)])
def test_force_rises_with_current_at_same_phase_of_settled_cycle(damper, amplitude_mm,
                                                                 frequency_hz):
    """Compare currents sample by sample on the last cycle, wherever z has yielded.

    Right after a reversal (pre-yield, |x'| of a few mm/s) the hysteresis still
    pushes the old way, harder at more current; that is the physics, so only
    post-yield samples (z has the sign of x' and is within 10 % of saturation at
    every current) are compared.
    """
    cycles = 3
    currents = np.linspace(0.0, 1.0, 11)
    t, x, v, force, z = sine_bench(damper, amplitude_mm * M_PER_MM, frequency_hz, currents,
                                   cycles)
    m = last_cycle(t, frequency_hz, cycles)
    zsat = damper.coefficients(currents).z_saturation[:, None]
    yielded = np.all((np.sign(z) == np.sign(v)) & (np.abs(z) >= 0.9 * zsat), axis=0)
    sel = m & yielded & (v != 0)
    assert sel.sum() > 0.8 * m.sum()  # nearly the whole cycle is compared
    resisting = np.sign(v[sel]) * force[:, sel]
    assert np.all(np.diff(resisting, axis=0) > 0)


# -- z bounded --------------------------------------------------------------------------------
def random_stroke(rng, n, dt, max_rate):
    """Stroke with random rates up to +-max_rate held for 1..40 samples (many reversals).

    A quarter of the spans run at the full rate, so 1 m/s reversals do occur.
    """
    rate = np.empty(n)
    k = 0
    while k < n:
        span = int(rng.integers(1, 40))
        magnitude = max_rate if rng.random() < 0.25 else max_rate * rng.random()
        rate[k:k + span] = rng.choice([-1.0, 1.0]) * magnitude
        k += span
    stroke = np.concatenate([[0.0], np.cumsum(rate[:-1] * dt)])
    return stroke, rate


@pytest.mark.parametrize('dt', [1e-3, 1e-2])
def test_z_stays_within_saturation_under_hard_random_strokes(damper, dt):
    rng = np.random.default_rng(7)
    n = 3000
    stroke, rate = random_stroke(rng, n, dt, max_rate=1.0)
    assert np.sum(np.diff(np.sign(rate)) != 0) > 50  # plenty of reversals
    currents = np.array([0.0, 0.5, 1.0])
    shape = (currents.size, n)
    _, z = damper.simulate(np.broadcast_to(stroke, shape), np.broadcast_to(rate, shape),
                           np.broadcast_to(currents[:, None], shape))
    zsat = damper.coefficients(currents).z_saturation
    assert np.all(np.isfinite(z))
    assert np.all(np.abs(z).max(axis=1) <= zsat * (1 + 1e-6))
    # and it does reach saturation (the bound is not met by a z stuck at 0)
    assert np.all(np.abs(z).max(axis=1) >= zsat * (1 - 1e-3))
    # random current every sample: bounded by the largest saturation, z_sat(I_max)
    random_current = rng.uniform(-0.5, 1.5, n)
    _, z_rand = damper.simulate(stroke, rate, random_current)
    assert np.all(np.abs(z_rand) <= damper.coefficients(1.0).z_saturation * (1 + 1e-6))


def test_z_update_from_outside_saturation_relaxes_towards_it(damper):
    c = damper.coefficients(0.0)
    zsat = float(c.z_saturation)
    z = z_update(np.array([5.0, -5.0]), np.array([1e-3, -1e-3]), c)  # 1 mm, same sign as z
    assert np.allclose(z, [zsat, -zsat], rtol=1e-6)


# -- exact update against a fine ODE solve ---------------------------------------------------
def dz_dx(z, direction, c):
    """Paper's z equation divided by x' (x in mm): rate independent, depends on sign(x')."""
    n = float(c.n)
    a = abs(z)
    return (float(c.A_per_mm) - float(c.beta_per_mm) * a ** n
            - float(c.gamma_per_mm) * direction * z * a ** (n - 1))


def ode_z_along_sine(c, amplitude_mm, frequency_hz, t_eval):
    """Solve z' = x' dz/dx(z) in time with tight tolerances, split at the velocity reversals."""
    w = 2 * np.pi * frequency_hz

    def rhs(t, y):
        v = amplitude_mm * w * math.cos(w * t)
        return [v * dz_dx(y[0], 1.0 if v >= 0 else -1.0, c)]

    quarter = 0.25 / frequency_hz
    breaks = np.concatenate([[0.0], np.arange(quarter, t_eval[-1], 2 * quarter), [t_eval[-1]]])
    out = np.empty_like(t_eval)
    z0 = 0.0
    for a, b in zip(breaks[:-1], breaks[1:]):
        sel = (t_eval >= a - 1e-12) & (t_eval <= b + 1e-12)
        sol = solve_ivp(rhs, (a, b), [z0], method='Radau', t_eval=t_eval[sel],
                        rtol=1e-10, atol=1e-12)
        assert sol.success
        out[sel] = sol.y[0]
        z0 = sol.y[0, -1]
    return out


@pytest.mark.parametrize('current', [0.0, 0.6, 1.0])
@pytest.mark.parametrize('amplitude_mm, frequency_hz', [(5.0, 1.0), (20.0, 2.0)])
def test_exact_z_update_matches_fine_ode_solve_on_sine(damper, current, amplitude_mm,
                                                       frequency_hz):
    t, x, v, _, z = sine_bench(damper, amplitude_mm * M_PER_MM, frequency_hz, [current], 2)
    z_ref = ode_z_along_sine(damper.coefficients(current), amplitude_mm, frequency_hz, t)
    assert np.max(np.abs(z[0] - z_ref)) < 1e-3


def ode_z_along_segments(c, increments_mm, z0=0.0):
    """z after each monotone stroke increment, integrated in x with tight tolerances."""
    z = z0
    out = []
    for du in increments_mm:
        direction = 1.0 if du >= 0 else -1.0
        sol = solve_ivp(lambda u, y: [direction * dz_dx(y[0], direction, c)], (0.0, abs(du)),
                        [z], method='Radau', rtol=1e-11, atol=1e-13)
        z = sol.y[0, -1]
        out.append(z)
    return np.array(out)


def paper_with(**changes):
    data = load_damper().to_mapping()
    data.update(changes)
    return DamperParams.from_mapping(data)


@pytest.mark.parametrize('params', [None, paper_with(n=[1.0]), paper_with(n=[1.2])],
                         ids=['paper_n1.0013', 'n1', 'n1.2'])
def test_z_update_matches_ode_over_large_random_increments_with_reversals(params):
    """Single increments from 1 um to 3 mm, starting anywhere: the zero-crossing logic."""
    damper = BoucWenDamper(params)
    rng = np.random.default_rng(3)
    increments = rng.choice([-1, 1], 40) * 10 ** rng.uniform(-3, 0.5, 40)  # mm
    for current in (0.0, 1.0):
        c = damper.coefficients(current)
        z = [0.3]
        for du in increments:
            z.append(float(z_update(z[-1], du * M_PER_MM, c)))
        z_ref = ode_z_along_segments(c, increments, 0.3)
        tol = 1e-8 if float(c.n) == 1.0 else 1e-3
        assert np.max(np.abs(np.array(z[1:]) - z_ref)) < tol


# -- paper figures ----------------------------------------------------------------------------
@pytest.mark.parametrize('current, expected_N', [(0.0, 163.0), (1.0, 318.0)])
def test_peak_force_at_5mm_1hz_matches_design_notes(damper, current, expected_N):
    cycles = 3
    t, x, v, force, _ = sine_bench(damper, 5e-3, 1.0, [current], cycles)
    m = last_cycle(t, 1.0, cycles)
    assert force[0, m].max() == pytest.approx(expected_N, rel=0.02)
    assert -force[0, m].min() == pytest.approx(expected_N, rel=0.02)


def test_preload_appears_only_with_include_preload(damper):
    cycles = 2
    _, _, _, f_dyn, _ = sine_bench(damper, 5e-3, 1.0, CURRENTS, cycles)
    _, _, _, f_pre, _ = sine_bench(damper, 5e-3, 1.0, CURRENTS, cycles, include_preload=True)
    expected_preload = -2.991 * 58.362  # -k0 x0 of the paper's Table 2, N
    assert np.allclose(f_pre - f_dyn, expected_preload, rtol=1e-12, atol=1e-9)
    # without the preload the settled cycle is centred on zero force
    assert abs(f_dyn[:, 1000:].max(1) + f_dyn[:, 1000:].min(1)).max() < 1.0


# -- current handling -------------------------------------------------------------------------
def test_current_is_clamped_and_nan_is_zero_amps(damper):
    assert np.array_equal(damper.clamp_current([-2.0, np.nan, 0.3, 1.0, 7.0]),
                          [0.0, 0.0, 0.3, 1.0, 1.0])
    low = damper.coefficients(0.0)
    high = damper.coefficients(1.0)
    for value, ref in ((-3.0, low), (np.nan, low), (2.5, high), (np.inf, high)):
        c = damper.coefficients(value)
        assert float(c.c0_N_s_per_m) == float(ref.c0_N_s_per_m)
        assert float(c.alpha_N) == float(ref.alpha_N)
        assert float(c.A_per_mm) == float(ref.A_per_mm)
    # the 0 A and 1 A values are the paper's Table 2
    assert float(low.c0_N_s_per_m) == pytest.approx(3.62e3)
    assert float(high.c0_N_s_per_m) == pytest.approx((1.87 + 3.62) * 1e3)
    assert float(high.alpha_N) == pytest.approx(-15.35 + 46.26 + 42.56)
    # simulate uses the clamped current too
    stroke = np.linspace(0, 5e-3, 50)
    f_nan, _ = damper.simulate(stroke, 0.1, np.nan)
    f_zero, _ = damper.simulate(stroke, 0.1, 0.0)
    f_big, _ = damper.simulate(stroke, 0.1, 9.0)
    f_one, _ = damper.simulate(stroke, 0.1, 1.0)
    assert np.array_equal(f_nan, f_zero) and np.array_equal(f_big, f_one)


# -- inverse ----------------------------------------------------------------------------------
def random_states(rng, n):
    stroke = rng.uniform(-0.03, 0.03, n)
    rate = rng.choice([-1, 1], n) * 10 ** rng.uniform(-2.3, 0, n)  # 5 mm/s .. 1 m/s
    z = rng.uniform(-1.2, 1.2, n)
    return stroke, rate, z


def test_invert_round_trips_requests_inside_the_band(damper):
    rng = np.random.default_rng(11)
    stroke, rate, z = random_states(rng, 500)
    target_current = rng.uniform(0.0, 1.0, 500)
    request = damper.force_after_step(stroke, rate, z, target_current, DT)
    current = damper.invert(request, stroke, rate, z, DT)
    assert np.all((current >= 0) & (current <= 1))
    got = damper.force_after_step(stroke, rate, z, current, DT)
    low, high = damper.force_bounds(stroke, rate, z, DT)
    width = np.abs(high - low)
    assert np.all(np.abs(got - request) <= 1e-3 * width + 1e-6)
    # where the band is wide the current itself comes back
    wide = width > 20.0
    assert wide.sum() > 300
    assert np.max(np.abs(current[wide] - target_current[wide])) < 0.01


def test_invert_clamps_requests_outside_the_band(damper):
    rng = np.random.default_rng(12)
    stroke, rate, z = random_states(rng, 300)
    low, high = damper.force_bounds(stroke, rate, z, DT)
    direction = np.sign(high - low)
    beyond_high = high + direction * rng.uniform(1.0, 500.0, 300)
    below_low = low - direction * rng.uniform(1.0, 500.0, 300)
    assert np.all(damper.invert(beyond_high, stroke, rate, z, DT) == damper.current_max_A)
    assert np.all(damper.invert(below_low, stroke, rate, z, DT) == 0.0)
    # exactly at the ends of the band
    assert np.allclose(damper.invert(high, stroke, rate, z, DT), 1.0, atol=1e-9)
    assert np.allclose(damper.invert(low, stroke, rate, z, DT), 0.0, atol=1e-9)
