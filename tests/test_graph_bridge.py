# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
``run_graph --plant bridge``: virtual ECU + lifecycle bridge in place of the plant node.

Lockstep through the real processes (virtual_ecu on an slcan pty, a TCP port or a Unix
socket, bridge_node driven by lifecycle_drive, controller, inverse, recorder) equals the
offline sensing loop (mr_damper_bridge.offline) with the same road, sensor seed,
estimator, law and inverse, sample for sample, and its worst level is no ERROR; realtime
at 1 kHz completes and reports its stale figures.
"""
import math
from pathlib import Path

from graph_support import make_inverse, ros_env, shm_clean, weights  # noqa: F401 - fixtures
from mr_common.diagnostics import status_values
from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import load_quarter_car
from mr_damper_plant.roads import make_road
from mr_suspension_control.graph.bridge import bridge_entry, run_separate_bridge
from mr_suspension_control.graph.in_process import GraphConfig
from mr_suspension_control.recording.mcap_run import load_run
import numpy as np
import pytest

DURATION_S = 1.0
SPEED = 16.0
RATIO = 0.63
SEED = 3
SENSOR_SEED = 9


def _policy(law, damper, weights):  # noqa: F811 - the fixture's value
    from test_graph_lockstep import _same_controller
    controller = _same_controller(law, damper)
    controller.reset()
    inverse = make_inverse(weights) if law == 'fuzzy' else None
    i_max = damper.current_max_A

    def policy(v, s, r):
        out = controller.compute_one(v, s, r)
        if inverse is None:
            return out
        return min(max(inverse.predict_one(s, r, out), 0.0), i_max)

    return policy


@pytest.mark.parametrize('law,compose,ecu_line', [
    ('skyhook', (), 'pty'), ('fuzzy', (), 'pty'),
    ('skyhook', (), 'tcp'),  # slcan on a loopback TCP port (pyserial URL socket://)
    ('fuzzy', ('controller_node', 'inverse_node'), 'pty'),  # the two in one mrsus_container
    # and the bridge, on a Unix socket of mode 0600 (URL unix://PATH)
    ('fuzzy', ('bridge_node', 'controller_node', 'inverse_node'), 'unix'),
    # and the recorder: the container ends when the recording is complete
    ('fuzzy', ('bridge_node', 'controller_node', 'inverse_node', 'recorder_node'), 'tcp')])
def test_lockstep_bridge_equals_the_offline_sensing_loop(  # noqa: F811
        law, compose, ecu_line, tmp_path, ros_env, weights):  # noqa: F811
    from mr_damper_bridge.offline import run_sensing_loop
    path = tmp_path / f'{law}.mcap'
    # ecu_timeout_ms: in lockstep the ECU answers when its process is scheduled; with the
    # suite in four workers on two cores one answer took 111 ms (over the 100 ms default: an
    # ERROR). This test is of equality, not of timing: here the bound is one on a hang.
    cfg = GraphConfig(law=law, mode='lockstep', duration_s=DURATION_S, speed_m_per_s=SPEED,
                      installation_ratio=RATIO, seed=SEED, record=str(path), settle_s=0.0,
                      weights=weights or None, compose=compose,
                      extra={'bridge_node': {'ecu_timeout_ms': 1000.0}})
    try:
        out = run_separate_bridge(cfg, ros_env, tmp_path / 'logs', timeout_s=90,
                                  sensor_seed=SENSOR_SEED, ecu_line=ecu_line)
    finally:
        shm_clean()
    assert ('container' in out['codes']) == bool(compose), out['codes']
    assert set(out['codes']).isdisjoint(compose), out['codes']  # no node ran twice
    run = load_run(path)
    n = int(round(DURATION_S * 1000)) + 1
    assert run.stamp_ns.size == n and np.all(np.diff(run.stamp_ns) == 1_000_000)
    loop = run.loop()
    assert loop['fallback'] == 0 and loop['stale'] == 0 and loop['bridge.dropped'] == 0
    assert loop['role'] == 'plant' and loop['bridge.crc_errors'] == 0
    assert loop['channel'].startswith({'pty': '/', 'tcp': 'socket://127.0.0.1:',
                                       'unix': 'unix:///'}[ecu_line]), loop['channel']
    # A lockstep ECU sends no sample until commanded: neither that wait, nor its command
    # watchdog before the first command, nor a gap in its status frames before the loop (a
    # loaded host: 187 ms) is an ERROR (run_graph exits 3 on one).
    assert run.diagnostics_level() != 'ERROR', run.errors

    damper = BoucWenDamper()
    car = load_quarter_car(installation_ratio=RATIO)
    road = make_road('iso8608_C', SPEED, DURATION_S, 1e-3, SEED)
    ref = run_sensing_loop(_policy(law, damper, weights), road, car, damper, 1e-3,
                           SENSOR_SEED, SPEED)
    with np.load(out['truth']) as truth:
        for key in ('body_acceleration', 'deflection', 'tire_load', 'body_velocity'):
            np.testing.assert_allclose(truth[key], ref.truth[key], rtol=0, atol=1e-9)
    np.testing.assert_allclose(run.body_velocity, ref.estimate['body_velocity'], rtol=0,
                               atol=1e-9)
    np.testing.assert_allclose(run.damper_force, ref.estimate['damper_force'], rtol=0,
                               atol=1e-9)
    # The recorded command is the controller's float; the ECU got it in whole mA.
    from mr_damper_bridge.codec import current_to_mA
    sent = np.array([current_to_mA(x) * 1e-3 for x in run.current[:-1]])
    np.testing.assert_allclose(sent, ref.current[:-1], rtol=0, atol=1e-12)
    entry = bridge_entry(path, out['truth'], 'lockstep')
    assert entry['bridge']['frames_tx'] >= n and entry['bridge']['estimator']
    assert entry['estimator_rms_error']['body_velocity_m_per_s'] < 0.05


def test_realtime_bridge_at_1khz_reports_stale_figures(tmp_path, ros_env):  # noqa: F811
    path = tmp_path / 'skyhook.mcap'
    cfg = GraphConfig(law='skyhook', mode='realtime', duration_s=1.0, loop_rate_hz=1000.0,
                      speed_m_per_s=SPEED, installation_ratio=RATIO, seed=SEED,
                      record=str(path), settle_s=0.2, with_inverse=False)
    try:
        run_separate_bridge(cfg, ros_env, tmp_path / 'logs', timeout_s=90)
    finally:
        shm_clean()
    loop = load_run(path).loop()
    assert loop['steps'] == 1000 and loop['complete'] is True
    assert 0.0 <= loop['stale_fraction'] <= 1.0 and not math.isnan(loop['achieved_rate_hz'])
    assert loop['bridge.frames_rx'] > 1000 and loop['commands'] > 0


def test_ecu_killed_mid_run_the_graph_rides_it_out(tmp_path, ros_env, weights):  # noqa: F811
    """
    Kill the ECU mid-run, restart it: bridge ERROR then resynchronised, the rest unmoved.

    Controller and inverse keep running (never restarted), the recorder keeps every message
    the bridge published, and the recording holds the bridge's ERROR status.
    """
    import os
    import signal
    import subprocess
    import time

    from mr_common import topics as t
    from mr_suspension_control.graph.bridge import bridge_parameters, ecu_command
    from mr_suspension_control.graph.in_process import node_parameters
    from mr_suspension_control.recording.mcap_run import iter_messages
    from mr_suspension_control.graph.separate import graph_env, node_command
    path = tmp_path / 'fuzzy.mcap'
    cfg = GraphConfig(law='fuzzy', mode='realtime', duration_s=3.0, loop_rate_hz=500.0,
                      speed_m_per_s=SPEED, installation_ratio=RATIO, seed=SEED,
                      record=str(path), settle_s=0.2, weights=weights or None)
    params = node_parameters(cfg)
    params['recorder_node']['topics'] = [x.name for x in t.TOPICS + t.SENSOR_TOPICS]
    env = graph_env(ros_env)
    link = tmp_path / 'ecu'
    procs = {}

    def start(name, cmd):
        with open(tmp_path / f'{name}.log', 'w') as out:
            procs[name] = subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT,
                                           start_new_session=True)

    try:
        for node in ('recorder_node', 'controller_node', 'inverse_node'):
            start(node, node_command(node, params[node]))
        start('ecu', ecu_command(cfg, link, tmp_path / 'truth.npz', 0))
        deadline = time.monotonic() + 20
        while not link.is_symlink():
            assert time.monotonic() < deadline, (tmp_path / 'ecu.log').read_text()
            time.sleep(0.05)
        bridge = bridge_parameters(cfg, link)
        bridge['reconnect_period_s'] = 0.1
        start('bridge', node_command('bridge_node', bridge))
        drive = subprocess.run(node_command('lifecycle_drive', {})[:1] + [
            '/bridge_node', 'configure', 'activate', '--timeout', '90'], env=env,
            capture_output=True, text=True, timeout=200)
        assert drive.returncode == 0, drive.stderr
        time.sleep(2.0)                              # running (peers, settle, then 1 s)
        os.killpg(procs['ecu'].pid, signal.SIGKILL)
        procs['ecu'].wait(5)
        time.sleep(0.6)
        start('ecu', ecu_command(cfg, link, tmp_path / 'truth2.npz', 0))
        deadline = time.monotonic() + 40
        while procs['bridge'].poll() is None or procs['recorder_node'].poll() is None:
            assert time.monotonic() < deadline, (tmp_path / 'bridge.log').read_text()
            time.sleep(0.1)
        assert procs['bridge'].returncode == 0 and procs['recorder_node'].returncode == 0
        assert procs['controller_node'].poll() is None and procs['inverse_node'].poll() is None
    finally:
        for proc in procs.values():
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGINT)
                try:
                    proc.wait(10)
                except subprocess.TimeoutExpired:
                    os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait(5)
        shm_clean()
    loop = load_run(path).loop()  # the recorder's status 0: nothing the bridge sent is missing
    assert loop['complete'] is True and loop['bridge.reconnects'] >= 1
    assert loop['bridge.bus_errors'] >= 1
    statuses = [status for _topic, _type, _t, msg in iter_messages(path, {'/diagnostics'})
                for status in msg.status
                if status_values(status).get('node', '').endswith('bridge_node')]
    levels = [s.level[0] if isinstance(s.level, bytes) else s.level for s in statuses]
    # ERROR while the ECU was silent; at the end the ECU is back (the level then grades the
    # loop's stale commands as the plant's does, which a loaded host may still make ERROR).
    assert 2 in levels and any('ECU silent' in s.message for s in statuses), levels
    assert 'ECU' not in statuses[-1].message, statuses[-1].message
    assert status_values(statuses[-1])['bridge.ecu_silent'] == 'false'
    log = (tmp_path / 'bridge.log').read_text()
    assert 'ECU silent' in log and 'reopened' in log


SPENCER_PROFILE = Path(__file__).resolve().parents[1] / 'results/damper_profiles/dyke_ransim_u'


def test_lockstep_bridge_with_a_spencer_profile_equals_the_offline_loop(  # noqa: F811
        tmp_path, ros_env):  # noqa: F811
    """
    A Spencer damper's profile through ECU and bridge (run_graph --plant bridge --profile).

    The ECU simulates the damper's own family and the bridge's estimator carries its z and
    w; lockstep equals :func:`run_sensing_loop` with that damper, sample for sample.
    """
    from mr_common.damper_profile import read_profile
    from mr_damper_bridge.offline import run_sensing_loop
    from mr_damper_plant.params import load_damper
    from mr_damper_plant.spencer import damper_for, SpencerDamper
    from mr_suspension_control.laws.gains import tuned_defaults
    from mr_suspension_control.laws.registry import make_controller
    profile = read_profile(SPENCER_PROFILE)
    damper = damper_for(load_damper(profile.damper))
    assert isinstance(damper, SpencerDamper)
    path = tmp_path / 'skyhook.mcap'
    duration = 0.5
    cfg = GraphConfig(law='skyhook', mode='lockstep', duration_s=duration, speed_m_per_s=SPEED,
                      installation_ratio=RATIO, seed=SEED, record=str(path), settle_s=0.0,
                      damper_yaml=str(profile.damper), gains_yaml=str(profile.gains),
                      gains_profile=profile.gains_profile, weights=str(profile.weights))
    try:
        out = run_separate_bridge(cfg, ros_env, tmp_path / 'logs', timeout_s=90,
                                  sensor_seed=SENSOR_SEED)
    finally:
        shm_clean()
    run = load_run(path)
    loop = run.loop()
    assert run.stamp_ns.size == int(round(duration * 1000)) + 1
    assert loop['fallback'] == 0 and loop['stale'] == 0 and loop['bridge.dropped'] == 0
    on = tuned_defaults(profile.gains, profile.gains_profile).gain('skyhook', 'on_current_A')
    assert on == pytest.approx(damper.current_max_A)  # the profile's: its largest command (V)
    controller = make_controller('skyhook', damper, on_current_A=on)
    controller.reset()
    ref = run_sensing_loop(controller.compute_one, make_road('iso8608_C', SPEED, duration, 1e-3,
                                                             SEED),
                           load_quarter_car(installation_ratio=RATIO), damper, 1e-3,
                           SENSOR_SEED, SPEED)
    with np.load(out['truth']) as truth:
        for key in ('body_acceleration', 'deflection', 'tire_load', 'damper_force'):
            np.testing.assert_allclose(truth[key], ref.truth[key], rtol=0, atol=1e-9)
    for key in ('body_velocity', 'damper_force'):
        np.testing.assert_allclose(getattr(run, key), ref.estimate[key], rtol=0, atol=1e-9)
    assert np.ptp(ref.current) > 2.0  # the law switched over the damper's range
    err = ref.estimate['damper_force'][200:] - ref.truth['damper_force'][200:]
    assert np.sqrt(np.mean(err ** 2)) < 0.1 * np.sqrt(np.mean(ref.truth['damper_force'] ** 2))
