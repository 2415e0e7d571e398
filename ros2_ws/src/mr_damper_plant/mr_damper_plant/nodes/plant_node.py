# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The plant node: a quarter car with an MR damper on a road, as a ROS 2 node.

``ros2 run mr_damper_plant plant_node --ros-args -p mode:=lockstep ...``

It publishes sample k of the plant on ``body/velocity``, ``damper/state``,
``body/acceleration`` and ``wheel/dynamic_load`` (all stamped alike), takes
coil currents from ``damper/current_command`` and steps the core model
(:class:`~mr_damper_plant.quarter_car.QuarterCar`, its one-sample path) to
k + 1. Topics and fields: :mod:`mr_common.topics`. The node only converts:
messages <-> ``QuarterCar`` <-> the ROS-free scheduler of
:mod:`mr_common.loop_timing` (hold, watchdog, fail-safe, stale accounting,
lockstep gate), which a hardware bridge uses the same way.

Modes
-----
realtime
    A steady-clock timer at ``loop_rate_hz``. Each tick steps the plant one
    dt = 1 / loop_rate_hz holding the newest valid current (zero-order hold)
    and publishes the new sample, stamped with the ROS clock. A command is
    *fresh* if it answers the sample published at the previous tick; every
    tick that steps with anything else is *stale*. With no valid command for
    ``command_timeout_ms`` the plant steps with ``failsafe_current_A`` and
    counts a *fallback*.
lockstep
    Publishes sample k (stamp k dt, simulated time), waits for the command
    that answers k, steps, publishes ``/clock`` and sample k + 1.
    Deterministic; the same arithmetic as
    :func:`mr_suspension_control.sim.closed_loop.simulate_closed_loop`. If no answer
    comes within ``lockstep_timeout_ms`` of wall time (half of it: the state
    is resent once), it steps with the fail-safe current and counts a
    fallback, so the loop never hangs.

Both wait (up to ``start_timeout_s``) until ``damper/state`` has
``min_subscribers`` subscribers and ``damper/current_command`` a publisher,
plus ``settle_s``, before sample 0. After ``duration_s`` of simulated time
(n = duration_s * loop_rate_hz steps, n + 1 samples) the node publishes its
final diagnostics (``complete`` = ``true``) and exits with status 0.

