# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The bridge node's lifecycle and faults, each with one clear outcome.

Configure errors (missing device, no adapter, unknown interface), garbage and
bad frames on the line, the ECU killed and restarted, the bridge killed (the
ECU's 20 ms watchdog). ROS traffic stays on this machine in the domain the
conftest set; every process started here is killed by process group.
"""
import re
import signal
import sys
import time

from bridge_support import ecu_command, FakeAdapter, kill, spin_for, start, wait_for
from mr_damper_bridge import codec as c
from mr_damper_bridge.slcan import frame_line
import pytest

rclpy = pytest.importorskip('rclpy')


@pytest.fixture
def ros():
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    nodes = []

    def make(**params):
        from mr_damper_bridge.bridge_node import BridgeNode
        from rclpy.parameter import Parameter
        base = {'min_subscribers': 0, 'settle_s': 0.0, 'duration_s': 0.0}
        base.update(params)
        node = BridgeNode(context=context, parameter_overrides=[
            Parameter(k, value=v) for k, v in base.items()])
        executor.add_node(node)
        nodes.append(node)
        return node

    yield make, executor, context
    for node in nodes:
        node._close_bus()
        node.destroy_node()
    executor.shutdown()
    rclpy.try_shutdown(context=context)


def _state(node) -> str:
    return node._state_machine.current_state[1]


@pytest.mark.parametrize('case', ['missing', 'not_an_adapter', 'dev_null', 'interface'])
def test_configure_errors_leave_the_node_unconfigured(ros, case):
    from rclpy.lifecycle import TransitionCallbackReturn
    make, _executor, _ = ros
    fake = FakeAdapter(answer=False) if case == 'not_an_adapter' else None
    try:
        channel = {'missing': '/dev/serial/by-id/no-such-adapter', 'dev_null': '/dev/null',
                   'not_an_adapter': fake.path if fake else '', 'interface': 'can0'}[case]
        node = make(channel=channel, interface='nosuchcan' if case == 'interface' else 'slcan')
        assert node.trigger_configure() == TransitionCallbackReturn.FAILURE
        assert _state(node) == 'unconfigured' and node.bus is None
        expected = {'missing': 'cannot open slcan channel', 'dev_null': 'cannot open slcan',
                    'not_an_adapter': 'is not an slcan CAN adapter',
                    'interface': 'unknown CAN interface'}[case]
        assert expected in node.configure_error, node.configure_error
        assert '\n' not in node.configure_error
    finally:
        if fake:
            fake.close()


def test_bad_frames_and_garbage_are_dropped_and_counted(ros):
    from rclpy.lifecycle import TransitionCallbackReturn
    make, executor, _ = ros
    fake = FakeAdapter()
    try:
        node = make(channel=fake.path, mode='realtime')
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
        assert _state(node) == 'active'
        assert spin_for(executor, 2.0, lambda: node.phase == 'running')
        published = node.corners[0].pubs['body/velocity']

        def feed(line: bytes) -> None:
            fake.write(line)
            spin_for(executor, 0.03)

        for _ in range(5):
            feed(fake.sensors())
        assert spin_for(executor, 2.0, lambda: published.count == 5)
        feed(b'\xff\xfe\x00garbage\r')               # not ASCII
        feed(b't13\r')                                # a line python-can cannot parse
        feed(fake.sensors()[:9] + b'\r')              # truncated: dlc 8, two bytes
        bad = bytearray(fake.codec.encode(c.SENSORS, {'BodyAccel': 2050, 'WheelAccel': 2040,
                                                      'Stroke': 2048}, 7))
        bad[4] ^= 0x10
        feed(frame_line(0x130, bytes(bad)))           # wrong CRC
        fake.counter = 7
        line = fake.sensors()
        feed(line)                                    # counter 7 after 4: skipped
        feed(line)                                    # the same again: repeated
        feed(fake.sensors({'BodyAccel': 4095}))       # a saturated converter
        feed(frame_line(0x7FF, bytes(8)))             # nobody's id
        for _ in range(3):
            feed(fake.sensors())
        assert spin_for(executor, 2.0, lambda: node.counts.accepted == 8)
        r = node.bridge_report()
        assert (r['crc_errors'], r['counter_errors'], r['out_of_range'], r['unknown_id'],
                r['bad_length'], r['garbage']) == (1, 2, 1, 1, 1, 2), r
        assert r['dropped'] == 8
        assert published.count == 8                   # one sample per accepted frame
        assert node.report()['bridge.crc_errors'] == 1
        # No controller: each step the bridge kept the ECU's watchdog fed with fail-safe.
        commands = [fake.codec.check(i, d, c.FrameCounts(), {}) for i, d in fake.frames]
        assert commands and all(x and x[1]['Mode'] == c.MODE_FAILSAFE for x in commands)
        assert node.trigger_deactivate() == TransitionCallbackReturn.SUCCESS
        assert node.trigger_cleanup() == TransitionCallbackReturn.SUCCESS
        assert _state(node) == 'unconfigured' and node.bus is None
    finally:
        fake.close()


def test_ecu_killed_gives_error_and_a_restarted_ecu_resynchronises(ros, tmp_path):
    from rclpy.lifecycle import TransitionCallbackReturn
    make, executor, _ = ros
    link = tmp_path / 'ecu'
    ecu = start(ecu_command(link), tmp_path / 'ecu1.log')
    try:
        wait_for(link)
        node = make(channel=str(link), mode='realtime', reconnect_period_s=0.1)
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        node.trigger_activate()
        assert spin_for(executor, 5.0, lambda: node.counts.accepted > 300 and node._level == 0)
        kill(ecu)
        assert spin_for(executor, 3.0, lambda: node.ecu_silent and node._level == 2)
        assert node.bus_errors >= 1
        before = node.counts.accepted
        ecu = start(ecu_command(link), tmp_path / 'ecu2.log')
        assert spin_for(executor, 10.0, lambda: not node.ecu_silent and node.reconnects >= 1
                        and node.counts.accepted > before + 300), node.bridge_report()
        assert node._level == 0
        assert node.counts.counter_skipped <= 2       # the new ECU's counters: resynchronised
    finally:
        kill(ecu)


def test_bridge_killed_the_ecu_falls_back_within_its_watchdog(tmp_path):
    """The bridge runs as its own process, driven by lifecycle_drive; a node here answers."""
    import can
    from mr_common import topics as t
    from mr_common import wire
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from geometry_msgs.msg import Vector3Stamped
    link = tmp_path / 'ecu'
    procs = [start(ecu_command(link, '--failsafe-current', '0.0'), tmp_path / 'ecu.log')]
    context = Context()
    rclpy.init(context=context)
    node = rclpy.create_node('answer', context=context)
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)
    try:
        wait_for(link)
        # A name of its own: the in-process bridge_node of the test before may still be in
        # the graph, and its lifecycle services would answer instead.
        procs.append(start([sys.executable, '-m', 'mr_damper_bridge.bridge_node', '--ros-args',
                            '-r', '__node:=bridge_process',
                            '-p', f'channel:={link}', '-p', 'duration_s:=0.0',
                            '-p', 'settle_s:=0.1'], tmp_path / 'bridge.log'))
        pub = node.create_publisher(Vector3Stamped, t.CURRENT_COMMAND, t.control_qos())
        answered = []

        def on_state(data):
            stamp = wire.decode_vector3_stamped(data)[0]
            pub.publish(wire.encode_vector3_stamped(stamp, 0.8, float('nan'), 0.0))
            answered.append(stamp)

        node.create_subscription(Vector3Stamped, t.DAMPER_STATE, on_state, t.control_qos(),
                                 raw=True)
        drive = start([sys.executable, '-m', 'mr_damper_bridge.lifecycle_drive', '/bridge_process',
                       # a fresh machine compiles the bridge's kernels during configure
                       'configure', 'activate', '--timeout', '90'], tmp_path / 'drive.log')
        assert spin_for(executor, 120.0, lambda: len(answered) > 500), \
            (tmp_path / 'bridge.log').read_text() + (tmp_path / 'drive.log').read_text()
        assert drive.wait(5) == 0
        kill(procs[1])                                # the bridge, SIGKILL: no goodbye
        time.sleep(0.3)
        bus = can.Bus(interface='slcan', channel=str(link), sleep_after_open=0.0)
        try:
            deadline, status = time.monotonic() + 1.0, []
            codec = c.CanCodec()
            while time.monotonic() < deadline:
                msg = bus.recv(0.05)
                if msg is not None and msg.arbitration_id == codec.ids[c.STATUS]:
                    status.append(codec.messages[c.STATUS].decode(bytes(msg.data)))
        finally:
            bus.shutdown()
        assert status and status[-1]['FaultCmdTimeout'] == 1 and status[-1]['CoilCurrent'] == 0
        kill(procs[0], signal.SIGINT)
        log = (tmp_path / 'ecu.log').read_text()
        found = re.findall(r'watchdog: no valid command for ([0-9.]+) ms', log)
        assert found, log
        # The expiry after commands flowed: at the first 1 ms tick past 20 ms (21 ms or less
        # on a quiet machine); 10 ms of slack for a process descheduled on a loaded one.
        assert 20.0 < float(found[-1]) <= 30.0, log
    finally:
        for proc in procs:
            kill(proc)
        node.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)


def test_virtual_ecu_checks_its_realtime_options(tmp_path):
    import subprocess
    bad = subprocess.run([sys.executable, '-m', 'mr_damper_bridge.virtual_ecu',
                          '--realtime-priority', '99', '--link', str(tmp_path / 'ecu')],
                         capture_output=True, text=True, timeout=60)
    assert bad.returncode == 2
    lines = bad.stderr.strip().splitlines()
    assert len(lines) == 1 and "option 'realtime_priority'" in lines[0] and '98' in lines[0]
    assert not (tmp_path / 'ecu').exists()
    # Allowed values: applied, or one warning each where the OS refuses; the ECU runs on.
    link = tmp_path / 'ecu_rt'
    proc = subprocess.Popen([sys.executable, '-m', 'mr_damper_bridge.virtual_ecu',
                             '--duration', '1', '--realtime-priority', '10', '--lock-memory',
                             '--link', str(link)], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        wait_for(link)
        assert proc.poll() is None
    finally:
        kill(proc, signal.SIGTERM)
    err = proc.stderr.read()
    assert all('warning' in line for line in err.splitlines() if 'realtime' in line
               or 'lock_memory' in line), err


def test_diagnostics_name_the_ecu_channel_and_say_how_long_it_is_silent(ros, tmp_path):
    """A /diagnostics subscriber sees the device, the loop's cause, then 'ECU silent N ms'."""
    import os
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Vector3Stamped
    from mr_common import diagnostics as diag
    from mr_common import topics as t
    from mr_common import wire
    from rclpy.lifecycle import TransitionCallbackReturn
    make, executor, context = ros
    link = tmp_path / 'ecu'
    ecu = start(ecu_command(link), tmp_path / 'ecu.log')
    listener = rclpy.create_node('diagnostics_listener', context=context)
    executor.add_node(listener)
    seen = []
    listener.create_subscription(
        DiagnosticArray, diag.DIAGNOSTICS_TOPIC,
        lambda msg: seen.extend(s for s in msg.status if diag.status_values(s).get(
            diag.NODE_KEY, '').endswith('/bridge_node')), 100)
    pub = listener.create_publisher(Vector3Stamped, t.CURRENT_COMMAND, t.control_qos())

    def answer(data):  # a controller: every sample answered at 0.5 A
        pub.publish(wire.encode_vector3_stamped(wire.decode_vector3_stamped(data)[0], 0.5,
                                                float('nan'), 0.0))

    listener.create_subscription(Vector3Stamped, t.DAMPER_STATE, answer, t.control_qos(),
                                 raw=True)
    try:
        wait_for(link)
        node = make(channel=str(link), mode='realtime', diagnostics_period_s=0.2)
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        node.trigger_activate()
        loop_cause = re.compile(r'[0-9.]+ % stale commands in the last [0-9.]+ s')
        assert spin_for(executor, 30.0, lambda: node.stats.commands > 300 and any(
            loop_cause.fullmatch(s.message) for s in seen)), [s.message for s in seen]
        running = seen[-1]
        assert running.hardware_id == f'slcan:{link}', running.hardware_id
        assert running.name == 'mrsus/graph/plant'
        os.killpg(ecu.pid, signal.SIGSTOP)  # the ECU goes silent (its line stays open)
        try:
            assert spin_for(executor, 5.0, lambda: sum(
                s.message.startswith('ECU silent') for s in seen) >= 3), \
                [s.message for s in seen]
        finally:
            os.killpg(ecu.pid, signal.SIGCONT)
        silent = [s for s in seen if s.message.startswith('ECU silent')]
        timeout_ms = node.params['ecu_timeout_ms']
        for status in silent:
            found = re.fullmatch(r'ECU silent (\d+) ms; (.+)', status.message)
            assert found and int(found.group(1)) >= timeout_ms, status.message
            assert diag.level_of(status) == 2 and status.hardware_id == f'slcan:{link}'
            values = diag.status_values(status)
            assert values['bridge.ecu_silent'] == 'true'
            # Rounded to the microsecond, with the unit in the key.
            assert float(values['bridge.ecu_silent_ms']) >= timeout_ms
            assert len(values['bridge.ecu_silent_ms'].partition('.')[2]) <= 3
        # The silence grows from report to report.
        lengths = [int(re.match(r'ECU silent (\d+)', s.message).group(1)) for s in silent]
        assert lengths[-1] > lengths[0], lengths
        assert spin_for(executor, 10.0, lambda: not node.ecu_silent and seen
                        and not seen[-1].message.startswith('ECU silent')), \
            [s.message for s in seen[-5:]]
    finally:
        kill(ecu)
        listener.destroy_node()


def test_the_ecu_command_timeout_is_no_fault_before_the_loop_has_commanded_it(ros):
    """
    Report the ECU's command timeout as no fault until the loop has commanded it.

    Before the first command an ECU's command watchdog has expired by design: level OK;
    once the loop has run past ecu_timeout_ms or the ECU had a command, it is an ERROR.
    """
    from mr_common import loop_timing
    from mr_common.plant_role import Phase
    make, _executor, _ = ros
    node = make(channel='/dev/null', ecu_timeout_ms=100.0)
    node.ecu_fault_bits = ('FaultCmdTimeout',)
    node.phase = Phase.IDLE
    level, text = node._status_extra()
    assert level == loop_timing.OK and 'waiting for its first command' in text
    node.phase = Phase.RUNNING
    node._running_ns = time.monotonic_ns()  # the loop has just started
    assert not node._ecu_faulty()
    node._running_ns = time.monotonic_ns() - int(0.2e9)  # 200 ms without a command: a fault
    assert node._status_extra() == (loop_timing.ERROR, 'ECU fault FaultCmdTimeout')
    node._running_ns = time.monotonic_ns()
    node._ecu_commanded = True  # it had commands and lost them: a fault at once
    assert node._ecu_faulty()
    node.phase = Phase.IDLE
    node.ecu_fault_bits = ('FaultOpenCoil',)  # any other fault is one in every phase
    assert node._status_extra()[0] == loop_timing.ERROR


def test_the_ecu_quiet_is_an_error_in_the_loop_and_a_warning_before_it():
    """The rule of ecu_watch, on given times: running 100 ms, before the loop 100/2000 ms."""
    from mr_common.loop_timing import ERROR, OK, WARN
    from mr_damper_bridge.ecu_watch import EcuWatch
    ms = 1_000_000
    watch = EcuWatch(100 * ms, 2000 * ms, lockstep=False, now_ns=0)
    watch.status_ns = 10 * ms                          # before the loop: status frames
    assert watch.level(110 * ms, running=False) == (OK, 100 * ms)
    assert watch.level(197 * ms, running=False) == (WARN, 187 * ms)
    assert watch.level(2011 * ms, running=False) == (ERROR, 2001 * ms)
    watch.sensor_ns = 500 * ms                          # the loop: sensor frames
    assert watch.level(600 * ms, running=True) == (OK, 100 * ms)
    assert watch.level(601 * ms, running=True) == (ERROR, 101 * ms)
    lockstep = EcuWatch(100 * ms, 2000 * ms, lockstep=True, now_ns=0)
    assert lockstep.level(5000 * ms, running=True) == (OK, 0)  # no sample owed
    lockstep.command_ns = 4000 * ms
    assert lockstep.level(4101 * ms, running=True) == (ERROR, 101 * ms)
    assert EcuWatch(100 * ms, 1 * ms, False, 0).idle_timeout_ns == 100 * ms  # never below


def test_an_ecu_quiet_before_the_loop_is_a_warning_then_an_error(ros, tmp_path):
    """
    SIGSTOP the ECU while the bridge waits for its peers: WARN with the cause, then ERROR.

    The loop has not commanded the ECU, so a gap in its frames is a WARN (the worst level
    of the run stays WARN) until ecu_idle_timeout_ms; then ERROR; back to OK once it speaks.
    """
    import os
    from mr_common import loop_timing
    from mr_common.plant_role import Phase
    from rclpy.lifecycle import TransitionCallbackReturn
    make, executor, _ = ros
    link = tmp_path / 'ecu'
    ecu = start(ecu_command(link), tmp_path / 'ecu.log')
    try:
        wait_for(link)
        node = make(channel=str(link), mode='realtime', min_subscribers=1,
                    start_timeout_s=120.0, ecu_idle_timeout_ms=1500.0,
                    diagnostics_period_s=0.1)
        assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
        node.trigger_activate()
        assert spin_for(executor, 20.0, lambda: node.counts.accepted > 100)
        assert node.phase is Phase.WAITING
        os.killpg(ecu.pid, signal.SIGSTOP)  # the ECU goes quiet (its line stays open)
        try:
            assert spin_for(executor, 5.0, lambda: node._level == loop_timing.WARN)
            level, text = node._status_extra()
            assert level == loop_timing.WARN and not node.ecu_silent, text
            found = re.fullmatch(r'ECU quiet (\d+) ms before the loop: nothing depends on '
                                 r'its frames yet \(ERROR from 1500 ms\)', text)
            assert found and 100 <= int(found.group(1)) <= 1500, text
            spin_for(executor, 0.3)  # a diagnostics period: the WARN is published
            assert node.report()['worst_level'] == 'WARN'
            assert spin_for(executor, 5.0, lambda: node._level == loop_timing.ERROR)
            level, text = node._status_extra()
            found = re.fullmatch(r'ECU silent (\d+) ms before the loop', text)
            assert level == loop_timing.ERROR and node.ecu_silent and found, text
            assert int(found.group(1)) >= 1500
        finally:
            os.killpg(ecu.pid, signal.SIGCONT)
        assert spin_for(executor, 10.0, lambda: node._level == loop_timing.OK)
        assert node.phase is Phase.WAITING and not node.ecu_silent
    finally:
        kill(ecu)
