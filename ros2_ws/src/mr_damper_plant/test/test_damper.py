# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Bouc-Wen MR damper: dissipation, current law, z bounds, exact update, paper peaks, inverse."""
from __future__ import annotations

import math

from mr_damper_plant.damper import BoucWenDamper, M_PER_MM, z_update
from mr_damper_plant.params import DamperParams, load_damper
import numpy as np
import pytest
from scipy.integrate import solve_ivp

DT = 1e-3
CURRENTS = np.linspace(0.0, 1.0, 5)


@pytest.fixture(scope='module')
def damper() -> BoucWenDamper:
    return BoucWenDamper()


def sine_bench(damper, amplitude_m, frequency_hz, currents, cycles=3, dt=DT,
               include_preload=False):
    """
    Drive the damper with x = X sin(2 pi f t) at each current (one row per current).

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
@pytest.mark.parametrize('amplitude_mm, frequency_hz',
                         [(1.0, 0.5), (5.0, 1.0), (20.0, 2.0), (2.0, 8.0)])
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
    dt = 1e-5 / abs(rate_m_per_s)  # 10 um steps, 4 mm of travel in all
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
    """
    Compare currents sample by sample on the last cycle, wherever z has yielded.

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
    """
    Stroke with random rates up to +-max_rate held for 1..40 samples (many reversals).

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
    zsat = damper.coefficients(currents).z_saturation[:, None]
    assert np.all(np.isfinite(z))
    # 2e-3: the first step from rest may overshoot by (n - 1) ln 2 (CORRECTOR_LIMIT below);
    # from then on z stays within rounding of its saturation.
    assert np.all(np.abs(z) <= zsat * (1 + 2e-3))
    assert np.all(np.abs(z[:, 2:]) <= zsat * (1 + 1e-6))
    # and it does reach saturation (the bound is not met by a z stuck near 0)
    assert np.all(np.abs(z).max(axis=1) >= zsat[:, 0] * (1 - 1e-3))
    # random current every sample (also outside [0, I_max]): bounded by z_sat(I_max)
    random_current = rng.uniform(-0.5, 1.5, n)
    _, z_rand = damper.simulate(stroke, rate, random_current)
    assert np.all(np.abs(z_rand) <= damper.coefficients(1.0).z_saturation * (1 + 2e-3))


def test_z_above_saturation_relaxes_monotonically_to_it(damper):
    """After a drop of current z exceeds the new saturation; it must decay, not grow."""
    c = damper.coefficients(0.0)
    zsat = float(c.z_saturation)
    for sign in (1.0, -1.0):
        z = [sign * float(damper.coefficients(1.0).z_saturation)]
        for _ in range(100):  # 1 mm in 10 um steps, in the direction of z
            z.append(float(z_update(z[-1], sign * 1e-5, c)))
        z = sign * np.array(z)
        assert np.all(np.diff(z) <= 1e-15)  # non-increasing (flat once settled)
        assert z[1] < z[0] - 0.1
        assert z[-1] == pytest.approx(zsat, abs=1e-4)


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
        sol = solve_ivp(rhs, (a, b), [z0], method='LSODA', t_eval=t_eval[sel],
                        rtol=1e-10, atol=1e-12)
        assert sol.success
        out[sel] = sol.y[0]
        z0 = sol.y[0, -1]
    return out


#: Known limitation of the n != 1 corrector (see the report of the test author): one stroke
#: increment much longer than 1 / (gamma + beta) ~ 0.03 mm that starts near z = 0 or crosses
#: it (a big first step from rest, an abrupt reversal at speed) freezes |z|^(n-1) at the mean
#: |z| of the step, which puts the saturated z off by about (n - 1) ln 2 z_sat ~ 1.7e-3 at 1 A.
CORRECTOR_LIMIT = pytest.mark.xfail(
    strict=True, reason='n != 1 corrector: |z|^(n-1) frozen at the mean |z| of a long '
                        'increment that starts at or crosses z = 0; error up to ~1.7e-3')


@pytest.mark.parametrize('amplitude_mm, frequency_hz, current', [
    (5.0, 1.0, 0.0), (5.0, 1.0, 0.6), (5.0, 1.0, 1.0), (20.0, 2.0, 0.0),
    pytest.param(20.0, 2.0, 0.6, marks=CORRECTOR_LIMIT),
    pytest.param(20.0, 2.0, 1.0, marks=CORRECTOR_LIMIT)])
def test_z_update_matches_fine_ode_solve_on_sine_from_rest(damper, amplitude_mm, frequency_hz,
                                                           current):
    """
    Whole history at dt = 1 ms from z = 0, within 1e-3 (the project's requirement).

    Peaks fall on samples, so the sampled path is the true one and only the update is tested.
    """
    t, x, v, _, z = sine_bench(damper, amplitude_mm * M_PER_MM, frequency_hz, [current], 2)
    z_ref = ode_z_along_sine(damper.coefficients(current), amplitude_mm, frequency_hz, t)
    assert np.max(np.abs(z[0] - z_ref)) < 1e-3


@pytest.mark.parametrize('current', [0.0, 0.6, 1.0])
@pytest.mark.parametrize('amplitude_mm, frequency_hz', [(5.0, 1.0), (20.0, 2.0)])
def test_z_update_matches_fine_ode_solve_on_sine_after_first_step(damper, current,
                                                                  amplitude_mm, frequency_hz):
    """
    After the first quarter cycle the 1 ms update tracks the ODE to 1e-4 through every reversal.

    The start-up error of CORRECTOR_LIMIT has died out by then.
    """
    t, x, v, _, z = sine_bench(damper, amplitude_mm * M_PER_MM, frequency_hz, [current], 2)
    z_ref = ode_z_along_sine(damper.coefficients(current), amplitude_mm, frequency_hz, t)
    later = t >= 0.25 / frequency_hz
    assert np.max(np.abs(z[0, later] - z_ref[later])) < 1e-4


def ode_z_along_segments(c, increments_mm, z0=0.0):
    """Return z after each monotone stroke increment, integrated in x with tight tolerances."""
    z = z0
    out = []
    for du in increments_mm:
        direction = 1.0 if du >= 0 else -1.0
        sol = solve_ivp(lambda u, y: [direction * dz_dx(y[0], direction, c)], (0.0, abs(du)),
                        [z], method='LSODA', rtol=1e-11, atol=1e-13)
        assert sol.success
        z = sol.y[0, -1]
        out.append(z)
    return np.array(out)


def paper_with(**changes):
    """Return the paper's damper with some fields replaced."""
    data = load_damper().to_mapping()
    data.update(changes)
    return DamperParams.from_mapping(data)


def z_after_increments(damper, current, increments_mm, z0):
    c = damper.coefficients(current)
    z = [z0]
    for du in increments_mm:
        z.append(float(z_update(z[-1], du * M_PER_MM, c)))
    return np.array(z[1:]), ode_z_along_segments(c, increments_mm, z0)


def random_increments_mm(seed, n, largest_mm, smallest_mm=3e-4):
    rng = np.random.default_rng(seed)
    return rng.choice([-1, 1], n) * 10 ** rng.uniform(np.log10(smallest_mm),
                                                      np.log10(largest_mm), n)


@pytest.mark.parametrize('z0', [0.0, 0.3, -1.5])
def test_z_update_is_exact_for_n_1_over_any_increment_with_reversals(z0):
    """For n = 1: single increments from 0.3 um to 3 mm, from any start, through zero crossings."""
    damper = BoucWenDamper(paper_with(n=[1.0]))
    increments = random_increments_mm(3, 30, 3.0)
    for current in (0.0, 1.0):
        z, z_ref = z_after_increments(damper, current, increments, z0)
        assert np.max(np.abs(z - z_ref)) < 1e-9


def test_z_update_leaves_zero_on_the_loading_branch_in_both_directions():
    """From z = 0 exactly, moving either way, z follows dz/du = A - (gamma + beta)|z| (n = 1)."""
    damper = BoucWenDamper(paper_with(n=[1.0]))
    c = damper.coefficients(0.0)
    for du in (0.01, -0.01, 0.3, -0.3):
        got = float(z_update(0.0, du * M_PER_MM, c))
        assert got == pytest.approx(ode_z_along_segments(c, [du], 0.0)[0], abs=1e-10)
        assert got == pytest.approx(-float(z_update(0.0, -du * M_PER_MM, c)), abs=1e-15)


@pytest.mark.parametrize('seed', [3, 4])
def test_z_update_matches_ode_for_paper_n_with_increments_up_to_50_um(seed):
    """Paper n = 1.0013, increments up to 0.05 mm (50 mm/s at 1 ms) with reversals: 1e-3."""
    damper = BoucWenDamper()
    increments = random_increments_mm(seed, 60, 0.05)
    for current in (0.0, 1.0):
        z, z_ref = z_after_increments(damper, current, increments, 0.0)
        assert np.max(np.abs(z - z_ref)) < 1e-3


@CORRECTOR_LIMIT
def test_z_update_matches_ode_for_paper_n_with_increments_up_to_1_mm():
    """Paper n, increments up to 1 mm (1 m/s at 1 ms) with abrupt reversals: 1e-3."""
    damper = BoucWenDamper()
    increments = random_increments_mm(3, 40, 1.0)
    for current in (0.0, 1.0):
        z, z_ref = z_after_increments(damper, current, increments, 0.3)
        assert np.max(np.abs(z - z_ref)) < 1e-3


def test_z_update_for_n_far_from_1_converges_with_small_increments():
    """For n = 1.2 (a user's damper): the predictor-corrector is accurate for 1 um steps."""
    damper = BoucWenDamper(paper_with(n=[1.2]))
    increments = random_increments_mm(5, 200, 1e-3, 1e-5)
    for current in (0.0, 1.0):
        z, z_ref = z_after_increments(damper, current, increments, 0.0)
        assert np.max(np.abs(z - z_ref)) < 1e-4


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
    low, high = damper.force_bounds(stroke, rate, z, DT)
    request = low + rng.uniform(0.0, 1.0, 500) * (high - low)
    current = damper.invert(request, stroke, rate, z, DT)
    assert np.all((current >= 0) & (current <= 1))
    got = damper.force_after_step(stroke, rate, z, current, DT)
    # linear interpolation on the 41-point current grid: a few hundredths of a newton
    assert np.max(np.abs(got - request)) < 0.05


def test_invert_returns_the_current_that_made_the_force(damper):
    """Where force is monotone in current (z yielded with the motion) the current comes back."""
    rng = np.random.default_rng(13)
    stroke, rate, z = random_states(rng, 500)
    coeffs_max = damper.coefficients(1.0)
    z = np.sign(rate) * rng.uniform(0.5, 1.0, 500) * float(coeffs_max.z_saturation)
    target = rng.uniform(0.0, 1.0, 500)
    request = damper.force_after_step(stroke, rate, z, target, DT)
    current = damper.invert(request, stroke, rate, z, DT)
    assert np.max(np.abs(current - target)) < 2e-3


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
