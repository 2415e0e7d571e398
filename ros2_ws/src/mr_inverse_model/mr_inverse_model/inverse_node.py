"""The inverse node: damper force request -> coil current, through the neural inverse model.

``ros2 run mr_inverse_model inverse_node [--ros-args -p weights:=PATH]``

Subscribes ``damper/state`` (stroke, stroke rate) and ``damper/force_request``,
pairs them by stamp, calls the run-time model of :mod:`mr_inverse_model.runtime`
(default: the shipped Elman weights) and publishes ``damper/current_command``
(``x`` current clamped to [0, I_max], ``y`` the request it answers) with the
stamp of the sample it answers. Contract: :mod:`mr_damper_plant.contract`.

For current laws (passive, skyhook) the controller commands the plant
directly and this node receives no requests: it stays idle.

A whole sample whose stamp goes backwards (or a realtime gap over
``reset_gap_s``) means the plant restarted: the Elman context is reset. A
repeated sample (a lockstep plant resending) gets the cached answer, so the
context is not stepped twice. Bad values (``dropped``) and lone messages
with stamps from the past or the future (``unmatched``) are refused, counted
and logged (throttled). ``fault_drop_fraction`` / ``fault_delay_ms`` /
``fault_seed`` inject faults on the answers, for tests only (default off;
:class:`mr_damper_plant.contract.FaultInjector`).
"""
from __future__ import annotations

import sys
from typing import Any

import numpy as np
from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.task import Future

from mr_damper_plant import contract as c

__all__ = ['InverseNode', 'INVERSE_PARAMS', 'main']

INVERSE_PARAMS = (
    c.Param('weights', '', "weight file of the inverse model (stem, .npz or .json; '' = the "
            'shipped Elman model)'),
    c.Param('current_max_A', 0.0, 'clamp of the output current (A); 0 = the I_max stored with '
            'the weights', range=(0.0, 100.0)),
    c.Param('reset_gap_s', 0.5, 'a stamp gap longer than this (s) means the plant restarted',
            range=(1e-3, 3600.0)),
    c.Param('diagnostics_period_s', 1.0, 'period of the diagnostics report (s)',
            range=(0.05, 3600.0)),
) + c.FAULT_PARAMS


