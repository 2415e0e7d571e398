# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Every protection of the plant role holds for each of its three nodes (one suite, three runs).

Plant, full vehicle and bridge share :class:`mr_common.plant_role.PlantRole`; each case
here runs against all three in realtime, with a scripted peer that answers every sample
with 0.5 A, and (for the bridge) a fake slcan adapter sending sensor frames at 1 kHz:

* unreadable bytes on every command input: dropped and counted, the loop runs on;
* NaN, inf, negative and above-I_max currents: dropped and counted, never applied;
* a second publisher on a command topic: detected, every command refused, the fail-safe
  held (the bridge sends only fail-safe frames), ERROR, and accepted again once it left.
"""
import math
import threading
import time

from bridge_support import FakeAdapter
from mr_damper_bridge import codec as c
import pytest

rclpy = pytest.importorskip('rclpy')

KINDS = ('plant', 'full_vehicle', 'bridge')
_BASE = {'mode': 'realtime', 'settle_s': 0.0, 'start_timeout_s': 10.0,
         'diagnostics_period_s': 0.1}


class _Pump:
    """Send the fake adapter's sensor frames at about 1 kHz on a thread."""

    def __init__(self, fake: FakeAdapter) -> None:
        self.fake = fake
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            try:
                self.fake.write(self.fake.sensors())
            except OSError:
                return
            next_t += 1e-3
            time.sleep(max(0.0, next_t - time.monotonic()))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(2.0)


@pytest.fixture
def role(request):
    """Yield (node, corner prefixes, peer node, executor, fake adapter or None)."""
    from mr_common import topics as t
    from mr_common import wire
    from geometry_msgs.msg import Vector3Stamped
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.parameter import Parameter
    kind = request.param
    context = Context()
    rclpy.init(context=context)
    executor = SingleThreadedExecutor(context=context)
    fake = pump = node = None
    peer = rclpy.create_node('peer', context=context)
    try:
        params = dict(_BASE)
        if kind == 'plant':
            from mr_damper_plant.nodes.plant_node import PlantNode
            params['duration_s'] = 60.0
            node = PlantNode(context=context, parameter_overrides=[
                Parameter(k, value=v) for k, v in params.items()])
            prefixes = ['']
        elif kind == 'full_vehicle':
            from mr_damper_plant.full_vehicle import CORNERS
            from mr_damper_plant.nodes.full_vehicle_node import FullVehicleNode
            params['duration_s'] = 60.0
            node = FullVehicleNode(context=context, parameter_overrides=[
                Parameter(k, value=v) for k, v in params.items()])
            prefixes = [f'{corner}/' for corner in CORNERS]
        else:
            from mr_damper_bridge.bridge_node import BridgeNode
            fake = FakeAdapter()
            params.update(channel=fake.path, duration_s=0.0)
            node = BridgeNode(context=context, parameter_overrides=[
                Parameter(k, value=v) for k, v in params.items()])
            prefixes = ['']
        # The peer answers every sample of every corner with 0.5 A (raw bytes both ways).
        peer.answer_pubs = {}
        for prefix in prefixes:
            pub = peer.create_publisher(Vector3Stamped, prefix + t.CURRENT_COMMAND,
                                        t.control_qos())
            peer.answer_pubs[prefix] = pub

            def answer(data, pub=pub):
                stamp = wire.decode_vector3_stamped(data)[0]
                pub.publish(wire.encode_vector3_stamped(stamp, 0.5, math.nan, 0.0))

            peer.create_subscription(Vector3Stamped, prefix + t.DAMPER_STATE, answer,
                                     t.control_qos(), raw=True)
        executor.add_node(node)
        executor.add_node(peer)
        if fake is not None:
            from rclpy.lifecycle import TransitionCallbackReturn
            assert node.trigger_configure() == TransitionCallbackReturn.SUCCESS
            assert node.trigger_activate() == TransitionCallbackReturn.SUCCESS
            pump = _Pump(fake)
        assert spin(executor, 20.0, lambda: node.phase == 'running'
                    and node.corners[0].stats.steps > 100), node.report()
        yield kind, node, prefixes, peer, executor, fake
    finally:
        if pump is not None:
            pump.close()
        if node is not None:
            node.destroy_node()
        peer.destroy_node()
        executor.shutdown()
        rclpy.try_shutdown(context=context)
        if fake is not None:
            fake.close()


