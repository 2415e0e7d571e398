# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Sensors, ECU and estimator without ROS: seeds, watchdog, and the Kalman filter's errors."""
from mr_damper_bridge import codec as c
from mr_damper_bridge.estimator import CornerEstimator, expm, HighPassIntegrator
from mr_damper_bridge.offline import make_ecu, run_sensing_loop
from mr_damper_bridge.sensors import CornerSensors
from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import load_quarter_car
from mr_damper_plant.roads import make_road
import numpy as np
import pytest

SPEED, RATIO = 16.2842, 0.6411


@pytest.fixture(scope='module')
def plant():
    return load_quarter_car(installation_ratio=RATIO), BoucWenDamper()


def _rms(x):
    return float(np.sqrt(np.mean(np.square(x))))


def test_expm_matches_a_rotation():
    a = np.array([[0.0, -3.0], [3.0, 0.0]])
    assert np.allclose(expm(a), [[np.cos(3), -np.sin(3)], [np.sin(3), np.cos(3)]], atol=1e-12)


def test_sensors_are_seeded_quantised_and_saturate():
    k = c.CanCodec()
    a = CornerSensors(k.sensor_scale, seed=3)
    b = CornerSensors(k.sensor_scale, seed=3)
    other = CornerSensors(k.sensor_scale, seed=4)
    values = [(0.5 * i, -2.0 * i, 1e-3 * i) for i in range(20)]
    ra = [a.sample(v) for v in values]
    assert ra == [b.sample(v) for v in values]
    assert ra != [other.sample(v) for v in values]
    assert all(0 <= x <= 4095 and isinstance(x, int) for r in ra for x in r.values())
    assert CornerSensors(k.sensor_scale, 0).sample((1e3, 0.0, 0.0))['BodyAccel'] == 4095
    from mr_damper_bridge.sensors import SensorSpec
    with pytest.raises(ValueError, match='must divide'):
        CornerSensors(k.sensor_scale, 0, 1000.0, (SensorSpec('BodyAccel', 0, 0, 300.0),))
    slow = CornerSensors(k.sensor_scale, 0, 1000.0, (SensorSpec('Stroke', 0, 0, 250.0),))
    held = [slow.sample((1e-3 * i,))['Stroke'] for i in range(8)]
    assert held[:4] == [held[0]] * 4 and held[4] != held[0]   # 250 Hz: held for 4 samples
    assert CornerSensors(k.sensor_scale, 0, 500.0).every == [1, 1, 1]


def test_ecu_watchdog_fails_safe_after_20_ms(plant):
    car, damper = plant
    k = c.CanCodec()
    road = make_road('flat', SPEED, 0.1, 1e-3, 0)
    ecu = make_ecu(car, damper, road, 1e-3, 0, k, failsafe_current_A=0.1)
    ms = 1_000_000
    assert ecu.current_for_step(0) == 0.1 and ecu.timed_out      # no command yet
    frame = k.encode(c.COMMAND, {'Mode': c.MODE_NORMAL, 'CurrentCmd': 800}, 0)
    assert ecu.receive(k.ids[c.COMMAND], frame, 5 * ms)
    assert ecu.current_for_step(25 * ms) == pytest.approx(0.8) and not ecu.timed_out
    assert ecu.current_for_step(25 * ms + 1) == 0.1 and ecu.timed_out
    status = k.check(k.ids[c.STATUS], ecu.status_frame(), c.FrameCounts(), {})[1]
    assert status['FaultCmdTimeout'] == 1 and status['Mode'] == c.MODE_FAILSAFE
    bad = bytearray(k.encode(c.COMMAND, {'CurrentCmd': 900}, 1))
    bad[3] ^= 0x40
    assert not ecu.receive(k.ids[c.COMMAND], bytes(bad), 30 * ms)  # wrong CRC: not applied
    assert ecu.invalid_commands == 1 and ecu.current_for_step(30 * ms) == 0.1
    ecu.open_coil = True
    ecu.step(0.8)
    status = k.check(k.ids[c.STATUS], ecu.status_frame(), c.FrameCounts(), {})[1]
    assert status['FaultOpenCoil'] == 1 and status['CoilCurrent'] == 0


def test_kalman_filter_beats_integration_with_a_high_pass(plant):
    car, damper = plant
    road = make_road('iso8608_C', SPEED, 6.0, 1e-3, 1)
    res = run_sensing_loop(lambda v, s, r: 1.0 if v * r >= 0 else 0.0, road, car, damper,
                           1e-3, sensor_seed=5, speed_m_per_s=SPEED)
    tr, est = res.truth, res.estimate
    settle = slice(1000, None)
    err_v = _rms(est['body_velocity'][settle] - tr['body_velocity'][settle])
    err_r = _rms(est['stroke_rate'][settle] - tr['stroke_rate'][settle])
    # The plain alternative on the same measured accelerations (counts -> m/s^2).
    k = c.CanCodec()
    sensors = CornerSensors(k.sensor_scale, 5)
    best_v = best_r = np.inf
    for cutoff in (0.1, 0.3, 1.0):
        hp = HighPassIntegrator(RATIO, 1e-3, cutoff)
        sensors = CornerSensors(k.sensor_scale, 5)
        out = []
        for a_b, a_w, s in zip(tr['body_acceleration'], tr['wheel_acceleration'], tr['stroke']):
            m = k.physical({**sensors.sample((a_b, a_w, s)), 'SampleTick': 0})
            out.append(hp.update(m[0], m[1]))
        out = np.array(out)
        best_v = min(best_v, _rms(out[settle, 0] - tr['body_velocity'][settle]))
        best_r = min(best_r, _rms(out[settle, 1] - tr['stroke_rate'][settle]))
    assert err_v < 0.5 * best_v, (err_v, best_v)
    assert err_r < 0.5 * best_r, (err_r, best_r)
    assert err_v < 0.2 * _rms(tr['body_velocity'][settle])
    assert _rms(est['tire_load'][settle] - tr['tire_load'][settle]) < \
        0.05 * _rms(tr['tire_load'][settle])
    assert _rms(est['damper_force'][settle] - tr['damper_force'][settle]) < \
        0.05 * _rms(tr['damper_force'][settle])
    assert res.counts.dropped == 0


