# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The full-vehicle plant node: four corners of the contract, one body, one /clock.

``ros2 run mr_damper_plant full_vehicle_node --ros-args -p mode:=lockstep ...``

For each corner c of :data:`~mr_damper_plant.full_vehicle.CORNERS` it publishes the
plant topics of :mod:`mr_common.topics` under ``c/`` (``front_left/body/velocity`` is the
sprung-mass velocity *at that corner*, ``front_left/damper/state``, ...) and takes
``c/damper/current_command``, so per-corner controller and inverse nodes run unchanged
under ``-r __ns:=/c``. It also publishes ``body/modal_velocity`` (TwistStamped:
``linear.z`` heave rate m/s, ``angular.y`` pitch rate, ``angular.x`` roll rate rad/s),
``body/modal_acceleration`` (AccelStamped, the same fields) and, in lockstep, the one
``/clock``.

The node only converts: messages <-> :class:`~mr_damper_plant.full_vehicle.FullVehicle`
(one-sample path) <-> :mod:`mr_common.loop_timing`, one scheduler per corner:

lockstep
    Sample k goes out on all four corners; each corner's :class:`LockstepGate` waits for
    its answer (resend at half of ``lockstep_timeout_ms``, fail-safe current for that
    corner at the full timeout); the vehicle steps when all four are in.
realtime
    A steady timer at ``loop_rate_hz``; each corner's :class:`RealtimeHold` holds its
    newest valid command with its own watchdog and fail-safe.