Loop statistics go to ``diagnostics`` (see the contract) every
``diagnostics_period_s`` and at the end, and to the log at the end.
"""
from __future__ import annotations

import json
import math
from pathlib import Path
import sys
import time
from typing import Any

from geometry_msgs.msg import Vector3Stamped
from mr_common import diagnostics as diag
from mr_common import loop_timing
from mr_common import params as cp
from mr_common import topics as t
from mr_common import transport
from mr_common import wire
from mr_common.clocks import now_ns_reader
from mr_common.publisher_guard import PublisherGuard
from mr_common.publishing import (awaited_publishers, diagnostics_publisher, lacking_note,
                                  lacking_subscribers, WAIT_FOR_SUBSCRIBERS)
from mr_common.runner import REALTIME_PARAMS, realtime_report, run_node
from mr_common.transport import CountingPublisher
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg

from ..damper import BoucWenDamper
from ..params import load_damper, load_quarter_car, ParameterError
from ..quarter_car import QuarterCar
from ..roads import make_road, ROAD_NAMES

__all__ = ['PlantNode', 'PLANT_PARAMS', 'main']

MODES = ('realtime', 'lockstep')

PLANT_PARAMS = (
    cp.Param('mode', 'realtime', 'realtime: steady timer at loop_rate_hz; lockstep: step when '
             'the command answering the last sample arrives (deterministic)', choices=MODES),
    cp.Param('loop_rate_hz', 1000.0, 'sample rate of the plant (Hz); dt = 1 / rate',
             range=(10.0, 5000.0)),
    cp.Param('command_timeout_ms', 20.0, 'realtime: use failsafe_current_A when no valid command '
             'came for this long (ms)', range=(0.1, 60000.0)),
    cp.Param('failsafe_current_A', 0.0, 'current held when commands stop (A), in [0, I_max]',
             range=(0.0, 100.0)),
    cp.Param('lockstep_timeout_ms', 2000.0, 'lockstep: wall time to wait for an answer before '
             'stepping with the fail-safe current (ms); the state is resent at half of it',
             range=(1.0, 600000.0)),
    cp.Param('road', 'iso8608_C', 'road profile', choices=tuple(ROAD_NAMES)),
    cp.Param('speed_m_per_s', 20.0, 'vehicle speed (m/s)', range=(0.1, 100.0)),
    cp.Param('seed', 0, 'road seed', range=(0, 2 ** 31 - 1)),
    cp.Param('duration_s', 10.0, 'simulated time of the run (s)', range=(0.002, 86400.0)),
    cp.Param('damper_yaml', '', "damper parameter file ('' = the shipped paper_damper.yaml)"),
    cp.Param('quarter_car_yaml', '', "quarter-car file ('' = the shipped quarter_car.yaml)"),
    cp.Param('installation_ratio', 0.0, 'damper installation (motion) ratio; 0 = the value in '
             'quarter_car_yaml', range=(0.0, 5.0)),
    cp.Param('min_subscribers', 1, 'subscribers of damper/state to wait for before sample 0',
             range=(0, 1000)),
    WAIT_FOR_SUBSCRIBERS,
    cp.Param('start_timeout_s', 30.0, 'how long to wait for them (s); lockstep gives up with an '
             'error, realtime starts anyway', range=(0.0, 3600.0)),
    cp.Param('first_answer_timeout_s', 0.0, 'realtime: republish sample 0 each tick, without '
             'stepping, until the loop answers it, at most this long (s), so the run starts '
             'with the loop closed rather than with fail-safe steps while discovery between '
             'the other nodes finishes (0 = off; run_graph uses 2)', range=(0.0, 600.0)),
    cp.Param('settle_s', 0.2, 'extra wait after the peers are matched (s), so every pair of '
             'nodes has discovered each other', range=(0.0, 60.0)),
    cp.Param('diagnostics_period_s', 1.0, 'period of the diagnostics report (s)',
             range=(0.05, 3600.0)),
    cp.Param('stats_file', '', "also write the final report as JSON to this file ('' = no)"),
    cp.OVERWRITE,
    cp.Param('publish_clock', 'auto', 'lockstep: publish the absolute /clock (auto: only in the '
             'root namespace, since /clock must have one publisher and a namespaced plant is one '
             'corner of a car)', choices=('auto', 'true', 'false')),
    cp.Param('max_command_publishers', 1, 'publishers damper/current_command may have (the '
             'inverse, or the controller for a current law); more = a hijack: every command '
             'is refused and the fail-safe current held (0 = not watched)', range=(0, 100)),
) + REALTIME_PARAMS

_WAITING, _RUNNING, _DONE = 0, 1, 2
_SUPERVISOR_PERIOD_S = 0.02
_RTT_MEMORY = 512  # realtime: samples whose publish time is kept for the round trip
#: Memory a run holds per sample: the road (array and list of floats) and its round trip.
_BYTES_PER_SAMPLE = 8 + 32 + 8
#: Largest run the plant allocates for (bytes).
MAX_RUN_BYTES = 1 << 30


class PlantNode(Node):
    """The plant as a node; parameters: :data:`PLANT_PARAMS`. Extra kwargs go to ``Node``."""

    def __init__(self, node_name: str = 'plant_node', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        p = cp.declare_parameters(self, PLANT_PARAMS)
        cp.check_unknown_parameters(self)
        if p['stats_file']:  # refused before any work, not after the run
            cp.output_file('stats_file', p['stats_file'], p['overwrite'])
        self.params = p
        try:
            damper = BoucWenDamper(load_damper(cp.existing_file('damper_yaml', p['damper_yaml'])))
        except ParameterError as exc:
            raise cp.NodeParameterError(f"parameter 'damper_yaml': {exc}") from None
        overrides = ({'installation_ratio': p['installation_ratio']}
                     if p['installation_ratio'] > 0 else {})
        try:
            car_params = load_quarter_car(
                cp.existing_file('quarter_car_yaml', p['quarter_car_yaml']), **overrides)
        except ParameterError as exc:
            raise cp.NodeParameterError(f"parameter 'quarter_car_yaml': {exc}") from None
        self.current_max_A = damper.current_max_A
        if p['failsafe_current_A'] > self.current_max_A:
            raise cp.NodeParameterError(
                f"parameter 'failsafe_current_A' = {p['failsafe_current_A']!r} is not allowed: "
                f'in [0.0, {self.current_max_A}] (I_max of the damper)')
        self.lockstep = p['mode'] == 'lockstep'
        rate = p['loop_rate_hz']
        self.dt_s = 1.0 / rate
        self.dt_ns = int(round(1e9 / rate))
        try:
            samples = int(round(p['duration_s'] * rate)) + 1
            need = samples * _BYTES_PER_SAMPLE
            if need > MAX_RUN_BYTES:  # refuse before allocating, not with an OOM traceback
                raise ValueError(
                    f"{p['duration_s']:g} s at {rate:g} Hz is {samples} samples, about "
                    f'{need / 2**30:.1f} GiB for the road and the loop records (limit '
                    f'{MAX_RUN_BYTES / 2**30:.0f} GiB); run shorter or slower, or in parts')
            road = make_road(p['road'], p['speed_m_per_s'], p['duration_s'], self.dt_s, p['seed'])
        except ValueError as exc:
            raise cp.NodeParameterError(f"parameter 'duration_s': {exc}") from None
        self.installation_ratio = car_params.installation_ratio
        self.n_steps = road.size - 1
        self.car = QuarterCar(car_params, damper, batch=1, dt_s=self.dt_s, backend='numba')
        self.car.reset(road[0])
        self._road = road.tolist()  # floats: the one-sample path takes no arrays
        self._k = 0
        self.stats = loop_timing.LoopStats(self.n_steps + 1)
        # WARN above 1 % stale commands in a diagnostics period, ERROR above 10 % or on any
        # fail-safe fallback: a loop that misses its deadline says so.
        self.health = loop_timing.LoopHealth()
        failsafe, timeout_ms = p['failsafe_current_A'], p['command_timeout_ms']
        self._clock_ns = now_ns_reader(self.get_clock())  # the stamps' clock
        self.hold = loop_timing.RealtimeHold(self.stats, int(timeout_ms * 1e6), failsafe,
                                             memory=_RTT_MEMORY)
        self.gate = loop_timing.LockstepGate(self.stats, int(p['lockstep_timeout_ms'] * 1e6),
                                             failsafe)
        # Load/compile the kernels now, not in the first tick (that took ~0.6 s).
        scratch = QuarterCar(car_params, damper, batch=1, dt_s=self.dt_s, backend='numba')
        scratch.measure_one()
        scratch.step_measure_one(0.0, road[0], road[1])

        # -- entities (all created before spinning) --
        self._pubs = {name: CountingPublisher(self, t.TOPIC_BY_NAME[name].msg_type, name)
                      for name in t.PLANT_TOPICS}
        # Two namespaced lockstep plants both publishing /clock interleaved two simulated
        # times (673 backward jumps in a recording): one owner only.
        # (and lockstep only: realtime never publishes it, and a recorder composed beside the
        # plant would wait for the first message of a publisher that has one)
        self.publishes_clock = self.lockstep and (
            p['publish_clock'] == 'true'
            or (p['publish_clock'] == 'auto' and self.get_namespace() == '/'))
        self._pub_clock = (CountingPublisher(self, ClockMsg, t.CLOCK) if self.publishes_clock
                           else None)
        self._pub_diag = diagnostics_publisher(self)
        self._pub_vel = self._pubs[t.BODY_VELOCITY]
        self._pub_state = self._pubs[t.DAMPER_STATE]
        self._pub_acc = self._pubs[t.BODY_ACCELERATION]
        self._pub_load = self._pubs[t.WHEEL_LOAD]
        self._awaited = awaited_publishers(
            self, (*self._pubs.values(), *filter(None, (self._pub_clock,))),
            p['wait_for_subscribers'])
        self.raw_codec = wire.raw_codec_ok()
        # The loop publishes through raw senders (half the cost of publish(); bytes only).
        self._send_vel, self._send_state, self._send_acc, self._send_load = (
            (pub.raw_sender() if self.raw_codec else pub.publish)
            for pub in (self._pub_vel, self._pub_state, self._pub_acc, self._pub_load))
        self._measured: Any = None  # the measurement of the state the last step reached
        self._m_vel: Any = None    # the last sample's body/velocity and damper/state, as sent
        self._m_state: Any = None
        self.malformed = 0
        self._sub = transport.create_subscription(
            self, Vector3Stamped, t.CURRENT_COMMAND,
            wire.guarded(self._on_command, self._malformed), t.control_qos())
        self._command_topic = self._sub.topic_name  # a property that takes the handle's lock
        self.guard = PublisherGuard(self, {self._command_topic: p['max_command_publishers']})
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._phase = _WAITING
        self._created_ns = time.monotonic_ns()
        self._matched_ns: int | None = None
        self.done = Future()
        self.exit_code = 0
        self.interrupted = False
        self._finished = False
        self._refusals = diag.Refusals(self.get_logger())
        self._last_stamp = -1  # stamp of the last sample published
        self.diverged_at: int | None = None
        self._running_ns = 0
        self.warmup_samples = 0  # realtime: republications of sample 0 before the first answer
        self._first_answer_ns = int(p['first_answer_timeout_s'] * 1e9)
        self._supervisor = self.create_timer(_SUPERVISOR_PERIOD_S, self._supervise, clock=steady)
        self._timer = (None if self.lockstep else
                       self.create_timer(self.dt_s, self._tick, clock=steady))
        self._diag_timer = self.create_timer(p['diagnostics_period_s'],
                                             self._publish_diagnostics, clock=steady)
        self.get_logger().info(
            f"{p['mode']} at {rate:g} Hz, {self.n_steps} steps ({p['duration_s']:g} s) on "
            f"{p['road']} at {p['speed_m_per_s']:g} m/s, seed {p['seed']}, installation ratio "
            f'{self.installation_ratio:g}; waiting for {p["min_subscribers"]} subscriber(s)')

    # -- start-up --------------------------------------------------------------------------
    def _peers_ready(self) -> bool:
        wanted = self.params['min_subscribers']
        return (self._pub_state.publisher.get_subscription_count() >= wanted
                and (wanted == 0 or self._sub_publishers() >= 1)
                and not lacking_subscribers(self._awaited))

    def _sub_publishers(self) -> int:
        return self.count_publishers(self._sub.topic_name)

    def _supervise(self) -> None:
        now = time.monotonic_ns()
        self.hold.blocked = self.guard.check()
        if self._phase == _WAITING:
            if self._peers_ready():
                if self._matched_ns is None:
                    self._matched_ns = now
                if now - self._matched_ns >= self.params['settle_s'] * 1e9:
                    self._start()
                return
            self._matched_ns = None
            if now - self._created_ns > self.params['start_timeout_s'] * 1e9:
                if self.lockstep:
                    self.get_logger().error(
                        f"no peers after {self.params['start_timeout_s']:g} s "
                        f'(damper/state has {self._pub_state.publisher.get_subscription_count()} '
                        f'subscriber(s), damper/current_command {self._sub_publishers()} '
                        f'publisher(s){lacking_note(self._awaited)}); giving up')
                    self.exit_code = 1
                    self._complete()
                else:
                    self.get_logger().warning('no peers yet; starting anyway (fail-safe current '
                                              'until commands arrive)')
                    self._start()
        elif self._phase == _RUNNING and self.lockstep:
            action = self.gate.poll(now)
            if action == loop_timing.RESEND:
                # Resend the controller's inputs once (an answer may have been lost to a
                # late discovery); controller and inverse answer a repeat from their cache.
                self._pub_vel.publish(self._m_vel)
                self._pub_state.publish(self._m_state)
            elif action == loop_timing.FALLBACK:
                self._lockstep_advance(self.gate.failsafe_current)

    def _start(self) -> None:
        self._phase = _RUNNING
        self._running_ns = time.monotonic_ns()
        self.get_logger().info('peers matched; running')
        if self.lockstep:
            self.stats.first_tick_ns = time.monotonic_ns()
            self._publish_clock(0)
            self._publish_sample(0)
            self.gate.sample_sent(0, time.monotonic_ns())
        # realtime: the next tick publishes sample 0

    # -- the loop --------------------------------------------------------------------------
    def _publish_sample(self, stamp: int) -> None:
        m = self._measured
        if m is None:
            m = self.car.measure_one()
        self._measured = None
        self._m_vel = wire.encode_twist_linear_z(stamp, m.body_velocity)
        self._m_state = wire.encode_vector3_stamped(stamp, m.stroke, m.stroke_rate,
                                                    m.damper_force)
        self._last_stamp = stamp
        self._send_vel(self._m_vel)
        self._send_state(self._m_state)
        self._send_acc(wire.encode_accel_linear_z(stamp, m.body_acceleration))
        self._send_load(wire.encode_wrench_force_z(stamp, m.tire_load))

    def _publish_clock(self, stamp: int) -> None:
        if self._pub_clock is not None:
            self._pub_clock.publish(wire.encode_clock(stamp))

    def _step(self, current: float) -> None:
        k = self._k
        # The sample the step's publication sends; every state entry enters one of its
        # fields (deflection x_b - x_w, tyre load k_t (x_w - x_r)), so a non-finite state
        # shows in their sum. Cheaper than np.isfinite(state).all() per step.
        m = self._measured = self.car.step_measure_one(current, self._road[k],
                                                       self._road[k + 1])
        self._k = k + 1
        self.stats.stepped(time.monotonic_ns())
        if not math.isfinite(sum(m)):
            self._diverged(k + 1)

    def _diverged(self, step: int) -> None:
        """Handle a non-finite state: fail-safe current, ERROR, and the run ends with status 1."""
        self.car.state[5, 0] = self.hold.failsafe_current  # what a driver would fall back to
        self.diverged_at = step
        self.exit_code = 1
        self.get_logger().error(
            f'the plant state became non-finite at step {step} '
            f'({self.car.state[:, 0].tolist()}); fail-safe current applied, run stopped: '
            'check the vehicle and damper files')
        self._complete()

    def _on_command(self, data: bytes) -> None:
        stats = self.stats
        stats.commands += 1
        stamp, current, _force, _ = wire.decode_vector3_stamped(data)
        if not (0.0 <= current <= self.current_max_A + t.CURRENT_TOLERANCE_A):
            stats.dropped += 1  # NaN, inf or out of [0, I_max]: never applied
            self._refusals.refuse(t.CURRENT_COMMAND, f'dropped a command with x = {current!r} A '
                                  f'(NaN, inf or outside [0, {self.current_max_A:g}] A)')
            return
        current = min(current, self.current_max_A)
        now = time.monotonic_ns()
        if self.guard.refuses(self._command_topic):
            # Hijacked: no command is applied. Lockstep steps on with the fail-safe current
            # (counted a fallback), realtime holds it (RealtimeHold.blocked).
            if self.lockstep and self._phase == _RUNNING and self.gate.offer(stamp, now):
                if self._k < self.n_steps:  # a step will be taken, with the fail-safe
                    self.stats.fallback += 1
                    self.stats.stale += 1
                self._lockstep_advance(self.gate.failsafe_current)
            return
        if self._phase != _RUNNING:
            stats.late += 1
            self._late(stamp)
        elif self.lockstep:
            if self.gate.offer(stamp, now):
                self._lockstep_advance(current)
            else:
                self._late(stamp)
        elif not self.hold.offer(stamp, current, now):
            self._late(stamp)

    def _malformed(self, exc: wire.MalformedMessage) -> None:
        self.stats.commands += 1
        self.malformed += 1
        self._refusals.refuse(f'{t.CURRENT_COMMAND} (malformed)', f'dropped: {exc}')

    def _late(self, stamp: int) -> None:
        self._refusals.refuse(f'{t.CURRENT_COMMAND} (late)', f'ignored a command stamped '
                              f'{stamp} ns: it answers no awaited sample (from the past, the '
                              'future or another run)')

    def _lockstep_advance(self, current: float) -> None:
        if self._k >= self.n_steps:
            self._complete()
            return
        self._step(current)
        if self._phase == _DONE:  # the state diverged
            return
        stamp = self._k * self.dt_ns
        self._publish_clock(stamp)
        self._publish_sample(stamp)
        self.gate.sample_sent(stamp, time.monotonic_ns())

    def _tick(self) -> None:
        if self._phase != _RUNNING:
            return
        now = time.monotonic_ns()
        if (self._last_stamp >= 0 and self.hold.command_rx_ns is None and self._k == 0
                and now - self._running_ns < self._first_answer_ns):
            # Not one answer yet (discovery between the other nodes may still be going on):
            # sample 0 again, with a new stamp; the plant does not move.
            self.warmup_samples += 1
        elif self._last_stamp >= 0:  # a sample is out: step to the next one
            if self._k >= self.n_steps:
                self._complete()
                return
            self._step(self.hold.current_for_step(now))
            if self._phase == _DONE:  # the state diverged
                return
        else:
            self.stats.first_tick_ns = now
        if self._k == 0 and self.stats.steps == 0:
            self.stats.first_tick_ns = now  # the rate counts from the loop's first step
        stamp = self.hold.next_stamp(self._clock_ns())
        self._publish_sample(stamp)
        self.hold.sample_sent(stamp, time.monotonic_ns())

    # -- reporting and the end -------------------------------------------------------------
    def report(self) -> dict[str, Any]:
        """Everything the diagnostics carry, as a dict."""
        p = self.params
        out: dict[str, Any] = {diag.ROLE_KEY: t.ROLE_PLANT, 'mode': p['mode'],
                               'loop_rate_hz': p['loop_rate_hz'], 'dt_s': self.dt_s,
                               'n_steps': self.n_steps}
        out.update(self.stats.as_dict())
        out.update({'installation_ratio': self.installation_ratio, 'road': p['road'],
                    'speed_m_per_s': p['speed_m_per_s'], 'seed': p['seed'],
                    'current_max_A': self.current_max_A, 'malformed': self.malformed,
                    'warmup_samples': self.warmup_samples,
                    'diverged_at_step': -1 if self.diverged_at is None else self.diverged_at,
                    **self.guard.report(),
                    diag.COMPLETE_KEY: self._phase == _DONE, 'interrupted': self.interrupted,
                    'level': loop_timing.LEVEL_NAMES[self.health.level],
                    'worst_level': loop_timing.LEVEL_NAMES[self.health.worst],
                    **realtime_report()})
        for pub in self._all_data_publishers():
            out[diag.PUBLISHED_PREFIX + pub.topic_name] = pub.count
        # The diagnostics topic counts the message being built.
        out[diag.PUBLISHED_PREFIX + self._pub_diag.topic_name] = self._pub_diag.count + 1
        return out

    def _publish_diagnostics(self) -> None:
        if not self.context.ok():
            return
        done = self._phase == _DONE
        level = self.health.update(self.stats) if self._phase != _WAITING else loop_timing.OK
        if self.exit_code != 0 or self.guard.hijacked:
            level = self.health.worst = loop_timing.ERROR
        status = diag.diagnostic_status(self.get_fully_qualified_name(), 'mr_damper_plant',
                                        self.report(), message='complete' if done else
                                        ('running' if self._phase == _RUNNING else 'waiting'),
                                        level=level)
        stamp = (wire.ns_to_time(max(self._last_stamp, 0)) if self.lockstep
                 else self.get_clock().now().to_msg())
        self._pub_diag.publish(diag.diagnostic_array(stamp, [status]))

    def _complete(self) -> None:
        if self._phase == _DONE:
            return
        self._phase = _DONE
        if self._timer is not None:
            self._timer.cancel()
        self._supervisor.cancel()
        self._diag_timer.cancel()
        self._publish_diagnostics()
        if not self.done.done():
            self.done.set_result(self.exit_code)

    def _all_data_publishers(self) -> tuple:
        clock = () if self._pub_clock is None else (self._pub_clock,)
        return (*self._pubs.values(), *clock)

    def published(self) -> dict[str, int]:
        """Messages published so far, per resolved topic."""
        pubs = (*self._all_data_publishers(), self._pub_diag)
        return {pub.topic_name: pub.count for pub in pubs}

    def finish(self) -> None:
        """Log the loop statistics once; let reliable readers take the last samples."""
        if self._finished:
            return
        self._finished = True
        if self._phase != _DONE and self.context.ok():
            self.interrupted = True  # stopped (SIGINT/SIGTERM) before duration_s
            self._complete()
        if self.context.ok():
            deadline = time.monotonic() + 2.0  # in all, for readers that went away
            for pub in (self._pub_diag, *self._all_data_publishers()):
                pub.wait_for_all_acked(max(0.0, deadline - time.monotonic()))
        if self.params['stats_file']:
            try:
                Path(self.params['stats_file']).write_text(json.dumps(self.report(), indent=1))
            except OSError as exc:
                self.get_logger().error(f'stats_file: {exc}')
        s = self.stats.as_dict()
        self.get_logger().info(
            f"{self.params['mode']}: {s['steps']} steps at {s['achieved_rate_hz']:.1f} Hz, "
            f"RTT p50 {s['rtt_p50_ms']:.3f} / p99 {s['rtt_p99_ms']:.3f} / max "
            f"{s['rtt_max_ms']:.3f} ms, stale {s['stale']} ({100 * s['stale_fraction']:.2f} %), "
            f"fallback {s['fallback']}, dropped {s['dropped']}, late {s['late']}, "
            f"resent {s['resent']}")


def main(args: list[str] | None = None) -> int:
    return run_node('plant_node', lambda context: PlantNode(context=context), args,
                    realtime_options=True, help_params=lambda: PLANT_PARAMS,
                    description=__doc__.strip().splitlines()[0])


if __name__ == '__main__':
    sys.exit(main())
