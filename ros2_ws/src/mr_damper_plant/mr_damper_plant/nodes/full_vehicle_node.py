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
corner has none it says which (``no controller for corner(s) [...]``): in lockstep one
line and exit 2 (:mod:`mr_common.plant_role`), in realtime a warning and the run starts.
"""
from __future__ import annotations

import sys
import time
from typing import Any

from mr_common import params as cp
from mr_common import topics as t
from mr_common import wire
from mr_common.plant_role import Corner, MAX_COMMAND_PUBLISHERS, Phase, PlantRole
from mr_common.publishing import WAIT_FOR_SUBSCRIBERS
from mr_common.runner import REALTIME_PARAMS, run_node
from mr_common.transport import CountingPublisher
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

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
    MAX_COMMAND_PUBLISHERS,
) + REALTIME_PARAMS


class FullVehicleNode(PlantRole, Node):
    """The full vehicle as a node; parameters :data:`FULL_VEHICLE_PARAMS`."""

    hardware_id = 'mr_damper_plant'

    def __init__(self, node_name: str = 'full_vehicle_node', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        p = cp.declare_parameters(self, FULL_VEHICLE_PARAMS)
        cp.check_unknown_parameters(self)
        if p['stats_file']:  # refused before any work, not after the run
            cp.output_file('stats_file', p['stats_file'], p['overwrite'])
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
        dt_s = 1.0 / p['loop_rate_hz']
        try:
            road = make_two_track_road(p['road'], p['speed_m_per_s'], p['duration_s'],
                                       dt_s, p['seed'], 0.5 * (vp.track_front_m
                                                               + vp.track_rear_m),
                                       vp.wheelbase_m)
        except ValueError as exc:
            raise cp.NodeParameterError(f"parameter 'duration_s': {exc}") from None
        self._road = road.T.tolist()  # per sample, four floats
        self.car = FullVehicle(vp, dampers, batch=1, dt_s=dt_s)
        self.vehicle = vp
        self.car.step_one((0.0,) * 4, self._road[0], self._road[1])  # compile now
        self.car.measure_one()
        self.car.reset()
        self._k = 0
        self.warmup_samples = 0  # realtime: republications of sample 0 before every answer
        self._first_answer_ns = int(p['first_answer_timeout_s'] * 1e9)
        modal = {topic.name: topic for topic in t.MODAL_TOPICS}
        self._pub_mvel = CountingPublisher(self, modal[MODAL_VELOCITY].msg_type, MODAL_VELOCITY)
        self._pub_macc = CountingPublisher(self, modal[MODAL_ACCELERATION].msg_type,
                                           MODAL_ACCELERATION)
        self._start_plant_role(p, n_steps=road.shape[1] - 1, dt_s=dt_s,
                               current_max_A=self.current_max, corners=CORNERS,
                               clock_owner=True,
                               extra_publishers=(self._pub_mvel, self._pub_macc))
        raw = self.raw_codec
        self._send_mvel, self._send_macc = (
            (pub.raw_sender() if raw else pub.publish) for pub in (self._pub_mvel,
                                                                   self._pub_macc))
        self._currents = [p['failsafe_current_A']] * 4
        self._timer = (None if self.lockstep else
                       self.create_timer(dt_s, self._tick,
                                         clock=Clock(clock_type=ClockType.STEADY_TIME)))
        self.get_logger().info(
            f"{p['mode']} at {p['loop_rate_hz']:g} Hz, {self.n_steps} steps on {p['road']} at "
            f"{p['speed_m_per_s']:g} m/s, seed {p['seed']}; waiting for all four corners")

    def missing_corners(self) -> list[str]:
        """Corners whose damper/state lacks subscribers or whose command has no publisher."""
        return [c.name for c in self._missing()]

    # -- the loop --------------------------------------------------------------------------
    def _begin(self) -> None:
        if self.lockstep:
            self._publish_clock(0)
            self._publish_sample(0)

    def _publish_sample(self, stamp: int) -> None:
        m = self.car.measure_one()
        self._last_stamp = stamp
        now = time.monotonic_ns()
        velocity, stroke, rate, force = m.body_velocity, m.stroke, m.stroke_rate, m.damper_force
        accel, load = m.body_acceleration, m.tire_load
        for c in self.corners:
            i = c.index
            self._publish_corner(c, stamp, velocity[i], stroke[i], rate[i], force[i],
                                 accel[i], load[i])
            (c.gate if self.lockstep else c.hold).sample_sent(stamp, now)
        heave, pitch, roll = m.modal_velocity
        self._send_mvel(wire.encode_twist(stamp, 0.0, 0.0, heave, roll, pitch, 0.0))
        heave, pitch, roll = m.modal_acceleration
        self._send_macc(wire.encode_accel(stamp, 0.0, 0.0, heave, roll, pitch, 0.0))

    def _step(self, currents: list[float]) -> None:
        k = self._k
        self.car.step_one(currents, self._road[k], self._road[k + 1])
        self._k = k + 1
        now = time.monotonic_ns()
        for c in self.corners:
            c.stats.stepped(now)

    def _run_over(self) -> bool:
        return self._k >= self.n_steps

    def _answered(self, corner: Corner, current: float, failsafe: bool) -> None:
        self._currents[corner.index] = current
        if self.phase is not Phase.RUNNING or any(c.gate.awaiting for c in self.corners):
            return
        if self._k >= self.n_steps:
            self._complete()
            return
        self._step(self._currents)
        stamp = self._k * self.dt_ns
        self._publish_clock(stamp)
        self._publish_sample(stamp)

    def _tick(self) -> None:
        if self.phase is not Phase.RUNNING:
            return
        now = time.monotonic_ns()
        holds = [c.hold for c in self.corners]
        if (self._last_stamp >= 0 and self._k == 0
                and any(h.command_rx_ns is None for h in holds)
                and now - self._running_ns < self._first_answer_ns):
            # A corner has not answered yet (discovery between the other nodes may still be
            # going on): sample 0 again, with a new stamp; the vehicle does not move.
            self.warmup_samples += 1
        elif self._last_stamp >= 0:
            if self._k >= self.n_steps:
                self._complete()
                return
            self._step([h.current_for_step(now) for h in holds])
        if self._k == 0 and self.corners[0].stats.steps == 0:
            for c in self.corners:  # the rate counts from the loop's first step
                c.stats.started(now)
        self._publish_sample(holds[0].next_stamp(self._clock_ns()))

    # -- reporting and the end -------------------------------------------------------------
    def _report_extra(self) -> dict[str, Any]:
        p = self.params
        vp = self.vehicle
        out: dict[str, Any] = {'vehicle': 'full', 'road': p['road'], 'seed': p['seed'],
                               'speed_m_per_s': p['speed_m_per_s'], 'seat_x_m': vp.seat_x_m,
                               'seat_y_m': vp.seat_y_m, 'warmup_samples': self.warmup_samples}
        for c, ratio in zip(CORNERS, vp.installation_ratio):
            out[f'{c}.installation_ratio'] = ratio
        return out

    def _on_complete(self) -> None:
        if self._timer is not None:
            self._timer.cancel()

    def _summary(self) -> str:
        r = self.report()
        return (f"{self.params['mode']}: {r['steps']} steps at {r['achieved_rate_hz']:.1f} Hz, "
                f"worst corner stale {100 * r['stale_fraction_max_corner']:.2f} %, fallback "
                f"{r['fallback']}")


def main(args: list[str] | None = None) -> int:
    return run_node('full_vehicle_node', lambda context: FullVehicleNode(context=context), args,
                    realtime_options=True, help_params=lambda: FULL_VEHICLE_PARAMS,
                    description=__doc__.strip().splitlines()[0])


if __name__ == '__main__':
    sys.exit(main())