Before sample 0 it waits (``start_timeout_s``) until every corner's ``damper/state`` has
``min_subscribers`` subscribers and its ``damper/current_command`` a publisher; if one
corner has none it says which (``no controller for corner(s) [...]``), one line, exit 2.
"""
from __future__ import annotations

import json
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
from mr_common.publishing import (awaited_publishers, diagnostics_publisher, lacking_note,
                                  lacking_subscribers, WAIT_FOR_SUBSCRIBERS)
from mr_common.runner import REALTIME_PARAMS, run_node
from mr_common.transport import CountingPublisher
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future
from rosgraph_msgs.msg import Clock as ClockMsg

from ..full_vehicle import CORNERS, FullVehicle, load_corner_dampers, load_full_vehicle
from ..params import ParameterError
from ..two_track import make_two_track_road, TWO_TRACK_ROAD_NAMES

__all__ = ['FullVehicleNode', 'FULL_VEHICLE_PARAMS', 'MODAL_VELOCITY', 'MODAL_ACCELERATION',
           'main']

MODAL_VELOCITY = t.MODAL_VELOCITY          # defined in mr_common.topics
MODAL_ACCELERATION = t.MODAL_ACCELERATION

FULL_VEHICLE_PARAMS = (
    cp.Param('mode', 'lockstep', 'realtime: steady timer; lockstep: step when all four '
             'answers to the last sample are in', choices=('realtime', 'lockstep')),
    cp.Param('loop_rate_hz', 1000.0, 'sample rate (Hz)', range=(10.0, 5000.0)),
    cp.Param('command_timeout_ms', 20.0, 'realtime watchdog per corner (ms)',
             range=(0.1, 60000.0)),
    cp.Param('failsafe_current_A', 0.0, "current held when a corner's commands stop (A)",
             range=(0.0, 100.0)),
    cp.Param('lockstep_timeout_ms', 2000.0, 'lockstep: wall time per corner before its '
             'fail-safe current (ms); resent at half', range=(1.0, 600000.0)),
    cp.Param('road', 'iso8608_C', 'two-track road', choices=TWO_TRACK_ROAD_NAMES),
    cp.Param('speed_m_per_s', 20.0, 'vehicle speed (m/s)', range=(0.1, 100.0)),
    cp.Param('seed', 0, 'road seed', range=(0, 2 ** 31 - 1)),
    cp.Param('duration_s', 10.0, 'simulated time (s)', range=(0.002, 86400.0)),
    cp.Param('full_vehicle_yaml', '', "full-vehicle file ('' = the shipped full_vehicle.yaml)"),
    cp.Param('min_subscribers', 1, "subscribers of each corner's damper/state to wait for",
             range=(0, 1000)),
    WAIT_FOR_SUBSCRIBERS,
    cp.Param('start_timeout_s', 30.0, 'how long to wait for every corner (s)',
             range=(0.0, 3600.0)),
    cp.Param('settle_s', 0.2, 'extra wait after all peers matched (s)', range=(0.0, 60.0)),
    cp.Param('first_answer_timeout_s', 0.0, 'realtime: republish sample 0 each tick, without '
             'stepping, until every corner has answered, at most this long (s), so the run '
             'starts with the loop closed (0 = off; run_graph uses 2)', range=(0.0, 600.0)),
    cp.Param('diagnostics_period_s', 1.0, 'diagnostics period (s)', range=(0.05, 3600.0)),
    cp.Param('stats_file', '', "also write the final report as JSON here ('' = no)"),
    cp.OVERWRITE,
) + REALTIME_PARAMS

_WAITING, _RUNNING, _DONE = 0, 1, 2
_SUPERVISOR_PERIOD_S = 0.02


class FullVehicleNode(Node):
    """The full vehicle as a node; parameters :data:`FULL_VEHICLE_PARAMS`."""

    def __init__(self, node_name: str = 'full_vehicle_node', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        p = cp.declare_parameters(self, FULL_VEHICLE_PARAMS)
        cp.check_unknown_parameters(self)
        if p['stats_file']:  # refused before any work, not after the run
            cp.output_file('stats_file', p['stats_file'], p['overwrite'])
        self.params = p
        try:
            vp = load_full_vehicle(cp.existing_file('full_vehicle_yaml', p['full_vehicle_yaml']))
            dampers = load_corner_dampers(vp)
        except ParameterError as exc:
            raise cp.NodeParameterError(f"parameter 'full_vehicle_yaml': {exc}") from None
        self.current_max = [d.current_max_A for d in dampers]
        if p['failsafe_current_A'] > min(self.current_max):
            raise cp.NodeParameterError(
                f"parameter 'failsafe_current_A' = {p['failsafe_current_A']!r} is not allowed: "
                f'in [0.0, {min(self.current_max)}] (I_max of the dampers)')
        self.lockstep = p['mode'] == 'lockstep'
        self.dt_s = 1.0 / p['loop_rate_hz']
        self.dt_ns = int(round(1e9 / p['loop_rate_hz']))
        try:
            road = make_two_track_road(p['road'], p['speed_m_per_s'], p['duration_s'],
                                       self.dt_s, p['seed'], 0.5 * (vp.track_front_m
                                                                    + vp.track_rear_m),
                                       vp.wheelbase_m)
        except ValueError as exc:
            raise cp.NodeParameterError(f"parameter 'duration_s': {exc}") from None
        self.n_steps = road.shape[1] - 1
        self._road = road.T.tolist()  # per sample, four floats
        self.car = FullVehicle(vp, dampers, batch=1, dt_s=self.dt_s)
        self.vehicle = vp
        self.car.step_one((0.0,) * 4, self._road[0], self._road[1])  # compile now
        self.car.measure_one()
        self.car.reset()
        self._k = 0
        self.warmup_samples = 0  # realtime: republications of sample 0 before every answer
        self._first_answer_ns = int(p['first_answer_timeout_s'] * 1e9)
        self._running_ns = 0
        failsafe = p['failsafe_current_A']
        self.stats = [loop_timing.LoopStats(self.n_steps + 1) for _ in CORNERS]
        self.health = [loop_timing.LoopHealth() for _ in CORNERS]
        self.holds = [loop_timing.RealtimeHold(s, int(p['command_timeout_ms'] * 1e6), failsafe)
                      for s in self.stats]
        self.gates = [loop_timing.LockstepGate(s, int(p['lockstep_timeout_ms'] * 1e6),
                                               failsafe) for s in self.stats]
        self._currents = [failsafe] * 4

        def pub(msg_type: type, name: str) -> CountingPublisher:
            return CountingPublisher(self, msg_type, name)

        self._corner_pubs = [{name: pub(t.TOPIC_BY_NAME[name].msg_type, f'{c}/{name}')
                              for name in t.PLANT_TOPICS} for c in CORNERS]
        modal = {topic.name: topic for topic in t.MODAL_TOPICS}
        self._pub_mvel = pub(modal[MODAL_VELOCITY].msg_type, MODAL_VELOCITY)
        self._pub_macc = pub(modal[MODAL_ACCELERATION].msg_type, MODAL_ACCELERATION)
        self._pub_clock = pub(ClockMsg, t.CLOCK) if self.lockstep else None
        self._pub_diag = diagnostics_publisher(self)
        self._awaited = awaited_publishers(
            self, (*(q for pubs in self._corner_pubs for q in pubs.values()), self._pub_mvel,
                   self._pub_macc, *filter(None, (self._pub_clock,))),
            p['wait_for_subscribers'])
        # The loop publishes through raw senders (half the cost of publish(); bytes only).
        raw = wire.raw_codec_ok()

        def sender(publisher: CountingPublisher) -> Any:
            return publisher.raw_sender() if raw else publisher.publish

        self._send_corner = [tuple(sender(pubs[name]) for name in t.PLANT_TOPICS)
                             for pubs in self._corner_pubs]
        self._send_mvel, self._send_macc = sender(self._pub_mvel), sender(self._pub_macc)
        self._send_clock = sender(self._pub_clock) if self.lockstep else None
        self._sent: list[tuple[Any, Any]] = [(None, None)] * 4
        self.malformed = 0
        self._subs = [transport.create_subscription(
            self, Vector3Stamped, f'{c}/{t.CURRENT_COMMAND}',
            wire.guarded(lambda data, i=i: self._on_command(i, data), self._malformed),
            t.control_qos())
            for i, c in enumerate(CORNERS)]
        self._refusals = diag.Refusals(self.get_logger())
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._phase = _WAITING
        self._created_ns = time.monotonic_ns()
        self._matched_ns: int | None = None
        self.done = Future()
        self.exit_code = 0
        self.error: str | None = None
        self._finished = False
        self._last_stamp = -1
        self._supervisor = self.create_timer(_SUPERVISOR_PERIOD_S, self._supervise, clock=steady)
        self._timer = (None if self.lockstep else
                       self.create_timer(self.dt_s, self._tick, clock=steady))
        self._diag_timer = self.create_timer(p['diagnostics_period_s'],
                                             self._publish_diagnostics, clock=steady)
        self.get_logger().info(
            f"{p['mode']} at {p['loop_rate_hz']:g} Hz, {self.n_steps} steps on {p['road']} at "
            f"{p['speed_m_per_s']:g} m/s, seed {p['seed']}; waiting for all four corners")

    # -- start-up --------------------------------------------------------------------------
    def missing_corners(self) -> list[str]:
        """Corners whose damper/state lacks subscribers or whose command has no publisher."""
        wanted = self.params['min_subscribers']
        out = []
        for i, c in enumerate(CORNERS):
            state = self._corner_pubs[i][t.DAMPER_STATE].publisher
            if wanted and (state.get_subscription_count() < wanted
                           or self.count_publishers(self._subs[i].topic_name) < 1):
                out.append(c)
        return out

    def _supervise(self) -> None:
        now = time.monotonic_ns()
        if self._phase == _WAITING:
            if not self.missing_corners() and not lacking_subscribers(self._awaited):
                if self._matched_ns is None:
                    self._matched_ns = now
                if now - self._matched_ns >= self.params['settle_s'] * 1e9:
                    self._start()
                return
            self._matched_ns = None
            if now - self._created_ns > self.params['start_timeout_s'] * 1e9:
                missing = self.missing_corners()
                waited = f"{self.params['start_timeout_s']:g} s"
                if missing:
                    self.error = (f'no controller for corner(s) {missing} after {waited} (each '
                                  'needs a node on <corner>/damper/state publishing '
                                  '<corner>/damper/current_command)'
                                  + lacking_note(self._awaited))
                else:
                    self.error = (f'no reader after {waited} on '
                                  f"{', '.join(lacking_subscribers(self._awaited))} (the "
                                  "topics of 'wait_for_subscribers', e.g. a recorder's)")
                self.exit_code = 2
                self._complete()
        elif self._phase == _RUNNING and self.lockstep:
            for i, gate in enumerate(self.gates):
                action = gate.poll(now)
                if action == loop_timing.RESEND:
                    vel, state = self._sent[i]
                    self._corner_pubs[i][t.BODY_VELOCITY].publish(vel)
                    self._corner_pubs[i][t.DAMPER_STATE].publish(state)
                elif action == loop_timing.FALLBACK:
                    self._currents[i] = gate.failsafe_current
            self._maybe_advance()

    def _start(self) -> None:
        self._phase = _RUNNING
        self._running_ns = time.monotonic_ns()
        self.get_logger().info('all four corners matched; running')
        if self.lockstep:
            now = time.monotonic_ns()
            for s in self.stats:
                s.first_tick_ns = now
            self._pub_clock.publish(wire.encode_clock(0))
            self._publish_sample(0)

    # -- the loop --------------------------------------------------------------------------
    def _publish_sample(self, stamp: int) -> None:
        m = self.car.measure_one()
        self._last_stamp = stamp
        now = time.monotonic_ns()
        sent = self._sent
        schedulers = self.gates if self.lockstep else self.holds
        velocity, stroke, rate, force = m.body_velocity, m.stroke, m.stroke_rate, m.damper_force
        accel, load = m.body_acceleration, m.tire_load
        for i, (send_vel, send_state, send_acc, send_load) in enumerate(self._send_corner):
            vel = wire.encode_twist_linear_z(stamp, velocity[i])
            state = wire.encode_vector3_stamped(stamp, stroke[i], rate[i], force[i])
            sent[i] = (vel, state)
            send_vel(vel)
            send_state(state)
            send_acc(wire.encode_accel_linear_z(stamp, accel[i]))
            send_load(wire.encode_wrench_force_z(stamp, load[i]))
            schedulers[i].sample_sent(stamp, now)
        heave, pitch, roll = m.modal_velocity
        self._send_mvel(wire.encode_twist(stamp, 0.0, 0.0, heave, roll, pitch, 0.0))
        heave, pitch, roll = m.modal_acceleration
        self._send_macc(wire.encode_accel(stamp, 0.0, 0.0, heave, roll, pitch, 0.0))

    def _step(self, currents: list[float]) -> None:
        k = self._k
        self.car.step_one(currents, self._road[k], self._road[k + 1])
        self._k = k + 1
        now = time.monotonic_ns()
        for s in self.stats:
            s.stepped(now)

    def _malformed(self, exc: wire.MalformedMessage) -> None:
        self.malformed += 1
        self._refusals.refuse(f'{t.CURRENT_COMMAND} (malformed)', f'dropped: {exc}')

    def _on_command(self, corner: int, data: bytes) -> None:
        stats = self.stats[corner]
        stats.commands += 1
        stamp, current, _force, _ = wire.decode_vector3_stamped(data)
        i_max = self.current_max[corner]
        if not (0.0 <= current <= i_max + t.CURRENT_TOLERANCE_A):
            stats.dropped += 1
            self._refusals.refuse(f'{CORNERS[corner]}/{t.CURRENT_COMMAND}',
                                  f'dropped a command with x = {current!r} A')
            return
        current = min(current, i_max)
        now = time.monotonic_ns()
        if self._phase != _RUNNING:
            stats.late += 1
        elif self.lockstep:
            if self.gates[corner].offer(stamp, now):
                self._currents[corner] = current
                self._maybe_advance()
        else:
            self.holds[corner].offer(stamp, current, now)

    def _maybe_advance(self) -> None:
        if self._phase != _RUNNING or any(g.awaiting for g in self.gates):
            return
        if self._k >= self.n_steps:
            self._complete()
            return
        self._step(self._currents)
        stamp = self._k * self.dt_ns
        self._send_clock(wire.encode_clock(stamp))
        self._publish_sample(stamp)

    def _tick(self) -> None:
        if self._phase != _RUNNING:
            return
        now = time.monotonic_ns()
        if (self._last_stamp >= 0 and self._k == 0
                and any(h.command_rx_ns is None for h in self.holds)
                and now - self._running_ns < self._first_answer_ns):
            # A corner has not answered yet (discovery between the other nodes may still be
            # going on): sample 0 again, with a new stamp; the vehicle does not move.
            self.warmup_samples += 1
        elif self._last_stamp >= 0:
            if self._k >= self.n_steps:
                self._complete()
                return
            self._step([h.current_for_step(now) for h in self.holds])
        if self._k == 0 and self.stats[0].steps == 0:
            for s in self.stats:  # the rate counts from the loop's first step
                s.first_tick_ns = now
        self._publish_sample(self.holds[0].next_stamp(self.get_clock().now().nanoseconds))

    # -- reporting and the end -------------------------------------------------------------
    def report(self) -> dict[str, Any]:
        """Diagnostics values: per-corner loop statistics (``<corner>.<counter>``) and totals."""
        p = self.params
        vp = self.vehicle
        out: dict[str, Any] = {diag.ROLE_KEY: t.ROLE_PLANT, 'vehicle': 'full',
                               'mode': p['mode'], 'loop_rate_hz': p['loop_rate_hz'],
                               'dt_s': self.dt_s, 'n_steps': self.n_steps, 'road': p['road'],
                               'seed': p['seed'], 'speed_m_per_s': p['speed_m_per_s'],
                               'malformed': self.malformed, 'seat_x_m': vp.seat_x_m,
                               'warmup_samples': self.warmup_samples,
                               'seat_y_m': vp.seat_y_m,
                               diag.COMPLETE_KEY: self._phase == _DONE and not self.exit_code}
        for c, ratio in zip(CORNERS, vp.installation_ratio):
            out[f'{c}.installation_ratio'] = ratio
        worst_stale = 0.0
        for c, s in zip(CORNERS, self.stats):
            d = s.as_dict()
            worst_stale = max(worst_stale, d['stale_fraction'])
            for key, value in d.items():
                out[f'{c}.{key}'] = value
        first = self.stats[0].as_dict()
        out.update({'steps': first['steps'], 'achieved_rate_hz': first['achieved_rate_hz'],
                    'stale_fraction_max_corner': worst_stale,
                    'fallback': sum(s.fallback for s in self.stats),
                    'level': loop_timing.LEVEL_NAMES[max(h.level for h in self.health)],
                    'worst_level': loop_timing.LEVEL_NAMES[max(h.worst for h in self.health)]})
        if self.error:
            out['error'] = self.error
        for topic, count in self.published().items():  # the recorder's 'none lost' check
            out[diag.PUBLISHED_PREFIX + topic] = count
        # The diagnostics topic counts the message being built.
        out[diag.PUBLISHED_PREFIX + self._pub_diag.topic_name] = self._pub_diag.count + 1
        return out

    def _publish_diagnostics(self) -> None:
        if not self.context.ok():
            return
        level = (max(h.update(s) for h, s in zip(self.health, self.stats))
                 if self._phase != _WAITING else loop_timing.OK)
        if self.exit_code:
            level = loop_timing.ERROR
        status = diag.diagnostic_status(self.get_fully_qualified_name(), 'mr_damper_plant',
                                        self.report(), message=('complete' if self._phase == _DONE
                                                                else 'running'), level=level)
        self._pub_diag.publish(diag.diagnostic_array(wire.ns_to_time(max(self._last_stamp, 0)),
                                                     [status]))

    def _complete(self) -> None:
        if self._phase == _DONE:
            return
        self._phase = _DONE
        for timer in (self._timer, self._supervisor, self._diag_timer):
            if timer is not None:
                timer.cancel()
        self._publish_diagnostics()
        if not self.done.done():
            self.done.set_result(self.exit_code)

    def published(self) -> dict[str, int]:
        """Messages published so far, per resolved topic."""
        pubs = [p for corner in self._corner_pubs for p in corner.values()]
        pubs += [self._pub_mvel, self._pub_macc, self._pub_diag]
        if self._pub_clock is not None:
            pubs.append(self._pub_clock)
        return {pub.topic_name: pub.count for pub in pubs}

    def finish(self) -> None:
        """Log the statistics once; an unfinished run counts as interrupted."""
        if self._finished:
            return
        self._finished = True
        if self._phase != _DONE and self.context.ok():
            self._complete()
        if self.error:
            print(f'full_vehicle_node: error: {self.error}', file=sys.stderr, flush=True)
            return  # bad input: nothing written
        if self.context.ok():  # let reliable readers (a recorder) take the last samples
            deadline = time.monotonic() + 2.0  # in all, for readers that went away
            pubs = [p for corner in self._corner_pubs for p in corner.values()]
            for pub in (self._pub_diag, self._pub_mvel, self._pub_macc, *pubs,
                        *([self._pub_clock] if self._pub_clock is not None else [])):
                pub.wait_for_all_acked(max(0.0, deadline - time.monotonic()))
        if self.params['stats_file']:
            try:
                Path(self.params['stats_file']).write_text(json.dumps(self.report(), indent=1))
            except OSError as exc:
                self.get_logger().error(f'stats_file: {exc}')
        r = self.report()
        self.get_logger().info(f"{self.params['mode']}: {r['steps']} steps at "
                               f"{r['achieved_rate_hz']:.1f} Hz, worst corner stale "
                               f"{100 * r['stale_fraction_max_corner']:.2f} %, fallback "
                               f"{r['fallback']}")


def main(args: list[str] | None = None) -> int:
    return run_node('full_vehicle_node', lambda context: FullVehicleNode(context=context), args,
                    realtime_options=True, help_params=lambda: FULL_VEHICLE_PARAMS,
                    description=__doc__.strip().splitlines()[0])


if __name__ == '__main__':
    sys.exit(main())
