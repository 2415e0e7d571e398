# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The bridge node: a damper ECU and its sensors on a CAN bus, in place of the plant node.

``ros2 run mr_damper_bridge bridge_node --ros-args -p interface:=slcan -p channel:=/dev/ttyACM0``

A **lifecycle (managed) node** (``rclpy.lifecycle``), driven through its
``change_state`` service (``lifecycle_drive``, ``run_graph --plant bridge``,
or ``ros2 lifecycle set`` on a full ROS install):

configure
    Opens the bus with python-can (any interface and channel from the
    parameters: ``slcan`` + ``/dev/ttyACM0``, ``socketcan`` + ``can0``, ...;
    an slcan adapter must answer the version request), loads the DBC and
    builds the estimator. A missing device, a device that is not a CAN
    adapter or an unknown interface: one error line, the node stays
    unconfigured.
activate
    Starts the loop once the controller (and inverse, recorder) are matched:
    every valid sensor frame is estimated (:mod:`.estimator`) and published
    on exactly the plant's contract topics (``body/velocity``,
    ``damper/state``, ``body/acceleration``, ``wheel/dynamic_load``), and the
    raw values on ``sensors/*``; each ``damper/current_command`` goes to the
    ECU as a DamperCommand frame. Timing is :mod:`mr_common.loop_timing`'s:
    realtime (:class:`RealtimeHold`, the ECU's frames are the ticks) or
    lockstep (:class:`LockstepGate`: resend, then a fail-safe command).
deactivate
    Sends the fail-safe command and stops publishing.
cleanup / shutdown
    Closes the bus.

Frames with a wrong CRC, a repeated or skipped counter, a wrong length, an
unknown id, out-of-range counts, or garbage on the line are dropped and
counted; a lost device is reopened every ``reconnect_period_s``.
Diagnostics (``role`` = ``plant``) carry the loop statistics of the plant
node plus the bus counters and the ECU's faults; the level is ERROR while
the ECU is silent (no sensor frame for ``ecu_timeout_ms``) or reports a fault.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
import sys
import threading
import time
from typing import Any

from geometry_msgs.msg import PointStamped, Vector3Stamped
from mr_common import diagnostics as diag
from mr_common import loop_timing
from mr_common import params as cp
from mr_common import topics as t
from mr_common import transport
from mr_common import wire
from mr_common.clocks import now_ns_reader
from mr_common.publishing import (awaited_publishers, diagnostics_publisher, lacking_note,
                                  lacking_subscribers, WAIT_FOR_SUBSCRIBERS)
from mr_common.runner import REALTIME_PARAMS, realtime_report, run_node
from mr_common.transport import CountingPublisher
from rclpy.clock import Clock, ClockType
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg

from .codec import COMMAND, FAULT_BITS, MODE_FAILSAFE, MODE_NORMAL, SENSORS, STATUS

__all__ = ['BridgeNode', 'BRIDGE_PARAMS', 'main', 'open_bus']

MODES = ('realtime', 'lockstep')

BRIDGE_PARAMS = (
    cp.Param('interface', 'slcan', 'python-can interface (slcan, socketcan, pcan, kvaser, ...)'),
    cp.Param('channel', '', 'python-can channel: a device path or pyserial URL for slcan, an '
             'interface name for socketcan'),
    cp.Param('bitrate', 500000, 'CAN bitrate (bit/s); 0 = leave the adapter as it is',
             range=(0, 1000000)),
    cp.Param('slcan_sleep_after_open_s', 0.0, 'slcan: wait after opening the serial port (s); '
             'some adapters need 2 s', range=(0.0, 10.0)),
    cp.Param('dbc_file', '', "CAN database ('' = the shipped mr_damper.dbc)"),
    cp.Param('mode', 'realtime', 'realtime: the ECU clocks the loop; lockstep: the ECU steps on '
             'each answer (deterministic)', choices=MODES),
    cp.Param('loop_rate_hz', 1000.0, "the ECU's sample rate (Hz)", range=(10.0, 5000.0)),
    cp.Param('duration_s', 10.0, 'samples to run (s); 0 = until stopped', range=(0.0, 86400.0)),
    cp.Param('command_timeout_ms', 20.0, 'realtime: no valid command this long -> fail-safe '
             'command (ms)', range=(0.1, 60000.0)),
    cp.Param('lockstep_timeout_ms', 2000.0, 'lockstep: wait this long for an answer, then the '
             'fail-safe command (resend at half)', range=(1.0, 600000.0)),
    cp.Param('failsafe_current_A', 0.0, 'current of the fail-safe command (A)',
             range=(0.0, 100.0)),
    cp.Param('ecu_timeout_ms', 100.0, 'no sensor frame this long: the ECU is silent (ERROR)',
             range=(1.0, 60000.0)),
    cp.Param('reconnect_period_s', 0.5, 'reopen a lost device this often (s)',
             range=(0.01, 60.0)),
    cp.Param('road', 'iso8608_C', "road class the estimator assumes ('iso8608_A'..'H')"),
    cp.Param('speed_m_per_s', 20.0, 'vehicle speed the estimator assumes (m/s)',
             range=(0.1, 100.0)),
    cp.Param('damper_yaml', '', "damper model of the estimator ('' = the shipped one)"),
    cp.Param('quarter_car_yaml', '', "vehicle of the estimator ('' = the shipped one)"),
    cp.Param('installation_ratio', 0.0, '0 = the value of quarter_car_yaml', range=(0.0, 5.0)),
    cp.Param('min_subscribers', 1, 'subscribers of damper/state to wait for', range=(0, 1000)),
    WAIT_FOR_SUBSCRIBERS,
    cp.Param('start_timeout_s', 30.0, 'how long to wait for them (s)', range=(0.0, 3600.0)),
    cp.Param('settle_s', 0.2, 'extra wait after the peers are matched (s)', range=(0.0, 60.0)),
    cp.Param('diagnostics_period_s', 1.0, 'period of the diagnostics report (s)',
             range=(0.05, 3600.0)),
    cp.Param('stats_file', '', "write the final report as JSON here ('' = no)"),
    cp.OVERWRITE,
) + REALTIME_PARAMS

_IDLE, _WAITING, _RUNNING, _DONE = 'idle', 'waiting', 'running', 'done'
_SUPERVISOR_PERIOD_S = 0.01
#: The bus reader and the executor share the GIL; Python's default 5 ms switch interval let
#: one wait up to 5 ms for the other (a sensor frame or a command that late is stale).
SWITCH_INTERVAL_S = 2e-4


def _one_line(exc: BaseException) -> str:
    return ' '.join(str(exc).split()) or type(exc).__name__


def open_bus(interface: str, channel: str, bitrate: int = 0, sleep_after_open_s: float = 0.0,
             handshake_s: float = 1.0) -> Any:
    """
    Open a python-can bus, or raise ValueError with one line saying why not.

    An slcan channel must answer the version request (``V``) within
    ``handshake_s``: a path that exists but is no CAN adapter is refused.
    """
    import can
    if interface not in can.VALID_INTERFACES:
        raise ValueError(f'unknown CAN interface {interface!r}: one of '
                         f"{', '.join(sorted(can.VALID_INTERFACES))}")
    if not channel:
        raise ValueError(f'no channel given for interface {interface!r} (parameter channel)')
    kwargs: dict[str, Any] = {'interface': interface, 'channel': channel}
    if bitrate:
        kwargs['bitrate'] = bitrate
    if interface == 'slcan':
        kwargs['sleep_after_open'] = sleep_after_open_s
    try:
        if interface == 'slcan':  # python-can's slcan bus with a chunked reader (slcan_host)
            from .slcan_host import BulkSlcanBus
            bus = BulkSlcanBus(**{k: v for k, v in kwargs.items() if k != 'interface'})
        else:
            bus = can.Bus(**kwargs)
    except Exception as exc:  # noqa: BLE001 - python-can raises many kinds; one line for all
        raise ValueError(f'cannot open {interface} channel {channel!r}: {_one_line(exc)}'
                         ) from None
    if interface == 'slcan':
        try:
            version = bus.get_version(handshake_s)
        except Exception as exc:  # noqa: BLE001 - the line is not an adapter
            version = (None, None)
            why = _one_line(exc)
        else:
            why = f'no answer to the version request within {handshake_s:g} s'
        if version[0] is None:
            try:
                bus.shutdown()
            except Exception:  # noqa: BLE001 - closing a port that is not an adapter
                pass
            raise ValueError(f'{channel!r} is not an slcan CAN adapter: {why}')
    return bus


class BridgeNode(LifecycleNode):
    """The bridge as a lifecycle node; parameters: :data:`BRIDGE_PARAMS`."""

    def __init__(self, node_name: str = 'bridge_node', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        p = cp.declare_parameters(self, BRIDGE_PARAMS)
        cp.check_unknown_parameters(self)
        if p['stats_file']:  # refused before any work, not after the run
            cp.output_file('stats_file', p['stats_file'], p['overwrite'])
        self.params = p
        self.lockstep = p['mode'] == 'lockstep'
        rate = p['loop_rate_hz']
        self.dt_s = 1.0 / rate
        self.dt_ns = int(round(1e9 / rate))
        self.n_steps = int(round(p['duration_s'] * rate)) if p['duration_s'] > 0 else -1
        self.bus: Any = None
        self.codec: Any = None
        self.estimator: Any = None
        self.configure_error = ''
        self._lock = threading.RLock()
        self._reader: threading.Thread | None = None
        self._reader_stop = threading.Event()
        self._reset_counters()
        self.stats = loop_timing.LoopStats(max(self.n_steps, 0) + 1 if self.n_steps > 0
                                           else 100000)
        failsafe = p['failsafe_current_A']
        self._clock_ns = now_ns_reader(self.get_clock())  # the stamps' clock
        self.hold = loop_timing.RealtimeHold(self.stats, int(p['command_timeout_ms'] * 1e6),
                                             failsafe)
        self.gate = loop_timing.LockstepGate(self.stats, int(p['lockstep_timeout_ms'] * 1e6),
                                             failsafe)
        # -- entities, all created before spinning --
        self._pubs = {name: CountingPublisher(self, t.TOPIC_BY_NAME[name].msg_type, name)
                      for name in t.PLANT_TOPICS}
        self._pub_sensors = {name: CountingPublisher(self, t.TOPIC_BY_NAME[name].msg_type, name)
                             for name in (t.SENSOR_BODY_ACCELERATION,
                                          t.SENSOR_WHEEL_ACCELERATION, t.SENSOR_STROKE)}
        # Lockstep only: a /clock publisher that never publishes would keep a recorder
        # composed beside the bridge waiting for its first message.
        self._pub_clock = CountingPublisher(self, ClockMsg, t.CLOCK) if self.lockstep else None
        self._pub_diag = diagnostics_publisher(self)
        self._awaited = awaited_publishers(
            self, (*self._pubs.values(), *self._pub_sensors.values(), *self._clock_pubs()),
            p['wait_for_subscribers'])
        self.raw_codec = wire.raw_codec_ok()
        # Seven messages a sample: raw senders (half the cost of publish(); bytes only). The
        # reader thread sends; destroy_node stops it before the publishers go.
        send = (lambda pub: pub.raw_sender()) if self.raw_codec else (lambda pub: pub.publish)
        self._send_plant = tuple(send(self._pubs[name]) for name in t.PLANT_TOPICS)
        self._send_sensors = tuple(send(pub) for pub in self._pub_sensors.values())
        self._sub = transport.create_subscription(self, Vector3Stamped, t.CURRENT_COMMAND,
                                                  self._on_command, t.control_qos())
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._supervisor = self.create_timer(_SUPERVISOR_PERIOD_S, self._supervise, clock=steady)
        self._diag_timer = self.create_timer(p['diagnostics_period_s'],
                                             self._publish_diagnostics, clock=steady)
        self._refusals = diag.Refusals(self.get_logger())
        self.phase = _IDLE
        self.lifecycle_state = 'unconfigured'
        self.done = Future()
        self.exit_code = 0
        self.interrupted = False
        self._finished = False
        self.get_logger().info(f"{p['mode']} at {rate:g} Hz; unconfigured (interface "
                               f"{p['interface']}, channel {p['channel']!r})")

    def _reset_counters(self) -> None:
        from .codec import FrameCounts
        self.counts = FrameCounts()
        self.counters: dict = {}
        self.frames_tx = 0
        self.tx_counter = 0
        self.bus_errors = 0
        self.garbage = 0
        self.reconnects = 0
        self.ecu_faults = 0          # fault onsets reported by the ECU
        self.ecu_fault_bits: tuple[str, ...] = ()
        self.ecu_coil_current_A = math.nan
        self.ecu_mode = -1
        self.last_sensor_ns: int | None = None
        self.ecu_silent = False
        self.k = 0
        self._last_stamp = -1
        self._m_vel: Any = None
        self._m_state: Any = None
        self.applied_A = self.params['failsafe_current_A']
        self._created_ns = time.monotonic_ns()
        self._matched_ns: int | None = None
        self._level = 0

    # -- lifecycle -------------------------------------------------------------------------
    def on_configure(self, state: Any) -> TransitionCallbackReturn:
        p = self.params
        try:
            from mr_damper_plant.damper import BoucWenDamper
            from mr_damper_plant.params import load_damper, load_quarter_car, ParameterError
            from mr_damper_plant.roads import iso8608_gd_n0

            from .codec import CanCodec
            from .offline import make_estimator
            try:
                damper_file = cp.existing_file('damper_yaml', p['damper_yaml'])
                damper = BoucWenDamper(load_damper(damper_file))
                overrides = ({'installation_ratio': p['installation_ratio']}
                             if p['installation_ratio'] > 0 else {})
                car = load_quarter_car(cp.existing_file('quarter_car_yaml',
                                                        p['quarter_car_yaml']), **overrides)
            except ParameterError as exc:
                raise ValueError(_one_line(exc)) from None
            road = p['road']
            if not (road.startswith('iso8608_') and len(road) == 9):
                raise ValueError(f"parameter 'road' = {road!r}: the estimator needs an ISO 8608 "
                                 "class, 'iso8608_A'..'iso8608_H'")
            self.codec = CanCodec(p['dbc_file'] or None)
            self.current_max_A = damper.current_max_A
            self.installation_ratio = car.installation_ratio
            self.estimator = make_estimator(car, damper, self.dt_s, iso8608_gd_n0(road[-1]),
                                            p['speed_m_per_s'])
            # Load the compiled Bouc-Wen step now, not in the first frame (about 1 s).
            self.estimator.update(0.0, 0.0, 0.0, 0.0)
            self.bus = open_bus(p['interface'], p['channel'], p['bitrate'],
                                p['slcan_sleep_after_open_s'])
        except (ValueError, OSError) as exc:
            self.configure_error = _one_line(exc)
            self.get_logger().error(f'configure failed: {self.configure_error}')
            return TransitionCallbackReturn.FAILURE
        self.configure_error = ''
        with self._lock:
            self._reset_counters()
            self.estimator.reset()
        self._reader_stop.clear()
        self._reader = threading.Thread(target=self._read_loop, name='can_reader', daemon=True)
        self._reader.start()
        self.lifecycle_state = 'inactive'
        self.get_logger().info(f"configured: {p['interface']} {p['channel']}, DBC "
                               f'{self.codec.path}')
        return TransitionCallbackReturn.SUCCESS

    def on_activate(self, state: Any) -> TransitionCallbackReturn:
        with self._lock:
            if self.phase in (_IDLE,):
                self.phase = _WAITING
                self._created_ns = time.monotonic_ns()
            self.lifecycle_state = 'active'
        self.get_logger().info(f"active; waiting for {self.params['min_subscribers']} "
                               'subscriber(s)')
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: Any) -> TransitionCallbackReturn:
        with self._lock:
            self._send_command(self.params['failsafe_current_A'], failsafe=True)
            if self.phase in (_WAITING, _RUNNING):
                self.phase = _IDLE
            self.lifecycle_state = 'inactive'
        self.get_logger().info('deactivated: fail-safe command sent')
        return TransitionCallbackReturn.SUCCESS

    def on_cleanup(self, state: Any) -> TransitionCallbackReturn:
        self._close_bus()
        self.lifecycle_state = 'unconfigured'
        return TransitionCallbackReturn.SUCCESS

    def on_shutdown(self, state: Any) -> TransitionCallbackReturn:
        with self._lock:
            self._send_command(self.params['failsafe_current_A'], failsafe=True)
        self._close_bus()
        self.lifecycle_state = 'finalized'
        return TransitionCallbackReturn.SUCCESS

    def destroy_node(self) -> None:
        self._close_bus()  # the reader thread publishes: it ends before the publishers
        super().destroy_node()

    def _close_bus(self) -> None:
        self._reader_stop.set()
        if self._reader is not None and self._reader is not threading.current_thread():
            self._reader.join(2.0)
            if self._reader.is_alive():  # it publishes: say so before the publishers go
                self.get_logger().error('the bus reader did not stop within 2 s')
        self._reader = None
        with self._lock:
            bus, self.bus = self.bus, None
        if bus is not None:
            try:
                bus.shutdown()
            except Exception:  # noqa: BLE001 - the device may be gone already
                pass

    # -- the bus ---------------------------------------------------------------------------
    def _read_loop(self) -> None:
        import can
        p = self.params
        next_try = 0.0
        while not self._reader_stop.is_set():
            bus = self.bus
            if bus is None:
                now = time.monotonic()
                if now < next_try:
                    self._reader_stop.wait(min(0.05, next_try - now))
                    continue
                next_try = now + p['reconnect_period_s']
                try:
                    bus = open_bus(p['interface'], p['channel'], p['bitrate'],
                                   p['slcan_sleep_after_open_s'], handshake_s=0.3)
                except ValueError:
                    continue
                with self._lock:
                    self.bus = bus
                    self.reconnects += 1
                    self.counters.clear()  # resynchronise on the new sender's counters
                self.get_logger().warning(f"reopened {p['channel']}")
                continue
            try:
                msg = bus.recv(0.05)
            except (ValueError, IndexError, UnicodeDecodeError) as exc:
                with self._lock:
                    self.garbage += 1  # an slcan line python-can cannot parse
                self._refusals.refuse('bus (garbage)', f'dropped a line that is no CAN frame '
                                      f'({_one_line(exc)})')
                continue
            except (can.CanError, OSError) as exc:
                if isinstance(exc.__cause__, UnicodeDecodeError) and hasattr(bus, '_buffer'):
                    # python-can 4.6.1's slcan reader keeps an undecodable byte in its line
                    # buffer and fails on every later read; drop the line and go on.
                    bus._buffer.clear()
                    with self._lock:
                        self.garbage += 1
                    self._refusals.refuse('bus (garbage)', 'dropped a line with non-ASCII '
                                          'bytes')
                    continue
                with self._lock:
                    self.bus_errors += 1
                    self.bus = None
                self.get_logger().error(f'bus error: {_one_line(exc)}; reopening every '
                                        f"{p['reconnect_period_s']:g} s")
                try:
                    bus.shutdown()
                except Exception:  # noqa: BLE001 - the device is gone
                    pass
                continue
            if msg is None or msg.is_error_frame or msg.is_remote_frame:
                continue
            with self._lock:
                self._on_frame(msg.arbitration_id, bytes(msg.data))

    def _send_command(self, current: float, failsafe: bool = False) -> None:
        """Send a DamperCommand with ``current`` (A) in integer mA; caller holds the lock."""
        from .codec import current_to_mA
        bus = self.bus
        if bus is None or self.codec is None:
            return
        import can
        milli = current_to_mA(min(max(current, 0.0), self.current_max_A))
        data = self.codec.encode(COMMAND, {'Mode': MODE_FAILSAFE if failsafe else MODE_NORMAL,
                                           'CurrentCmd': milli}, self.tx_counter)
        self.tx_counter = (self.tx_counter + 1) & 0x0F
        try:
            bus.send(can.Message(arbitration_id=self.codec.ids[COMMAND], data=data,
                                 is_extended_id=False))
        except Exception as exc:  # noqa: BLE001 - count it; the reader reopens a lost device
            self.bus_errors += 1
            self._refusals.refuse('bus (send)', f'send failed: {_one_line(exc)}')
            return
        self.frames_tx += 1
        # What the ECU applies for this command (as VirtualEcu.commanded_current does).
        self.applied_A = (self.params['failsafe_current_A'] if failsafe
                          else min(milli * 1e-3, self.current_max_A))

    def _on_frame(self, frame_id: int, data: bytes) -> None:
        now = time.monotonic_ns()
        checked = self.codec.check(frame_id, data, self.counts, self.counters)
        if checked is None:
            self._refusals.refuse('bus (frame)', f'dropped frame 0x{frame_id:X} ({data.hex()}): '
                                  'unknown id, wrong length, CRC, counter or range')
            return
        name, raw = checked
        if name == STATUS:
            bits = tuple(b for b in FAULT_BITS if raw[b])
            if bits and not self.ecu_fault_bits:
                # Counted while the loop runs; before it, a driver reports the command
                # timeout of a host that has not started yet (the bits still show it).
                self.ecu_faults += self.phase == _RUNNING
                self.get_logger().error(f'ECU fault: {", ".join(bits)}')
            self.ecu_fault_bits = bits
            self.ecu_coil_current_A = raw['CoilCurrent'] * 1e-3
            self.ecu_mode = raw['Mode']
            return
        if name != SENSORS:
            return
        self.last_sensor_ns = now
        a_b, a_w, stroke = self.codec.physical(raw)
        e = self.estimator.update(a_b, a_w, stroke, self.applied_A)
        if self.phase != _RUNNING:
            return
        if self.lockstep:
            if self._last_stamp >= 0:
                if self.gate.awaiting:  # the ECU stepped on its own (its timeout)
                    self.gate.awaiting = False
                    self.stats.fallback += 1
                    self.stats.stale += 1
                self.k += 1
                self.stats.stepped(now)
            stamp = self.k * self.dt_ns
            self.gate.sample_sent(stamp, now)
            self._publish(stamp, e, a_b, a_w, stroke)
            self._pub_clock.publish(wire.encode_clock(stamp))
            return
        if self._last_stamp >= 0:
            if 0 <= self.n_steps <= self.stats.steps:
                self._complete()
                return
            current = self.hold.current_for_step(now)
            rx = self.hold.command_rx_ns
            if rx is None or now - rx > self.hold.timeout_ns:
                self._send_command(current, failsafe=True)  # keep the ECU's watchdog fed
            self.stats.stepped(now)
        else:
            self.stats.first_tick_ns = now
        stamp = self.hold.next_stamp(self._clock_ns())
        self.hold.sample_sent(stamp, time.monotonic_ns())
        self._publish(stamp, e, a_b, a_w, stroke)

    def _publish(self, stamp: int, e: Any, a_b: float, a_w: float, stroke: float) -> None:
        self._last_stamp = stamp
        self._m_vel = wire.encode_twist_linear_z(stamp, e.body_velocity)
        self._m_state = wire.encode_vector3_stamped(stamp, e.stroke, e.stroke_rate,
                                                    e.damper_force)
        vel, state, acc, load = self._send_plant  # t.PLANT_TOPICS
        vel(self._m_vel)
        state(self._m_state)
        acc(wire.encode_accel_linear_z(stamp, e.body_acceleration))
        load(wire.encode_wrench_force_z(stamp, e.tire_load))
        body, wheel, stroke_sensor = self._send_sensors
        body(wire.encode_accel_linear_z(stamp, a_b))
        wheel(wire.encode_accel_linear_z(stamp, a_w))
        # PointStamped has Vector3Stamped's CDR layout (a header, three float64).
        stroke_sensor(wire.encode_vector3_stamped(stamp, 0.0, 0.0, stroke)
                      if self.raw_codec else self._point(stamp, stroke))

    @staticmethod
    def _point(stamp: int, stroke: float) -> PointStamped:
        point = PointStamped()
        point.header.stamp = wire.ns_to_time(stamp)
        point.point.z = stroke
        return point

    # -- commands from the graph -----------------------------------------------------------
    def _on_command(self, data: bytes) -> None:
        stats = self.stats
        stamp, current, _force, _ = wire.decode_vector3_stamped(data)
        with self._lock:
            stats.commands += 1
            i_max = getattr(self, 'current_max_A', math.inf)
            if not (0.0 <= current <= i_max + t.CURRENT_TOLERANCE_A):
                stats.dropped += 1
                self._refusals.refuse(t.CURRENT_COMMAND, f'dropped a command with x = '
                                      f'{current!r} A (NaN, inf or outside [0, I_max])')
                return
            now = time.monotonic_ns()
            if self.phase != _RUNNING:
                stats.late += 1
                return
            if self.lockstep:
                if self.gate.offer(stamp, now):
                    if 0 <= self.n_steps <= self.k:
                        self._complete()
                    else:
                        self._send_command(current)
            elif self.hold.offer(stamp, current, now):
                self._send_command(current)

    # -- supervision -----------------------------------------------------------------------
    def _supervise(self) -> None:
        now = time.monotonic_ns()
        with self._lock:
            p = self.params
            if self.phase == _WAITING:
                ready = (self._pubs[t.DAMPER_STATE].publisher.get_subscription_count()
                         >= p['min_subscribers']
                         and (p['min_subscribers'] == 0
                              or self.count_publishers(self._sub.topic_name) >= 1)
                         and not lacking_subscribers(self._awaited))
                if ready:
                    if self._matched_ns is None:
                        self._matched_ns = now
                    if now - self._matched_ns >= p['settle_s'] * 1e9:
                        self._start()
                else:
                    self._matched_ns = None
                    if now - self._created_ns > p['start_timeout_s'] * 1e9:
                        if self.lockstep:
                            self.get_logger().error(
                                f"no peers after {p['start_timeout_s']:g} s"
                                f'{lacking_note(self._awaited)}; giving up')
                            self.exit_code = 1
                            self._complete()
                        else:
                            self.get_logger().warning('no peers yet; starting anyway')
                            self._start()
            elif self.phase == _RUNNING and self.lockstep:
                action = self.gate.poll(now)
                if action == loop_timing.RESEND:
                    self._pubs[t.BODY_VELOCITY].publish(self._m_vel)
                    self._pubs[t.DAMPER_STATE].publish(self._m_state)
                elif action == loop_timing.FALLBACK:
                    if 0 <= self.n_steps <= self.k:
                        self._complete()
                    else:
                        self._send_command(self.gate.failsafe_current, failsafe=True)
            silent = (self.bus is not None or self.lifecycle_state == 'active') and (
                self.lifecycle_state != 'unconfigured') and (
                self.last_sensor_ns is None and now - self._created_ns > p['ecu_timeout_ms'] * 1e6
                or self.last_sensor_ns is not None
                and now - self.last_sensor_ns > p['ecu_timeout_ms'] * 1e6)
            if silent != self.ecu_silent:
                self.ecu_silent = silent
                if silent:
                    self.get_logger().error('ECU silent: no sensor frame for '
                                            f"{p['ecu_timeout_ms']:g} ms")
                else:
                    self.get_logger().info('ECU frames again')
            level = 2 if (self.ecu_silent or self.ecu_fault_bits or self.exit_code) else 0
            changed = level != self._level
            self._level = level
        if changed:
            self._publish_diagnostics()

    def _start(self) -> None:
        self.phase = _RUNNING
        self.get_logger().info('peers matched; running')
        if self.lockstep:
            self.stats.first_tick_ns = time.monotonic_ns()
            self._send_command(self.params['failsafe_current_A'], failsafe=True)  # arms the ECU

    # -- reporting and the end -------------------------------------------------------------
    def bridge_report(self) -> dict[str, Any]:
        c = self.counts.as_dict()
        return {'frames_rx': c['frames_rx'], 'frames_tx': self.frames_tx,
                'crc_errors': c['crc_errors'], 'counter_errors': c['counter_errors'],
                'unknown_id': c['unknown_id'], 'bad_length': c['bad_length'],
                'out_of_range': c['out_of_range'], 'garbage': self.garbage,
                'dropped': c['dropped'] + self.garbage, 'bus_errors': self.bus_errors,
                'reconnects': self.reconnects, 'ecu_faults': self.ecu_faults,
                'ecu_fault_bits': ','.join(self.ecu_fault_bits) or 'none',
                'ecu_silent': self.ecu_silent, 'ecu_coil_current_A': self.ecu_coil_current_A,
                'estimator': 'kalman_quarter_car+bouc_wen'}

    def report(self) -> dict[str, Any]:
        p = self.params
        out: dict[str, Any] = {diag.ROLE_KEY: t.ROLE_PLANT, 'mode': p['mode'],
                               'loop_rate_hz': p['loop_rate_hz'], 'dt_s': self.dt_s,
                               'n_steps': self.n_steps, 'lifecycle': self.lifecycle_state}
        out.update(self.stats.as_dict())
        out.update({'installation_ratio': getattr(self, 'installation_ratio', math.nan),
                    'road': p['road'], 'speed_m_per_s': p['speed_m_per_s'],
                    'current_max_A': getattr(self, 'current_max_A', math.nan),
                    'interface': p['interface'], 'channel': p['channel'],
                    diag.COMPLETE_KEY: self.phase == _DONE, 'interrupted': self.interrupted,
                    'configure_error': self.configure_error or 'none',
                    **{f'bridge.{k}': v for k, v in self.bridge_report().items()},
                    **realtime_report()})
        for pub in (*self._pubs.values(), *self._pub_sensors.values(), *self._clock_pubs()):
            out[diag.PUBLISHED_PREFIX + pub.topic_name] = pub.count
        out[diag.PUBLISHED_PREFIX + self._pub_diag.topic_name] = self._pub_diag.count + 1
        return out

    def _publish_diagnostics(self) -> None:
        if not self.context.ok():
            return
        with self._lock:
            done = self.phase == _DONE
            message = ('complete' if done else 'running' if self.phase == _RUNNING else
                       f'{self.lifecycle_state}'
                       + ('; ECU silent' if self.ecu_silent else '')
                       + (f'; ECU fault {",".join(self.ecu_fault_bits)}'
                          if self.ecu_fault_bits else ''))
            if self.phase == _RUNNING and (self.ecu_silent or self.ecu_fault_bits):
                message = 'running; ' + ('ECU silent' if self.ecu_silent else
                                         f'ECU fault {",".join(self.ecu_fault_bits)}')
            level = 2 if (self.ecu_silent or self.ecu_fault_bits or self.exit_code) else 0
            status = diag.diagnostic_status(
                self.get_fully_qualified_name(), f"mr_damper_bridge:{self.params['interface']}:"
                f"{self.params['channel']}", self.report(), message=message, level=level)
            stamp = (wire.ns_to_time(max(self._last_stamp, 0)) if self.lockstep
                     else self.get_clock().now().to_msg())
        self._pub_diag.publish(diag.diagnostic_array(stamp, [status]))

    def _complete(self) -> None:
        if self.phase == _DONE:
            return
        self.phase = _DONE
        self._send_command(self.params['failsafe_current_A'], failsafe=True)
        self._publish_diagnostics()
        if not self.done.done():
            self.done.set_result(self.exit_code)

    def _clock_pubs(self) -> tuple[CountingPublisher, ...]:
        return () if self._pub_clock is None else (self._pub_clock,)

    def published(self) -> dict[str, int]:
        pubs = (*self._pubs.values(), *self._pub_sensors.values(), *self._clock_pubs(),
                self._pub_diag)
        return {pub.topic_name: pub.count for pub in pubs}

    def finish(self) -> None:
        """Fail-safe command, final report, let readers take the last samples, close."""
        if self._finished:
            return
        self._finished = True
        with self._lock:
            if self.phase != _DONE and self.context.ok():
                self.interrupted = self.phase == _RUNNING
                self._complete()
        if self.context.ok():
            deadline = time.monotonic() + 2.0
            for pub in (self._pub_diag, *self._pubs.values(), *self._pub_sensors.values()):
                pub.wait_for_all_acked(max(0.0, deadline - time.monotonic()))
        self._close_bus()
        if self.params['stats_file']:
            try:
                Path(self.params['stats_file']).write_text(json.dumps(self.report(), indent=1))
            except OSError as exc:
                self.get_logger().error(f'stats_file: {exc}')
        s = self.stats.as_dict()
        b = self.bridge_report()
        self.get_logger().info(
            f"{self.params['mode']}: {s['steps']} steps, stale {s['stale']}, fallback "
            f"{s['fallback']}; frames rx {b['frames_rx']} tx {b['frames_tx']}, dropped "
            f"{b['dropped']} (crc {b['crc_errors']}, counter {b['counter_errors']}), bus errors "
            f"{b['bus_errors']}, ECU faults {b['ecu_faults']}")


def configure_process() -> None:
    """Set what the bridge needs of its process (a container holding it calls this too)."""
    sys.setswitchinterval(SWITCH_INTERVAL_S)


def main(args: list[str] | None = None) -> int:
    configure_process()
    return run_node('bridge_node', lambda context: BridgeNode(context=context), args,
                    realtime_options=True)


if __name__ == '__main__':
    sys.exit(main())