class InverseNode(Node):
    """The inverse model as a node.

    ``inverse`` injects a model object (``predict(stroke, rate, force) -> current``,
    ``reset()``) instead of loading ``weights``; extra kwargs go to ``Node``.
    """

    def __init__(self, node_name: str = 'inverse_node', inverse: Any = None,
                 **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        p = c.declare_parameters(self, INVERSE_PARAMS)
        c.check_unknown_parameters(self)
        self.params = p
        if inverse is None:
            from .runtime import InverseModelError, load_inverse
            path = p['weights'] or None
            try:
                inverse = load_inverse(path)
            except InverseModelError as exc:
                raise c.NodeParameterError(
                    f"parameter 'weights' = {p['weights']!r} is not allowed: {exc}") from None
            source = path or 'shipped Elman weights'
        else:
            source = type(inverse).__name__
        self.inverse = inverse
        self.inverse.reset()
        i_max = p['current_max_A'] or float(getattr(inverse, 'current_max_A', 0.0) or 0.0)
        if i_max <= 0:
            raise c.NodeParameterError(
                "parameter 'current_max_A' = 0.0 is not allowed: the model stores no I_max; "
                'give it (A) in (0, 100]')
        self.current_max_A = i_max
        self._x = np.zeros(1)
        self._rate = np.zeros(1)
        self._f = np.zeros(1)
        self.join = c.StampJoin(('s', 'f'), reset_gap_ns=int(p['reset_gap_s'] * 1e9))
        self.answered = 0
        self.dropped = 0
        self.bad_output = 0
        self.repeats = 0
        self.resets = 0

        self.raw_codec = c.raw_codec_ok()
        self._msg: Any = None  # the last answer, as sent (republished for a repeat)
        self._pub = c.CountingPublisher(self, Vector3Stamped, c.CURRENT_COMMAND)
        self.faults = c.FaultInjector(self, self._pub.publish, p['fault_drop_fraction'],
                                      p['fault_delay_ms'], p['fault_seed'])
        self._send = self.faults.publish if self.faults.active else self._pub.publish
        self._refusals = c.Refusals(self.get_logger())
        self._unmatched_seen = 0
        self._pub_diag = c.CountingPublisher(self, c.TOPIC_BY_NAME[c.DIAGNOSTICS].msg_type,
                                             c.DIAGNOSTICS)
        self._sub_s = self.create_subscription(Vector3Stamped, c.DAMPER_STATE, self._on_state,
                                               c.control_qos(), raw=True)
        self._sub_f = self.create_subscription(WrenchStamped, c.FORCE_REQUEST, self._on_request,
                                               c.control_qos(), raw=True)
        self._diag_timer = self.create_timer(p['diagnostics_period_s'], self.publish_diagnostics,
                                             clock=Clock(clock_type=ClockType.STEADY_TIME))
        self.done = Future()  # runs until stopped
        self.get_logger().info(f'inverse model: {source}; I_max {i_max:g} A')

    def _on_state(self, data: bytes) -> None:
        stamp, x, rate, force = c.decode_vector3_stamped(data)
        if not (c.within(x, c.LIMITS['stroke_m'])
                and c.within(rate, c.LIMITS['stroke_rate_m_per_s'])
                and c.within(force, c.LIMITS['force_N'])):
            self.dropped += 1
            self._refusals.refuse(c.DAMPER_STATE, f'dropped (x, y, z) = ({x!r}, {rate!r}, '
                                  f'{force!r}): NaN, inf or beyond the contract limits')
            return
        self._offer('s', stamp, (x, rate))

    def _on_request(self, data: bytes) -> None:
        stamp, f = c.decode_wrench_force_z(data)
        if not c.within(f, c.LIMITS['force_N']):
            self.dropped += 1
            self._refusals.refuse(c.FORCE_REQUEST, f'dropped wrench.force.z = {f!r} N: NaN, '
                                  f"inf or beyond +-{c.LIMITS['force_N']:g} N")
            return
        self._offer('f', stamp, f)

    def _offer(self, slot: str, stamp: int, value: Any) -> None:
        join = self.join
        joined = join.offer(slot, stamp, value)
        if join.unmatched != self._unmatched_seen:
            self._unmatched_seen = join.unmatched
            self._refusals.refuse('damper/state + damper/force_request (unmatched)',
                                  'dropped a message whose stamp pairs with no sample (from '
                                  'the past or the future)')
        if joined is None:
            return
        if joined.repeat:
            if self.answered:
                self.repeats += 1
                self._send(self._msg)
            return
        if joined.restarted:
            self.resets += 1
            self.inverse.reset()
        self._x[0], self._rate[0] = joined.values['s']
        request = joined.values['f']
        self._f[0] = request
        current = float(self.inverse.predict(self._x, self._rate, self._f)[0])
        if not (current == current):  # NaN: never passed on
            self.bad_output += 1
            return
        self._msg = c.encode_vector3_stamped(stamp, min(max(current, 0.0), self.current_max_A),
                                             request, 0.0)
        self._send(self._msg)
        self.answered += 1

    def report(self) -> dict[str, Any]:
        return {'answered': self.answered, 'dropped': self.dropped,
                'unmatched': self.join.unmatched, 'bad_output': self.bad_output,
                'repeats': self.repeats, 'resets': self.resets, **self.faults.report(),
                c.PUBLISHED_PREFIX + self._pub.topic_name: self._pub.count}

    def publish_diagnostics(self) -> None:
        if not self.context.ok():
            return
        status = c.diagnostic_status(self.get_fully_qualified_name(), 'mr_inverse_model',
                                     self.report())
        self._pub_diag.publish(c.diagnostic_array(self.get_clock().now().to_msg(), [status]))

    def stop_reporting(self) -> None:
        self._diag_timer.cancel()

    def published(self) -> dict[str, int]:
        """Messages published so far, per resolved topic."""
        return {pub.topic_name: pub.count for pub in (self._pub, self._pub_diag)}

    def finish(self) -> None:
        self.get_logger().info(
            f'answered {self.answered}, dropped {self.dropped}, bad output {self.bad_output}, '
            f'repeats {self.repeats}, resets {self.resets}')


def main(args: list[str] | None = None) -> int:
    return c.run_node('inverse_node', lambda context: InverseNode(context=context), args)


if __name__ == '__main__':
    sys.exit(main())
