# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Faults the graph survives.

In one process (fault injection, ``fault_drop_fraction`` / ``fault_delay_ms`` /
``fault_seed`` on the inverse and controller nodes):

* realtime, answers dropped: the watchdog falls back, stale steps and
  fallbacks are counted, the loop runs every step;
* realtime, answers delayed: the round-trip statistics show the delay, the
  steps are stale, many answers are in flight at once (nothing blocks);
* lockstep, answers dropped: each drop costs exactly one resend, a dropped
  resend exactly one fail-safe step; the loop never hangs.

Separate processes (the console scripts, as ``ros2 run`` starts them), one run:

* the inverse node killed with SIGKILL mid-run (realtime): the plant falls
  back to the fail-safe current, counts it, and is back under closed-loop
  control once a new inverse node runs; the recording goes on meanwhile;
* the plant restarted (a lockstep run after the realtime one) while
  controller and inverse run: both reset (counted) and the new run is the
  offline simulation figure for figure, so the Elman context was cleared;
* one recorder ended with SIGTERM: a finished file (rosbags reads it, summary
  present, counts equal); one killed with SIGKILL: everything up to its last
  flushed chunk reads back, and ``recover_mcap`` rewrites a readable file.

No timing thresholds: only counts and relations between counts.
"""
import json
import os
import signal
import subprocess
import threading
import time

from graph_support import (make_inverse, procs, ros_env, use_short_lease,  # noqa: F401
                           weights)
from mr_common import diagnostics as diag
from mr_common import topics as t
from mr_common import wire
from mr_suspension_control.graph.in_process import GraphConfig, run_in_process
from mr_suspension_control.graph.separate import node_command
from mr_suspension_control.recording.mcap_run import (iter_messages, read_summary, RecordingError,
                                                      recover_main)
import numpy as np
import pytest
from rosbags.highlevel import AnyReader


# -- injected faults, one process ------------------------------------------------------------
def test_dropped_commands_realtime_watchdog_counts(ros_env, weights):  # noqa: F811
    rate, duration, timeout_ms = 500.0, 1.0, 3.0
    cfg = GraphConfig(law='fuzzy', mode='realtime', loop_rate_hz=rate, duration_s=duration,
                      settle_s=0.0, command_timeout_ms=timeout_ms, weights=weights or None,
                      extra={'inverse_node': {'fault_drop_fraction': 0.3, 'fault_seed': 7}})
    result = run_in_process(cfg, timeout_s=60)
    plant, inv = result.plant, result.inverse
    n = int(rate * duration)
    assert plant['complete'] is True and plant['steps'] == n  # the loop ran every step
    # Sample 0 goes out again, newly stamped, while no answer has come (a first tick that
    # ran late puts the next one close behind it): each of those is answered too. The last
    # sample's request can still be in flight when the run ends and the counters are read
    # (seen once in a fresh-clone suite: 500 of 501), so it may be missing, nothing else.
    expected = n + 1 + plant['warmup_samples']
    assert expected - 1 <= inv['answered'] <= expected
    assert inv['fault_dropped'] > 0.15 * (n + 1)
    sent = result.published['/damper/current_command']
    assert sent == inv['answered'] - inv['fault_dropped']
    assert plant['commands'] == sent and plant['dropped'] == 0
    # Every dropped answer (but the last sample's) left the next step without a fresh
    # command; runs of drops outlast the watchdog: fail-safe steps, counted.
    assert plant['stale'] >= inv['fault_dropped'] - 1
    assert 0 < plant['fallback'] <= plant['stale'] <= plant['steps']
    assert plant['stale_fraction'] == plant['stale'] / plant['steps']


def test_delayed_commands_realtime_latency_reports_it(ros_env, weights):  # noqa: F811
    rate, duration, delay_ms = 500.0, 1.0, 25.0
    cfg = GraphConfig(law='fuzzy', mode='realtime', loop_rate_hz=rate, duration_s=duration,
                      settle_s=0.0, command_timeout_ms=100.0, weights=weights or None,
                      # no warm-up: the start before any answer is part of what is measured
                      extra={'inverse_node': {'fault_delay_ms': delay_ms},
                             'plant_node': {'first_answer_timeout_s': 0.0}})
    result = run_in_process(cfg, timeout_s=60)
    plant, inv = result.plant, result.inverse
    n = int(rate * duration)
    assert plant['complete'] is True and plant['steps'] == n
    assert inv['fault_delayed'] == inv['answered'] == n + 1 and inv['fault_dropped'] == 0
    # Many answers waited at once: the delay never blocked the node's callbacks.
    assert inv['fault_max_in_flight'] >= 2
    # The round trip includes the delay, every time.
    assert plant['rtt_p50_ms'] >= delay_ms and plant['rtt_max_ms'] >= plant['rtt_p50_ms']
    # A step is fresh only if the previous tick was more than the delay ago; there are at most
    # (run time / delay) such ticks, so nearly every step is stale.
    wall_s = plant['steps'] / plant['achieved_rate_hz']
    assert plant['stale'] >= plant['steps'] - wall_s / (delay_ms * 1e-3)
    # The first step comes before any answer can: the watchdog's fail-safe current.
    assert 1 <= plant['fallback'] <= plant['stale']
    # The delayed answers did arrive (but those still queued when the run ended).
    assert n // 2 < plant['commands'] <= result.published['/damper/current_command'] <= n + 1


def test_dropped_answers_lockstep_resend_then_failsafe(ros_env):  # noqa: F811
    """
    Skyhook (the controller answers the plant itself): a dropped answer is resent once.

    A dropped answer makes the plant resend the state once (half of lockstep_timeout_ms);
    the controller answers the repeat from its cache, and if that is dropped too the plant
    steps on the fail-safe current.
    """
    import rclpy
    from rclpy.context import Context
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter

    from mr_damper_plant.nodes.plant_node import PlantNode
    from mr_suspension_control.nodes.controller_node import ControllerNode

    ctx = Context()
    rclpy.init(context=ctx)
    executor = EventsExecutor(context=ctx)
    nodes = []
    try:
        controller = ControllerNode(context=ctx, parameter_overrides=[
            Parameter('law', value='skyhook'), Parameter('fault_drop_fraction', value=0.25),
            Parameter('fault_seed', value=3)])
        plant = PlantNode(context=ctx, parameter_overrides=[
            Parameter('mode', value='lockstep'), Parameter('duration_s', value=0.06),
            Parameter('min_subscribers', value=1), Parameter('settle_s', value=0.0),
            Parameter('lockstep_timeout_ms', value=100.0),
            Parameter('failsafe_current_A', value=0.3)])
        nodes = [controller, plant]
        # What became of every answer the controller tried to send, per sample.
        attempts = {}
        inject = controller.faults.publish

        def spy(msg):
            before = controller.faults.dropped
            inject(msg)
            stamp = wire.decode_vector3_stamped(bytes(msg))[0]
            attempts.setdefault(stamp, []).append(controller.faults.dropped > before)

        controller._send = spy
        for node in nodes:
            executor.add_node(node)
        while not plant.done.done():
            executor.spin_until_future_complete(plant.done, timeout_sec=0.2)
        s = plant.stats
        dropped = controller.faults.dropped
        assert s.steps == 60 and plant.report()['complete'] is True
        assert len(attempts) == 61 and sum(map(sum, attempts.values())) == dropped
        first_dropped = [a for a in attempts.values() if a[0]]
        assert len(first_dropped) >= 4
        # A dropped answer: the state is sent again, once, and answered from the cache ...
        assert all(len(a) == 2 for a in first_dropped)
        assert s.resent == sum(len(a) == 2 for a in attempts.values()) == controller.repeats
        # ... and when that answer is dropped too, the plant steps on the fail-safe current.
        assert s.fallback == sum(a == [True, True] for a in attempts.values()) >= 1
        assert dropped == s.resent + s.fallback
        assert controller.answered == 61       # the law stepped once per sample
        assert controller.report()['fault_dropped'] == dropped
        assert s.stale == s.fallback and s.late == 0
    finally:
        for node in nodes:
            node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=ctx)


# -- process faults --------------------------------------------------------------------------
class Monitor:
    """
    A node in the test process that counts current commands and keeps last diagnostics.

    It keeps each node's last diagnostics and is spun in a thread.
    """

    def __init__(self):
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Vector3Stamped
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.serialization import deserialize_message

        self.context = Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('fault_monitor', context=self.context)
        self.commands = 0
        self.diagnostics = {}

        def on_command(data):
            self.commands += 1

        def on_diag(data):
            for status in deserialize_message(data, DiagnosticArray).status:
                self.diagnostics[status.name] = diag.status_values(status)

        self.node.create_subscription(Vector3Stamped, t.CURRENT_COMMAND, on_command,
                                      t.record_qos(), raw=True)
        self.node.create_subscription(DiagnosticArray, t.DIAGNOSTICS, on_diag, t.record_qos(),
                                      raw=True)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self._stop = threading.Event()
        self.thread = threading.Thread(target=self._spin, daemon=True)
        self.thread.start()

    def _spin(self):
        while not self._stop.is_set() and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def close(self):
        import rclpy
        self._stop.set()
        self.thread.join(5)
        self.node.destroy_node()
        self.executor.shutdown()
        rclpy.try_shutdown(context=self.context)


def _wait_for(condition, timeout_s, what, procs=()):  # noqa: F811 - not the fixture
    deadline = time.monotonic() + timeout_s
    while not condition():
        for name, proc in procs:
            assert proc.poll() is None, f'{name} exited with status {proc.returncode}'
        assert time.monotonic() < deadline, f'timed out waiting for {what}'
        time.sleep(0.05)


def _flushed_messages(path):
    """
    Count the messages a truncated MCAP holds in chunks whose indexes are complete on disk.

    Counted from the message index records (independently of the recovery).
    """
    from mcap.records import MessageIndex
    from mcap.stream_reader import StreamReader
    count = 0
    with open(path, 'rb') as stream:
        try:
            for record in StreamReader(stream, skip_magic=False, emit_chunks=True).records:
                if isinstance(record, MessageIndex):
                    count += len(record.records)
        except Exception:  # noqa: BLE001 - the cut-off end
            pass
    return count


def test_processes_killed_and_restarted(tmp_path, ros_env, weights, procs,  # noqa: F811
                                        monkeypatch):
    rate, timeout_ms = 500.0, 20.0
    # A killed process stays a DDS peer until its lease runs out (20 s by default); its
    # readers never acknowledge, so a plant that ends meanwhile waits for them in vain while
    # the recorder may still be catching up. A 2 s lease (Fast DDS profile) for this test.
    use_short_lease(tmp_path, monkeypatch)
    env = dict(os.environ)
    logs = {}

    def start(name, node, params):
        logs[name] = tmp_path / f'{name}.log'
        with open(logs[name], 'w') as log:
            procs[name] = subprocess.Popen(node_command(node, params), stdout=log,
                                           stderr=subprocess.STDOUT, env=env)
        return procs[name]

    def log_of(name):
        return logs[name].read_text(errors='replace')

    def finish(name, sig, timeout=30):
        proc = procs[name]
        proc.send_signal(sig)
        try:
            code = proc.wait(timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
            raise AssertionError(f'{name} did not stop:\n{log_of(name)}')
        return code

    term, kill = tmp_path / 'term' / 'term.mcap', tmp_path / 'kill' / 'kill.mcap'
    stats1, stats2 = tmp_path / 'plant1.json', tmp_path / 'plant2.json'
    inverse_params = {'diagnostics_period_s': 0.1}
    if weights:
        inverse_params['weights'] = weights
    monitor = Monitor()
    try:
        start('rec_term', 'recorder_node', {'output': str(term)})
        start('rec_kill', 'recorder_node', {'output': str(kill), 'chunk_size_kib': 16,
                                            'flush_period_s': 0.25})
        start('controller', 'controller_node', {'law': 'fuzzy', 'diagnostics_period_s': 0.1})
        start('inverse', 'inverse_node', inverse_params)
        start('plant1', 'plant_node', {
            'mode': 'realtime', 'loop_rate_hz': rate, 'duration_s': 600.0,
            'command_timeout_ms': timeout_ms, 'min_subscribers': 4, 'settle_s': 0.3,
            'stats_file': str(stats1)})
        alive = list(procs.items())
        _wait_for(lambda: 'peers matched; running' in log_of('plant1'), 90, 'the plant',
                  alive)
        _wait_for(lambda: monitor.commands >= 200, 30, 'closed-loop commands', alive)

        # -- the inverse node dies; a new one takes over --
        procs['inverse'].send_signal(signal.SIGKILL)
        procs['inverse'].wait(10)
        killed_at = time.monotonic()
        time.sleep(0.5)
        before = monitor.commands
        start('inverse2', 'inverse_node', inverse_params)
        _wait_for(lambda: monitor.commands >= before + 250, 60, 'commands from the new inverse',
                  [(n, procs[n]) for n in ('plant1', 'controller', 'inverse2')])
        time.sleep(max(0.0, killed_at + 3.0 - time.monotonic()))  # the dead peer's lease ran out
        assert finish('plant1', signal.SIGINT) == 0, log_of('plant1')
        assert 'steps at' in log_of('plant1')

        # -- the plant restarts (a lockstep run) while controller and inverse run --
        time.sleep(0.3)  # (their diagnostics come every 0.1 s)
        resets_before = {name: int(monitor.diagnostics[name]['resets'])
                         for name in ('mrsus/graph/controller', 'mrsus/graph/inverse')}
        start('plant2', 'plant_node', {'mode': 'lockstep', 'duration_s': 0.3,
                                       'min_subscribers': 4, 'settle_s': 0.3,
                                       'stats_file': str(stats2)})
        assert procs['plant2'].wait(90) == 0, log_of('plant2')

        def both_reset():
            return all(int(monitor.diagnostics[name]['resets']) > before
                       for name, before in resets_before.items())
        _wait_for(both_reset, 20, 'controller and inverse to report the reset')

        # -- the recorders: SIGKILL and SIGTERM --
        time.sleep(0.3)
        procs['rec_kill'].send_signal(signal.SIGKILL)
        procs['rec_kill'].wait(10)
        assert finish('rec_term', signal.SIGTERM) == 0, log_of('rec_term')
        assert finish('controller', signal.SIGINT) == 0, log_of('controller')
        assert finish('inverse2', signal.SIGINT) == 0, log_of('inverse2')
        diagnostics = dict(monitor.diagnostics)
    finally:
        monitor.close()

    p1 = json.loads(stats1.read_text())
    p2 = json.loads(stats2.read_text())

    # The SIGTERM recorder wrote a finished file: summary present, rosbags reads it.
    summary = read_summary(term)
    rec = summary['metadata']['mrsus_recorder']
    assert rec['received'] == rec['written'] and rec['failed'] == '0'
    assert summary['message_count'] == int(rec['written'])
    with AnyReader([term]) as reader:
        assert sum(1 for _ in reader.messages()) == summary['message_count']

    # Split the recording into the realtime run (wall-clock stamps) and the lockstep run.
    states, commands = {}, {}
    for topic, _type, _t, msg in iter_messages(term, ['/damper/state', '/damper/current_command',
                                                      '/body/acceleration']):
        stamp = wire.stamp_ns(msg.header.stamp)
        if topic == '/damper/state':
            states[stamp] = msg
        elif topic == '/damper/current_command':
            commands.setdefault(stamp, msg.vector.x)
    realtime = sorted(s for s in states if s > 10 ** 15)
    lockstep = sorted(s for s in states if s < 10 ** 15)

    # -- the inverse outage: fail-safe steps, counted, and control resumed --
    assert len(realtime) == p1['published:/damper/state']  # the recording went on throughout
    index = {s: i for i, s in enumerate(realtime)}
    answered = sorted(index[s] for s in commands if s in index)
    gaps = np.diff(answered)
    outage = int(gaps.max()) - 1              # samples with no answer while no inverse ran
    timeout_steps = timeout_ms * 1e-3 * rate
    assert outage > 5 * timeout_steps
    assert p1['fallback'] >= outage - timeout_steps - 25  # the watchdog took over within ~20 ms
    assert p1['fallback'] <= p1['stale'] <= p1['steps']
    assert p1['interrupted'] is True and p1['dropped'] == 0
    resumed = len(answered) - 1 - int(np.argmax(gaps))     # answers after the outage
    print(f"outage {outage} samples, fallback {p1['fallback']}, stale {p1['stale']}, steps "
          f"{p1['steps']}, resumed {resumed}, last answered {answered[-1]} of {len(realtime)}")
    assert resumed >= 200
    assert answered[-1] >= len(realtime) - 50  # and control ran to the end of the run

    # -- the plant restart: controller and inverse reset, the run equals the offline loop --
    assert p2['steps'] == 300 and p2['fallback'] == 0
    assert len(lockstep) == 301
    for name, before in resets_before.items():  # exactly one reset each, for the restart
        assert int(diagnostics[name]['resets']) == before + 1, name
    _assert_matches_offline(term, lockstep, weights)

    # -- the SIGKILLed recorder: what was flushed reads back, recover_mcap makes it whole --
    with pytest.raises(RecordingError):
        read_summary(kill)
    flushed = _flushed_messages(kill)
    fixed = tmp_path / 'fixed.mcap'
    assert recover_main([str(kill), str(fixed)]) == 0
    with AnyReader([fixed]) as reader:
        counts = {}
        for conn in reader.connections:
            counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
        assert sum(1 for _ in reader.messages()) == sum(counts.values())
    print(f'SIGKILL: {flushed} messages indexed on disk, {sum(counts.values())} recovered, '
          f'{rec["written"]} in the finished file')
    assert flushed > 0 and sum(counts.values()) >= flushed
    # Flushed regularly: the whole realtime run (over a second before the kill) is in it.
    assert counts['/damper/state'] >= p1['published:/damper/state']


def _assert_matches_offline(path, stamps, weights_stem):
    from mr_damper_plant.damper import BoucWenDamper
    from mr_damper_plant.params import load_quarter_car
    from mr_damper_plant.roads import make_road
    from mr_suspension_control.laws.gains import tuned_defaults
    from mr_suspension_control.laws.registry import make_controller
    from mr_suspension_control.sim.closed_loop import simulate_closed_loop

    acc = {}
    for _topic, _type, _t, msg in iter_messages(path, ['/body/acceleration']):
        acc[wire.stamp_ns(msg.header.stamp)] = msg.accel.linear.z
    got = np.array([acc[s] for s in stamps])
    damper = BoucWenDamper()
    d = tuned_defaults()
    law = make_controller('fuzzy', damper, **{k: d.gain('fuzzy', k) for k in (
        'k_a', 'k_v', 'k_u', 'skyhook_damping_N_s_per_m')})
    # The plant ran at its own defaults (20 m/s, quarter_car.yaml's ratio, seed 0).
    offline = simulate_closed_loop(law, make_road('iso8608_C', 20.0, 0.3, 1e-3, 0),
                                   load_quarter_car(), damper, inverse=make_inverse(weights_stem))
    np.testing.assert_array_equal(got, offline.body_acceleration[0])