def spin(executor, seconds, until):
    """Spin until ``until()`` (returned) or ``seconds`` passed (a hang bound only)."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        executor.spin_once(timeout_sec=0.01)
        if until():
            return True
    return until()


def _commands_sent(fake):
    """Return the DamperCommand frames the bridge sent, decoded."""
    out = []
    for frame_id, data in list(fake.frames):
        checked = fake.codec.check(frame_id, data, c.FrameCounts(), {})
        if checked is not None and checked[0] == c.COMMAND:
            out.append(checked[1])
    return out


@pytest.mark.parametrize('role', KINDS, indirect=True)
def test_unreadable_bytes_on_every_command_input_are_dropped_and_counted(role):
    _kind, node, prefixes, peer, executor, _fake = role
    n = 5
    for prefix in prefixes:
        for _ in range(n):  # 40 bytes: a truncated Vector3Stamped (a header and 3 doubles)
            peer.answer_pubs[prefix].publish(b'\x00\x01\x00\x00' + bytes(36))
    want = n * len(prefixes)
    assert spin(executor, 10.0, lambda: node.malformed == want), node.malformed
    steps = node.corners[0].stats.steps
    assert spin(executor, 10.0, lambda: node.corners[0].stats.steps > steps + 100)
    assert node.phase == 'running' and node.report()['malformed'] == want


@pytest.mark.parametrize('role', KINDS, indirect=True)
def test_nan_and_out_of_range_currents_are_never_applied(role):
    from mr_common import wire
    kind, node, prefixes, peer, executor, fake = role
    before = [corner.stats.dropped for corner in node.corners]
    bad = (math.nan, math.inf, -math.inf, -0.3, 1e6)
    stamp = node._last_stamp
    for prefix in prefixes:
        for value in bad:
            peer.answer_pubs[prefix].publish(wire.encode_vector3_stamped(stamp, value, 0.0,
                                                                         0.0))
    assert spin(executor, 10.0, lambda: all(
        corner.stats.dropped - b == len(bad) for corner, b in zip(node.corners, before))), \
        [corner.stats.dropped for corner in node.corners]
    for corner in node.corners:
        assert math.isfinite(corner.hold.current) and 0.0 <= corner.hold.current <= 0.5
    if kind == 'bridge':
        currents = {cmd['CurrentCmd'] for cmd in _commands_sent(fake)}
        assert currents <= {0, 500}, currents  # fail-safe or the peer's 0.5 A, in mA
    assert node.phase == 'running'


@pytest.mark.parametrize('role', KINDS, indirect=True)
def test_a_second_command_publisher_is_refused_until_it_leaves(role):
    from mr_common import topics as t
    from mr_common import wire
    from geometry_msgs.msg import Vector3Stamped
    kind, node, prefixes, peer, executor, fake = role
    target = prefixes[-1]
    hijacker = rclpy.create_node('hijacker', context=node.context)
    pub = hijacker.create_publisher(Vector3Stamped, target + t.CURRENT_COMMAND,
                                    t.control_qos())
    executor.add_node(hijacker)
    sent_before = len(_commands_sent(fake)) if fake else 0
    try:
        assert spin(executor, 10.0, lambda: node.guard.hijacked), node.guard.report()
        corner = node.corners[-1]
        fallback = corner.stats.fallback
        for _ in range(50):
            pub.publish(wire.encode_vector3_stamped(node._last_stamp, 1.0, 0.0, 0.0))
            spin(executor, 0.005, lambda: False)
        assert spin(executor, 10.0, lambda: node.guard.refused >= 50
                    and corner.stats.fallback > fallback + 50), node.guard.report()
        assert corner.hold.blocked and node.report()['level'] == 'ERROR'
        assert 'hijacker' in node.guard.report()['extra_publishers']
        if fake is not None:  # the ECU got only fail-safe commands while hijacked
            during = _commands_sent(fake)[sent_before + 5:]
            assert during and all(cmd['Mode'] == c.MODE_FAILSAFE for cmd in during[-20:])
            assert all(cmd['CurrentCmd'] != 1000 for cmd in during)
    finally:
        executor.remove_node(hijacker)
        hijacker.destroy_node()
    assert spin(executor, 10.0, lambda: not node.guard.hijacked)
    answered = corner.stats.commands
    assert spin(executor, 10.0, lambda: corner.stats.commands > answered + 50
                and not corner.hold.blocked)
    assert node.guard.detections == 1