def test_the_sensing_loop_is_deterministic_and_seeded(plant):
    car, damper = plant
    road = make_road('iso8608_C', SPEED, 0.5, 1e-3, 0)

    def policy(v, s, r):
        return 0.3

    a = run_sensing_loop(policy, road, car, damper, 1e-3, 1, SPEED)
    b = run_sensing_loop(policy, road, car, damper, 1e-3, 1, SPEED)
    other = run_sensing_loop(policy, road, car, damper, 1e-3, 2, SPEED)
    assert np.array_equal(a.estimate['body_velocity'], b.estimate['body_velocity'])
    assert not np.array_equal(a.estimate['body_velocity'], other.estimate['body_velocity'])
    assert np.array_equal(a.truth['tire_load'], other.truth['tire_load'])  # same plant input
    assert isinstance(a.estimate, dict) and CornerEstimator.N_STATES == 8


def _spencer():
    """Return a Spencer damper with a falling driver lag and the tanh element (fused loop's)."""
    from dataclasses import replace

    from mr_damper_plant.identification.bench_records import spencer_1997_params
    from mr_damper_plant.spencer import SpencerDamper
    return SpencerDamper(replace(spencer_1997_params(lag_rate_per_s=250.0),
                                 lag_fall_rate_per_s=64.0, tanh_force_N=(261.0, 74.0),
                                 tanh_velocity_m_per_s=0.0285))


@pytest.mark.parametrize('family,anchor', [('bouc_wen', True), ('bouc_wen', False),
                                           ('spencer', True)])
def test_the_compiled_update_equals_the_numpy_reference(plant, family, anchor):
    """Compiled update = NumPy reference, either family (Spencer: z and w carried)."""
    from mr_damper_bridge.estimator import EstimatorConfig
    car, damper = plant
    if family == 'spencer':
        damper = _spencer()
    i_max = damper.current_max_A
    res = run_sensing_loop(lambda v, s, r: i_max if v * r >= 0 else 0.0,
                           make_road('iso8608_C', SPEED, 1.5, 1e-3, 3), car, damper, 1e-3,
                           sensor_seed=2, speed_m_per_s=SPEED)
    tr = res.truth
    if family == 'spencer':  # the ECU's plant is the damper's own: the estimate follows it
        # (this damper's c1 of 28 N s/mm before yield makes its force sensitive to the rate)
        settle = slice(500, None)
        for key in ('damper_force', 'stroke_rate'):
            err = _rms(res.estimate[key][settle] - tr[key][settle])
            assert err < 0.1 * _rms(tr[key][settle]), (key, err)
    # Spencer: the damper's own driver lag (rising and falling); Bouc-Wen: a coil's.
    cfg = EstimatorConfig(speed_m_per_s=SPEED, body_velocity_anchor_std=0.3 if anchor else 0.0,
                          coil_time_constant_s=0.0 if family == 'spencer' else 0.004)
    fast, ref = (CornerEstimator(car, damper, 1e-3, cfg) for _ in range(2))
    assert fast.spencer == (family == 'spencer') and fast._fall_lag > 0
    rng = np.random.default_rng(4)
    worst = np.zeros(7)
    scale = np.zeros(7)
    for k, (a_b, a_w, s) in enumerate(zip(tr['body_acceleration'], tr['wheel_acceleration'],
                                          tr['stroke'])):
        current = min(float(res.current[k]) + 0.3 * rng.random(), i_max)
        noisy = (a_b + 0.02 * rng.standard_normal(), a_w + 0.1 * rng.standard_normal(),
                 s + 1e-4)  # a stroke offset the filter must learn
        e_fast = np.array(fast.update(*noisy, current))
        e_ref = np.array(ref.update_reference(*noisy, current))
        worst = np.maximum(worst, np.abs(e_fast - e_ref))
        scale = np.maximum(scale, np.abs(e_ref))
    assert np.all(np.isfinite(worst)) and np.all(scale > 0)
    assert np.all(worst <= 1e-9 * scale), worst / scale
    assert np.allclose(fast.p, ref.p, rtol=1e-9, atol=1e-18)
    assert fast.z == pytest.approx(ref.z, rel=1e-9, abs=1e-12)
    assert fast.w == pytest.approx(ref.w, rel=1e-9, abs=1e-12)
    assert (fast.w != 0.0) == (family == 'spencer')
