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

import math
import sys
import time
from typing import Any

from mr_common import params as cp
from mr_common.plant_role import (Corner, EXIT_RUN_FAILED, MAX_COMMAND_PUBLISHERS, Phase,
                                  PlantRole)
from mr_common.publishing import WAIT_FOR_SUBSCRIBERS
from mr_common.runner import REALTIME_PARAMS, run_node
from rclpy.clock import Clock, ClockType
from rclpy.node import Node

from ..params import load_damper, load_quarter_car, ParameterError
from ..roads import make_road, ROAD_NAMES
from ..spencer import damper_for
from ..spencer_car import quarter_car_for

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
    MAX_COMMAND_PUBLISHERS,
) + REALTIME_PARAMS

_RTT_MEMORY = 512  # realtime: samples whose publish time is kept for the round trip
#: Memory a run holds per sample: the road (array and list of floats) and its round trip.
_BYTES_PER_SAMPLE = 8 + 32 + 8
#: Largest run the plant allocates for (bytes).
MAX_RUN_BYTES = 1 << 30


class PlantNode(PlantRole, Node):
    """The plant as a node; parameters: :data:`PLANT_PARAMS`. Extra kwargs go to ``Node``."""

    hardware_id = 'mr_damper_plant'

    def __init__(self, node_name: str = 'plant_node', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        p = cp.declare_parameters(self, PLANT_PARAMS)
        cp.check_unknown_parameters(self)
        if p['stats_file']:  # refused before any work, not after the run
            cp.output_file('stats_file', p['stats_file'], p['overwrite'])
        try:
            damper = damper_for(load_damper(cp.existing_file('damper_yaml', p['damper_yaml'])))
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
        rate = p['loop_rate_hz']
        dt_s = 1.0 / rate
        try:
            samples = int(round(p['duration_s'] * rate)) + 1
            need = samples * _BYTES_PER_SAMPLE
            if need > MAX_RUN_BYTES:  # refuse before allocating, not with an OOM traceback
                raise ValueError(
                    f"{p['duration_s']:g} s at {rate:g} Hz is {samples} samples, about "
                    f'{need / 2**30:.1f} GiB for the road and the loop records (limit '
                    f'{MAX_RUN_BYTES / 2**30:.0f} GiB); run shorter or slower, or in parts')
            road = make_road(p['road'], p['speed_m_per_s'], p['duration_s'], dt_s, p['seed'])
        except ValueError as exc:
            raise cp.NodeParameterError(f"parameter 'duration_s': {exc}") from None
        self.installation_ratio = car_params.installation_ratio
        self.car = quarter_car_for(car_params, damper, batch=1, dt_s=dt_s, backend='numba')
        self.car.reset(road[0])
        self._road = road.tolist()  # floats: the one-sample path takes no arrays
        self._k = 0
        # Load/compile the kernels now, not in the first tick (that took ~0.6 s).
        scratch = quarter_car_for(car_params, damper, batch=1, dt_s=dt_s, backend='numba')
        scratch.measure_one()
        scratch.step_measure_one(0.0, road[0], road[1])
        # Two namespaced lockstep plants both publishing /clock interleaved two simulated
        # times (673 backward jumps in a recording): one owner only, the root namespace's.
        owner = (p['publish_clock'] == 'true'
                 or (p['publish_clock'] == 'auto' and self.get_namespace() == '/'))
        self._start_plant_role(p, n_steps=road.size - 1, dt_s=dt_s,
                               current_max_A=(self.current_max_A,), clock_owner=owner,
                               rtt_memory=_RTT_MEMORY)
        self.publishes_clock = self._pub_clock is not None
        self._corner = self.corners[0]
        self._measured: Any = None  # the measurement of the state the last step reached
        self.diverged_at: int | None = None
        self.warmup_samples = 0  # realtime: republications of sample 0 before the first answer
        self._first_answer_ns = int(p['first_answer_timeout_s'] * 1e9)
        self._timer = (None if self.lockstep else
                       self.create_timer(dt_s, self._tick,
                                         clock=Clock(clock_type=ClockType.STEADY_TIME)))
        self.get_logger().info(
            f"{p['mode']} at {rate:g} Hz, {self.n_steps} steps ({p['duration_s']:g} s) on "
            f"{p['road']} at {p['speed_m_per_s']:g} m/s, seed {p['seed']}, installation ratio "
            f'{self.installation_ratio:g}; waiting for {p["min_subscribers"]} subscriber(s)')

    # -- the loop --------------------------------------------------------------------------
    def _begin(self) -> None:
        if self.lockstep:
            self._publish_clock(0)
            self._publish_sample(0)
            self.gate.sample_sent(0, time.monotonic_ns())
        # realtime: the next tick publishes sample 0

    def _publish_sample(self, stamp: int) -> None:
        m = self._measured
        if m is None:
            m = self.car.measure_one()
        self._measured = None
        self._last_stamp = stamp
        self._publish_corner(self._corner, stamp, m.body_velocity, m.stroke, m.stroke_rate,
                             m.damper_force, m.body_acceleration, m.tire_load)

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
        self._fail(EXIT_RUN_FAILED,
                   f'the plant state became non-finite at step {step} '
                   f'({self.car.state[:, 0].tolist()}); fail-safe current applied, run '
                   'stopped: check the vehicle and damper files')

    def _run_over(self) -> bool:
        return self._k >= self.n_steps

    def _answered(self, corner: Corner, current: float, failsafe: bool) -> None:
        if self._k >= self.n_steps:
            self._complete()
            return
        self._step(current)
        if self.phase is not Phase.RUNNING:  # the state diverged
            return
        stamp = self._k * self.dt_ns
        self._publish_clock(stamp)
        self._publish_sample(stamp)
        self.gate.sample_sent(stamp, time.monotonic_ns())

    def _tick(self) -> None:
        if self.phase is not Phase.RUNNING:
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
            if self.phase is not Phase.RUNNING:  # the state diverged
                return
        if self._k == 0 and self.stats.steps == 0:
            self.stats.started(now)  # the rate counts from the loop's first step
        stamp = self.hold.next_stamp(self._clock_ns())
        self._publish_sample(stamp)
        self.hold.sample_sent(stamp, time.monotonic_ns())

    # -- reporting and the end -------------------------------------------------------------
    def _report_extra(self) -> dict[str, Any]:
        p = self.params
        return {'installation_ratio': self.installation_ratio, 'road': p['road'],
                'speed_m_per_s': p['speed_m_per_s'], 'seed': p['seed'],
                'current_max_A': self.current_max_A, 'warmup_samples': self.warmup_samples,
                'diverged_at_step': -1 if self.diverged_at is None else self.diverged_at}

    def _on_complete(self) -> None:
        if self._timer is not None:
            self._timer.cancel()


def main(args: list[str] | None = None) -> int:
    return run_node('plant_node', lambda context: PlantNode(context=context), args,
                    realtime_options=True, help_params=lambda: PLANT_PARAMS,
                    description=__doc__.strip().splitlines()[0])


if __name__ == '__main__':
    sys.exit(main())
