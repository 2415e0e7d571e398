# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The modal controller node: one central law for all four corners.

``ros2 run mr_suspension_control modal_controller_node``

Reads every corner's ``<corner>/body/velocity`` and ``<corner>/damper/state``, and when
all eight messages of plant sample k are in, computes the four damper force requests of
the heave/pitch/roll skyhook (:func:`mr_suspension_control.laws.modal.modal_forces_kernel`,
each inside its damper's quasi-static band) and publishes ``<corner>/damper/force_request``
stamped k. Each goes through that corner's inverse node (under ``-r __ns:=/<corner>``) to
``<corner>/damper/current_command``. A sample received again (a lockstep plant resending)
is answered from the cache. Gains: the registry's ``VEHICLE_LAWS['modal_skyhook']``
(``modal_skyhook.<gain>`` parameters).
"""
from __future__ import annotations

import sys
from typing import Any

from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from mr_common import diagnostics as diag
from mr_common import params as cp
from mr_common import topics as t
from mr_common import transport
from mr_common import wire
from mr_common.publishing import diagnostics_publisher
from mr_common.runner import REALTIME_PARAMS, run_node
from mr_common.transport import CountingPublisher
from mr_damper_plant.full_vehicle import CORNERS, load_corner_dampers, load_full_vehicle
from mr_damper_plant.params import ParameterError
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future

from ..laws import kernels as lk
from ..laws.modal import modal_forces_kernel, modal_matrices
from ..laws.registry import VEHICLE_LAWS

__all__ = ['ModalControllerNode', 'main']

LAW = VEHICLE_LAWS['modal_skyhook']
MODAL_PARAMS = (
    cp.Param('full_vehicle_yaml', '', "full-vehicle file ('' = the shipped one)"),
    cp.Param('diagnostics_period_s', 1.0, 'diagnostics period (s)', range=(0.05, 3600.0)),
) + tuple(cp.Param(LAW.parameter_name(g.name), g.default, g.description, range=g.range)
          for g in LAW.gains) + REALTIME_PARAMS


class ModalControllerNode(Node):
    """Central modal skyhook; parameters :data:`MODAL_PARAMS`."""

    def __init__(self, node_name: str = 'modal_controller_node', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        p = cp.declare_parameters(self, MODAL_PARAMS)
        cp.check_unknown_parameters(self)
        try:
            vp = load_full_vehicle(cp.existing_file('full_vehicle_yaml', p['full_vehicle_yaml']))
            dampers = load_corner_dampers(vp)
        except ParameterError as exc:
            raise cp.NodeParameterError(f"parameter 'full_vehicle_yaml': {exc}") from None
        _, self.estimator, self.spreader = modal_matrices(vp.lever_x(), vp.lever_y())
        self.ratio = np.array(vp.installation_ratio)
        self.bands = np.stack([lk.band_vector(d) for d in dampers])
        self.gains = np.array([p[LAW.parameter_name(g)] for g in LAW.gain_names])
        self._v = np.zeros(4)
        self._x = np.zeros(4)
        self._r = np.zeros(4)
        self._out = np.zeros(4)
        modal_forces_kernel(self._v, self._x, self._r, self.gains, self.estimator,
                            self.spreader, self.ratio, self.bands, self._out)  # compile now
        self._stamp_v = [-1] * 4
        self._stamp_s = [-1] * 4
        self._answered = -1
        self._cache: list[Any] = [None] * 4
        self.answers = 0
        self.repeats = 0
        self.malformed = 0
        self._refusals = diag.Refusals(self.get_logger())
        self._pubs = [CountingPublisher(self, WrenchStamped, f'{c}/{t.FORCE_REQUEST}')
                      for c in CORNERS]
        self._send = [pub.raw_sender() if wire.raw_codec_ok() else pub.publish
                      for pub in self._pubs]  # the raw sender: half the cost of publish()
        self._pub_diag = diagnostics_publisher(self)
        self._subs = []
        for i, c in enumerate(CORNERS):
            self._subs.append(transport.create_subscription(
                self, TwistStamped, f'{c}/{t.BODY_VELOCITY}',
                wire.guarded(lambda d, i=i: self._on_velocity(i, d), self._malformed),
                t.control_qos()))
            self._subs.append(transport.create_subscription(
                self, Vector3Stamped, f'{c}/{t.DAMPER_STATE}',
                wire.guarded(lambda d, i=i: self._on_state(i, d), self._malformed),
                t.control_qos()))
        self.done = Future()  # never set: the node runs until stopped
        self._diag_timer = self.create_timer(p['diagnostics_period_s'], self.publish_diagnostics,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))

    def _malformed(self, exc: wire.MalformedMessage) -> None:
        self.malformed += 1
        self._refusals.refuse('corner input (malformed)', f'dropped: {exc}')

    def _on_velocity(self, i: int, data: bytes) -> None:
        stamp, v = wire.decode_twist_linear_z(data)
        self._v[i] = v
        self._stamp_v[i] = stamp
        self._try(stamp)

    def _on_state(self, i: int, data: bytes) -> None:
        stamp, x, rate, _force = wire.decode_vector3_stamped(data)
        self._x[i] = x
        self._r[i] = rate
        self._stamp_s[i] = stamp
        self._try(stamp)

    def _try(self, stamp: int) -> None:
        if stamp == self._answered:
            if all(s == stamp for s in self._stamp_v + self._stamp_s):
                self.repeats += 1  # a resend: answer from the cache once all eight are in
                for send, msg in zip(self._send, self._cache):
                    send(msg)
            return
        if not all(s == stamp for s in self._stamp_v + self._stamp_s):
            return
        modal_forces_kernel(self._v, self._x, self._r, self.gains, self.estimator,
                            self.spreader, self.ratio, self.bands, self._out)
        self._answered = stamp
        self.answers += 1
        out, cache = self._out.tolist(), self._cache
        for i, send in enumerate(self._send):
            cache[i] = wire.encode_wrench_force_z(stamp, out[i])
            send(cache[i])
        self._stamp_v = [-1] * 4  # a resend has to bring all eight again
        self._stamp_s = [-1] * 4

    def report(self) -> dict[str, Any]:
        return {diag.ROLE_KEY: t.ROLE_CONTROLLER, 'law': LAW.name, 'answers': self.answers,
                'repeats': self.repeats, 'malformed': self.malformed,
                **{LAW.parameter_name(g): float(v) for g, v in zip(LAW.gain_names, self.gains)}}

    def publish_diagnostics(self) -> None:
        if not self.context.ok():
            return
        status = diag.diagnostic_status(self.get_fully_qualified_name(),
                                        'mr_suspension_control', self.report(),
                                        message='running')
        self._pub_diag.publish(diag.diagnostic_array(self.get_clock().now().to_msg(), [status]))

    def stop_reporting(self) -> None:
        self._diag_timer.cancel()

    def published(self) -> dict[str, int]:
        return {p.topic_name: p.count for p in (*self._pubs, self._pub_diag)}


def main(args: list[str] | None = None) -> int:
    return run_node('modal_controller_node',
                    lambda context: ModalControllerNode(context=context), args,
                    realtime_options=True, help_params=lambda: MODAL_PARAMS,
                    description=__doc__.strip().splitlines()[0])


if __name__ == '__main__':
    sys.exit(main())
