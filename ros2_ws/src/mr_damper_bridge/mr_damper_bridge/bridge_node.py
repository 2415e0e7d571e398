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

Every transition request is answered: one that is not valid in the current state is
refused with a reason (:mod:`.lifecycle`), never a crash. The loop's counters (steps,
frames, errors) count from the last activation (``counters_since`` = ``activation``).

The command input has every protection of the plant node (:mod:`mr_common.plant_role`):
unreadable bytes, NaN and out-of-range currents are dropped and counted, a second
publisher on ``damper/current_command`` is a hijack (every command refused, the
fail-safe command sent, ERROR). In realtime the loop runs at ``loop_rate_hz`` whatever
the bus delivers: extra sensor frames are dropped and counted (``overrun``), and any
frame dropped or sample lost in a diagnostics period raises the level to WARN.

Frames with a wrong CRC, a repeated or skipped counter, a wrong length, an unknown id,
out-of-range counts, or garbage on the line are dropped and counted; a lost device is
reopened every ``reconnect_period_s``. Diagnostics (``role`` = ``plant``, ``hardware_id``
the ECU's channel, ``slcan:/dev/pts/3``, ``tcp:127.0.0.1:PORT`` or ``unix:PATH``) carry
the plant's loop statistics, the bus counters and the ECU's faults; ERROR while the ECU
is faulty or, while the loop runs, silent (no sensor frame for ``ecu_timeout_ms``: ``ECU
silent 140 ms; <the loop's cause>``). Before the loop nothing depends on its frames: a
gap is a WARN, an ERROR only beyond ``ecu_idle_timeout_ms`` (:mod:`.ecu_watch`).
"""
from __future__ import annotations

import math
import sys
import time
from typing import Any

from geometry_msgs.msg import PointStamped
from mr_common import loop_timing
from mr_common import params as cp
from mr_common import topics as t
from mr_common import wire
from mr_common.plant_role import Corner, Phase, PlantRole
from mr_common.runner import run_node
from mr_common.transport import CountingPublisher
from rclpy.lifecycle import LifecycleNode, TransitionCallbackReturn

from .bridge_params import BRIDGE_PARAMS
from .bus import BusReader, one_line, open_bus
from .codec import (COMMAND, current_to_mA, FAULT_BITS, FrameCounts, MODE_FAILSAFE,
                    MODE_NORMAL, SENSORS, STATUS)
from .ecu_watch import EcuWatch
from .lifecycle import guard_change_state

__all__ = ['BridgeNode', 'BRIDGE_PARAMS', 'main', 'open_bus']


_SUPERVISOR_PERIOD_S = 0.01
#: The ECU's command-watchdog fault bit (expired before the host's first command).
_CMD_TIMEOUT = 'FaultCmdTimeout'
#: The bus reader and the executor share the GIL; Python's default 5 ms switch interval let
#: one wait up to 5 ms for the other (a sensor frame or a command that late is stale).
SWITCH_INTERVAL_S = 2e-4
#: Realtime: sensor frames step the loop at most at this fraction of the period on average
#: (an ECU's clock a little fast is no flood), with a backlog of this long back to back
#: (what queued on the line while the host stalled comes at once and is no flood: a limit
#: of 8 frames dropped real samples after each stall and cut a loaded run to 878 Hz).
_RATE_MARGIN = 0.95
_RATE_BACKLOG_S = 0.2
#: A diagnostics period whose steps fall short of its time by more than this fraction has
#: lost samples (WARN).
_LOSS_FRACTION = 0.01


class BridgeNode(PlantRole, LifecycleNode):
    """The bridge as a lifecycle node; parameters: :data:`BRIDGE_PARAMS`."""

    def __init__(self, node_name: str = 'bridge_node', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        guard_change_state(self)
        p = cp.declare_parameters(self, BRIDGE_PARAMS)
        cp.check_unknown_parameters(self)
        if p['stats_file']:  # refused before any work, not after the run
            cp.output_file('stats_file', p['stats_file'], p['overwrite'])
        self.hardware_id = f"mr_damper_bridge:{p['interface']}:{p['channel']}"
        rate = p['loop_rate_hz']
        self.reader: BusReader | None = None
        self._secret: bytes | None = None
        self.codec: Any = None
        self.estimator: Any = None
        self.configure_error = ''
        self.current_max_A = math.nan
        self.installation_ratio = math.nan
        self._pub_sensors = {name: CountingPublisher(self, t.TOPIC_BY_NAME[name].msg_type, name)
                             for name in (t.SENSOR_BODY_ACCELERATION,
                                          t.SENSOR_WHEEL_ACCELERATION, t.SENSOR_STROKE)}
        n_steps = int(round(p['duration_s'] * rate)) if p['duration_s'] > 0 else -1
        # I_max is the damper file's, read at configure; until then no command is applied.
        self._start_plant_role(p, n_steps=n_steps, dt_s=1.0 / rate, current_max_A=(math.inf,),
                               clock_owner=True, extra_publishers=self._pub_sensors.values(),
                               supervisor_period_s=_SUPERVISOR_PERIOD_S, phase=Phase.IDLE)
        self._corner = self.corners[0]
        # Seven messages a sample: raw senders. The reader thread sends; it is stopped
        # before the publishers go (finish, destroy_node).
        self._send_sensors = tuple(pub.raw_sender() if self.raw_codec else pub.publish
                                   for pub in self._pub_sensors.values())
        self.lifecycle_state = 'unconfigured'
        self.activations = 0
        self._level = loop_timing.OK
        self._reset_counters()
        self.get_logger().info(f"{p['mode']} at {rate:g} Hz; unconfigured (interface "
                               f"{p['interface']}, channel {p['channel']!r})")

    @property
    def bus(self) -> Any:
        """Return the open python-can bus, or None."""
        return None if self.reader is None else self.reader.bus

    def _reset_counters(self) -> None:
        """Start the counters of a run (at configure and at each activation)."""
        self.counts = FrameCounts()
        self.counters: dict = {}
        self.frames_tx = 0
        self.tx_counter = 0
        self.bus_errors = 0
        self.garbage = 0
        self.reconnects = 0
        self.non_finite = 0          # sensor frames whose physical values are not finite
        self.ecu_faults = 0          # fault onsets reported by the ECU
        self.ecu_fault_bits: tuple[str, ...] = ()
        self._ecu_commanded = False  # a status without the command timeout since the start
        self.ecu_coil_current_A = math.nan
        self.ecu_mode = -1
        p = self.params
        self.watch = EcuWatch(p['ecu_timeout_ms'] * 1e6, p['ecu_idle_timeout_ms'] * 1e6,
                              self.lockstep, time.monotonic_ns())
        self.ecu_silent = False              # quiet for an ERROR (ecu_watch)
        self.ecu_quiet_level = loop_timing.OK
        self.k = 0
        self.applied_A = p['failsafe_current_A']
        self.limit = loop_timing.RateLimit(int(self.dt_ns * _RATE_MARGIN),
                                           max(8, int(_RATE_BACKLOG_S / self.dt_s)))
        self._period_seen = (0, 0, 0, time.monotonic_ns())  # dropped, overrun, steps, when

    # -- lifecycle -------------------------------------------------------------------------
    def on_configure(self, state: Any) -> TransitionCallbackReturn:
        p = self.params
        try:
            self._configure_model(p)
            if p['ecu_secret_file']:
                from .line_auth import read_secret
                self._secret = read_secret(p['ecu_secret_file'])
            bus = self._reopen(handshake_s=1.0)
        except (ValueError, OSError) as exc:
            self.configure_error = one_line(exc)
            self.get_logger().error(f'configure failed: {self.configure_error}')
            return TransitionCallbackReturn.FAILURE
        self.configure_error = ''
        with self._lock:
            self._reset_counters()
            self.estimator.reset()
        self.reader = BusReader(bus, self._reopen, self._on_frame, self._on_bus_event,
                                p['reconnect_period_s'])
        self.lifecycle_state = 'inactive'
        self.get_logger().info(f"configured: {p['interface']} {p['channel']}, DBC "
                               f'{self.codec.path}')
        return TransitionCallbackReturn.SUCCESS

    def _configure_model(self, p: dict[str, Any]) -> None:
        """Load the damper and vehicle files, the DBC and the estimator (ValueError: why not)."""
        from mr_damper_plant.params import load_damper, load_quarter_car, ParameterError
        from mr_damper_plant.roads import iso8608_gd_n0
        from mr_damper_plant.spencer import damper_for

        from .codec import CanCodec
        from .offline import make_estimator
        try:
            damper = damper_for(load_damper(cp.existing_file('damper_yaml',
                                                             p['damper_yaml'])))
            overrides = ({'installation_ratio': p['installation_ratio']}
                         if p['installation_ratio'] > 0 else {})
            car = load_quarter_car(cp.existing_file('quarter_car_yaml', p['quarter_car_yaml']),
                                   **overrides)
        except ParameterError as exc:
            raise ValueError(one_line(exc)) from None
        road = p['road']
        if not (road.startswith('iso8608_') and len(road) == 9):
            raise ValueError(f"parameter 'road' = {road!r}: the estimator needs an ISO 8608 "
                             "class, 'iso8608_A'..'iso8608_H'")
        if p['failsafe_current_A'] > damper.current_max_A:
            raise ValueError(f"parameter 'failsafe_current_A' = {p['failsafe_current_A']!r}: "
                             f'in [0.0, {damper.current_max_A}] (I_max of the damper)')
        self.codec = CanCodec(p['dbc_file'] or None)
        self._known_ids = frozenset(self.codec.by_id)
        self.current_max_A = self._corner.current_max_A = damper.current_max_A
        self.installation_ratio = car.installation_ratio
        self.estimator = make_estimator(car, damper, self.dt_s, iso8608_gd_n0(road[-1]),
                                        p['speed_m_per_s'])
        # Load the compiled step of the damper's family now, not in the first frame (1 s).
        self.estimator.update(0.0, 0.0, 0.0, 0.0)

    def on_activate(self, state: Any) -> TransitionCallbackReturn:
        with self._lock:
            if self.phase is Phase.IDLE:
                self._reset_loop()
                self._reset_counters()
                self.activations += 1
                self.phase = Phase.WAITING
                self.startup.restart(time.monotonic_ns())
            self.lifecycle_state = 'active'
        self.get_logger().info(f"active; waiting for {self.params['min_subscribers']} "
                               'subscriber(s)')
        return TransitionCallbackReturn.SUCCESS

    def on_deactivate(self, state: Any) -> TransitionCallbackReturn:
        with self._lock:
            self._send_command(self.params['failsafe_current_A'], failsafe=True)
            if self.phase in (Phase.WAITING, Phase.RUNNING):
                self.phase = Phase.IDLE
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
            if self.phase is not Phase.DONE:
                self.interrupted = self.phase is Phase.RUNNING
        self._close_bus()
        self.lifecycle_state = 'finalized'
        self._complete()  # a finalized node's process has nothing left to do
        return TransitionCallbackReturn.SUCCESS

    def destroy_node(self) -> None:
        self._close_bus()  # the reader thread publishes: it ends before the publishers
        super().destroy_node()

    def _close_bus(self) -> None:
        reader, self.reader = self.reader, None
        if reader is not None and not reader.close():
            self.get_logger().error('the bus reader did not stop within 2 s')

    # -- the bus ---------------------------------------------------------------------------
    def _reopen(self, handshake_s: float = 0.3) -> Any:
        p = self.params
        return open_bus(p['interface'], p['channel'], p['bitrate'],
                        p['slcan_sleep_after_open_s'], handshake_s=handshake_s,
                        secret=self._secret)

    def _on_bus_event(self, kind: str, text: str) -> None:
        with self._lock:
            if kind == 'garbage':
                self.garbage += 1  # an slcan line python-can cannot parse
                self._refusals.refuse('bus (garbage)', f'dropped {text}')
            elif kind == 'reopened':
                self.reconnects += 1
                self.counters.clear()  # resynchronise on the new sender's counters
                self.get_logger().warning(f"reopened {self.params['channel']}")
            elif kind == 'send_error':
                self.bus_errors += 1
                self._refusals.refuse('bus (send)', f'send failed: {text}')
            else:
                self.bus_errors += 1
                self.get_logger().error(f'bus error: {text}; reopening every '
                                        f"{self.params['reconnect_period_s']:g} s")

    def _send_command(self, current: float, failsafe: bool = False) -> None:
        """Send a DamperCommand with ``current`` (A) in integer mA; caller holds the lock."""
        reader = self.reader
        if reader is None or self.codec is None:
            return
        import can  # python-can: see bus.open_bus
        milli = current_to_mA(min(max(current, 0.0), self.current_max_A))
        data = self.codec.encode(COMMAND, {'Mode': MODE_FAILSAFE if failsafe else MODE_NORMAL,
                                           'CurrentCmd': milli}, self.tx_counter)
        self.tx_counter = (self.tx_counter + 1) & 0x0F
        if not reader.send(can.Message(arbitration_id=self.codec.ids[COMMAND], data=data,
                                       is_extended_id=False)):
            return
        self.frames_tx += 1
        self.watch.command_ns = time.monotonic_ns()
        # What the ECU applies for this command (as VirtualEcu.commanded_current does).
        self.applied_A = (self.params['failsafe_current_A'] if failsafe
                          else min(milli * 1e-3, self.current_max_A))

    def _on_frame(self, frame_id: int, data: bytes) -> None:
        now = time.monotonic_ns()
        with self._lock:
            counts = self.counts
            if frame_id not in self._known_ids:  # cheap: a flood of foreign ids is common
                counts.rx += 1
                counts.unknown_id += 1
                return
            checked = self.codec.check(frame_id, data, counts, self.counters)
            if checked is None:
                self._refusals.refuse('bus (frame)', f'dropped frame 0x{frame_id:X} '
                                      f'({data.hex()}): wrong length, CRC, counter or range')
                return
            name, raw = checked
            if name == STATUS:
                self._on_status(raw)
                return
            if name != SENSORS:
                return
            a_b, a_w, stroke = self.codec.physical(raw)
            if not math.isfinite(a_b + a_w + stroke):
                counts.accepted -= 1  # dropped and counted like a bad CRC
                self.non_finite += 1
                return
            if not self.lockstep and not self.limit.admit(now):
                return  # more sensor frames than the rate: counted as overrun
            self.watch.sensor_ns = now
            e = self.estimator.update(a_b, a_w, stroke, self.applied_A)
            if self.phase is not Phase.RUNNING:
                return
            if self.lockstep:
                self._lockstep_frame(now)
            elif not self._realtime_frame(now):
                return
            self._publish(self._last_stamp, e, a_b, a_w, stroke)

    def _on_status(self, raw: dict[str, int]) -> None:
        bits = tuple(b for b in FAULT_BITS if raw[b])
        if bits and bits != self.ecu_fault_bits:
            # Counted while the loop runs; before it, a driver reports the command timeout
            # of a host that has not started yet (the bits still show it).
            running = self.phase is Phase.RUNNING and (self._ecu_commanded
                                                       or bits != (_CMD_TIMEOUT,))
            self.ecu_faults += running and not self.ecu_fault_bits
            if running or bits != (_CMD_TIMEOUT,):
                self.get_logger().error(f'ECU fault: {", ".join(bits)}')
            else:
                self.get_logger().info('ECU waiting for its first command (its command '
                                       'watchdog expired, as it must before the loop runs)')
        self.watch.status_ns = time.monotonic_ns()
        if self.phase is Phase.RUNNING and _CMD_TIMEOUT not in bits:
            self._ecu_commanded = True  # the ECU has the loop's commands
        self.ecu_fault_bits = bits
        self.ecu_coil_current_A = raw['CoilCurrent'] * 1e-3
        self.ecu_mode = raw['Mode']

    def _lockstep_frame(self, now: int) -> None:
        gate = self.gate
        if self._last_stamp >= 0:
            gate.stepped_unanswered()  # if the ECU stepped on its own (its timeout)
            self.k += 1
            self.stats.stepped(now)
        stamp = self.k * self.dt_ns
        gate.sample_sent(stamp, now)
        self._last_stamp = stamp
        self._publish_clock(stamp)

    def _realtime_frame(self, now: int) -> bool:
        hold = self.hold
        if self._last_stamp >= 0:
            if self._run_over():
                self._complete()
                return False
            fallbacks = self.stats.fallback
            current = hold.current_for_step(now)
            if self.stats.fallback != fallbacks:  # watchdog or hijack: keep the ECU fed
                self._send_command(current, failsafe=True)
            self.stats.stepped(now)
        else:
            self.stats.started(now)
        stamp = hold.next_stamp(self._clock_ns())
        hold.sample_sent(stamp, time.monotonic_ns())
        self._last_stamp = stamp
        return True

    def _publish(self, stamp: int, e: Any, a_b: float, a_w: float, stroke: float) -> None:
        self._publish_corner(self._corner, stamp, e.body_velocity, e.stroke, e.stroke_rate,
                             e.damper_force, e.body_acceleration, e.tire_load)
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

    # -- the plant-role hooks ----------------------------------------------------------------
    def _begin(self) -> None:
        if self.lockstep:
            self._send_command(self.params['failsafe_current_A'], failsafe=True)  # arms it

    def _run_over(self) -> bool:
        return 0 <= self.n_steps <= (self.k if self.lockstep else self.stats.steps)

    def _answered(self, corner: Corner, current: float, failsafe: bool) -> None:
        if self._run_over():
            self._complete()
        else:
            self._send_command(current, failsafe=failsafe)

    def _held(self, corner: Corner, current: float) -> None:
        self._send_command(current)

    def _on_complete(self) -> None:
        self._send_command(self.params['failsafe_current_A'], failsafe=True)

    def _quiet_ns(self, now: int) -> int:
        """Return how long (ns) the ECU has been quiet when it should have spoken."""
        return self.watch.quiet_ns(now, self.phase is Phase.RUNNING)

    def _where(self) -> str:
        return 'after the loop' if self.phase is Phase.DONE else 'before the loop'

    def _supervise_extra(self, now: int) -> None:
        p = self.params
        quiet_level, quiet = (self.watch.level(now, self.phase is Phase.RUNNING)
                              if self.reader is not None else (loop_timing.OK, 0))
        if quiet_level != self.ecu_quiet_level:
            self.ecu_quiet_level = quiet_level
            if quiet_level == loop_timing.ERROR:
                self.get_logger().error(
                    f"ECU silent: no sensor frame for {p['ecu_timeout_ms']:g} ms" if
                    self.phase is Phase.RUNNING else f'ECU silent {quiet * 1e-6:.0f} ms '
                    f'{self._where()} (limit {self.watch.idle_timeout_ns * 1e-6:g} ms)')
            elif quiet_level == loop_timing.WARN:
                self.get_logger().warning(f'ECU quiet {quiet * 1e-6:.0f} ms {self._where()}; '
                                          'nothing depends on its frames yet')
            else:
                self.get_logger().info('ECU frames again')
        self.ecu_silent = quiet_level == loop_timing.ERROR
        level = loop_timing.ERROR if (self._ecu_faulty() or self.exit_code) else quiet_level
        changed = level != self._level
        self._level = level
        if changed:
            self._publish_diagnostics()

    def _ecu_faulty(self) -> bool:
        """
        Say whether the ECU reports a fault that matters now.

        Until the loop runs the host sends no command, so a driver's command watchdog has
        expired by design: that bit alone is no fault then, nor in the loop's first
        ``ecu_timeout_ms`` while the ECU has not yet said it has a command (its status
        frames come every few samples); the status says so, level OK.
        """
        if self.ecu_fault_bits != (_CMD_TIMEOUT,):
            return bool(self.ecu_fault_bits)
        if self.phase is not Phase.RUNNING:
            return False
        starting = (time.monotonic_ns() - self._running_ns
                    < self.params['ecu_timeout_ms'] * 1e6)
        return not (starting and not self._ecu_commanded)

    def _status_extra(self) -> tuple[int, str]:
        """ERROR while the ECU is silent or faulty; WARN while quiet or frames were lost."""
        now = time.monotonic_ns()
        if self.ecu_silent:
            where = '' if self.phase is Phase.RUNNING else f' {self._where()}'
            return loop_timing.ERROR, f'ECU silent {self._quiet_ns(now) * 1e-6:.0f} ms{where}'
        if self._ecu_faulty():
            return loop_timing.ERROR, f"ECU fault {','.join(self.ecu_fault_bits)}"
        if self.ecu_quiet_level == loop_timing.WARN:
            return loop_timing.WARN, (
                f'ECU quiet {self._quiet_ns(now) * 1e-6:.0f} ms {self._where()}: nothing '
                f'depends on its frames yet (ERROR from {self.watch.idle_timeout_ns * 1e-6:g}'
                ' ms)')
        if self.ecu_fault_bits:
            return loop_timing.OK, 'ECU waiting for its first command (its watchdog expired)'
        dropped = self.counts.dropped + self.garbage + self.non_finite
        overrun, steps = self.limit.refused, self.stats.steps
        d0, o0, s0, t0 = self._period_seen
        self._period_seen = (dropped, overrun, steps, now)
        if self.phase is not Phase.RUNNING or self.lockstep:
            return loop_timing.OK, ''
        expected = (now - t0) / self.dt_ns
        lost = expected - (steps - s0) > max(2.0, _LOSS_FRACTION * expected)
        if dropped > d0 or overrun > o0 or lost:
            return loop_timing.WARN, (f'bus: {dropped - d0} frame(s) dropped, {overrun - o0} '
                                      f'over the rate, {steps - s0} steps in '
                                      f'{(now - t0) * 1e-9:.2f} s')
        return loop_timing.OK, ''

    def bridge_report(self) -> dict[str, Any]:
        c = self.counts.as_dict()
        return {'frames_rx': c['frames_rx'], 'frames_tx': self.frames_tx,
                'crc_errors': c['crc_errors'], 'counter_errors': c['counter_errors'],
                'unknown_id': c['unknown_id'], 'bad_length': c['bad_length'],
                'out_of_range': c['out_of_range'], 'garbage': self.garbage,
                'non_finite': self.non_finite, 'overrun': self.limit.refused,
                'dropped': c['dropped'] + self.garbage, 'bus_errors': self.bus_errors,
                'reconnects': self.reconnects, 'ecu_faults': self.ecu_faults,
                'ecu_fault_bits': ','.join(self.ecu_fault_bits) or 'none',
                'ecu_silent': self.ecu_silent, 'ecu_silent_ms': self._quiet_ns(
                    time.monotonic_ns()) * 1e-6 if self.ecu_silent else 0.0,
                'ecu_coil_current_A': self.ecu_coil_current_A,
                'estimator': 'kalman_quarter_car+' + (
                    'spencer' if getattr(self.estimator, 'spencer', False) else 'bouc_wen')}

    def _report_extra(self) -> dict[str, Any]:
        p = self.params
        return {'lifecycle': self.lifecycle_state, 'activations': self.activations,
                'counters_since': 'activation',
                'installation_ratio': self.installation_ratio, 'road': p['road'],
                'speed_m_per_s': p['speed_m_per_s'], 'current_max_A': self.current_max_A,
                'interface': p['interface'], 'channel': p['channel'],
                'configure_error': self.configure_error or 'none',
                **{f'bridge.{k}': v for k, v in self.bridge_report().items()}}

    def finish(self) -> None:
        """End once: fail-safe command, stop the bus reader, then the base's final report."""
        if self._finished:
            return
        with self._lock:
            if self.phase is not Phase.DONE and self.context.ok():
                self.interrupted = self.phase is Phase.RUNNING  # stopped before duration_s
                self._complete()  # the fail-safe command (_on_complete), the final report
            else:
                self._send_command(self.params['failsafe_current_A'], failsafe=True)
        # The reader thread publishes and takes the lock: it ends before the final wait for
        # the readers and before the container destroys anything (a reader left running
        # into the process's shutdown was the suspect of a composed bridge that never
        # exited on a slow host).
        self._close_bus()
        super().finish()  # then run_node's TeardownWatchdog bounds the process's exit

    def _summary(self) -> str:
        s = self.stats.as_dict()
        b = self.bridge_report()
        return (f"{self.params['mode']}: {s['steps']} steps, stale {s['stale']}, fallback "
                f"{s['fallback']}; frames rx {b['frames_rx']} tx {b['frames_tx']}, dropped "
                f"{b['dropped']} (crc {b['crc_errors']}, counter {b['counter_errors']}, "
                f"non-finite {b['non_finite']}), over the rate {b['overrun']}, bus errors "
                f"{b['bus_errors']}, ECU faults {b['ecu_faults']}, malformed commands "
                f'{self.malformed}')


def configure_process() -> None:
    """Set what the bridge needs of its process (a container holding it calls this too)."""
    sys.setswitchinterval(SWITCH_INTERVAL_S)


def main(args: list[str] | None = None) -> int:
    configure_process()
    return run_node('bridge_node', lambda context: BridgeNode(context=context), args,
                    realtime_options=True, help_params=lambda: BRIDGE_PARAMS,
                    description=__doc__.strip().splitlines()[0])


if __name__ == '__main__':
    sys.exit(main())
