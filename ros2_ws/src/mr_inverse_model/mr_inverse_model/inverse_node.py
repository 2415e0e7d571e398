# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The inverse node: damper force request -> coil current, through the neural inverse model.

``ros2 run mr_inverse_model inverse_node [--ros-args -p weights:=PATH]``

Subscribes ``damper/state`` (stroke, stroke rate) and ``damper/force_request``,
pairs them by stamp, calls the run-time model of :mod:`mr_inverse_model.runtime`
(default: the shipped Elman weights) and publishes ``damper/current_command``
(``x`` current clamped to [0, I_max], ``y`` the request it answers) with the
stamp of the sample it answers. Contract: :mod:`mr_common.topics`.

For current laws (passive, skyhook) the controller commands the plant
directly and this node receives no requests: it stays idle.

A whole sample whose stamp goes backwards (or a realtime gap over
``reset_gap_s``) means the plant restarted: the Elman context is reset. A
repeated sample (a lockstep plant resending) gets the cached answer, so the
context is not stepped twice. Bad values (``dropped``) and lone messages
with stamps from the past or the future (``unmatched``) are refused, counted
and logged (throttled). ``fault_drop_fraction`` / ``fault_delay_ms`` /
``fault_seed`` inject faults on the answers, for tests only (default off;
:class:`mr_common.faults.FaultInjector`).
"""
from __future__ import annotations

import sys
from typing import Any

from geometry_msgs.msg import Vector3Stamped, WrenchStamped
from mr_common import params as cp
from mr_common import runner
from mr_common import topics as t
from mr_common import transport
from mr_common import wire
from mr_common.answering import ANSWERING_PARAMS, AnsweringNode

__all__ = ['InverseNode', 'INVERSE_PARAMS', 'main']

INVERSE_PARAMS = (
    cp.Param('weights', '', "weight file of the inverse model (stem, .npz or .json; '' = the "
             'shipped Elman model)'),
    cp.Param('current_max_A', 0.0, 'clamp of the output current (A); 0 = the I_max stored with '
             'the weights', range=(0.0, 100.0)),
) + ANSWERING_PARAMS


class InverseNode(AnsweringNode):
    """
    The inverse model as a node.

    ``inverse`` injects a model object (``predict(stroke, rate, force) -> current``,
    ``reset()``) instead of loading ``weights``; extra kwargs go to ``Node``.
    """

    hardware_id = 'mr_inverse_model'
    role = t.ROLE_INVERSE
    pair_label = 'damper/state + damper/force_request'

    def __init__(self, node_name: str = 'inverse_node', inverse: Any = None,
                 **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        p = cp.declare_parameters(self, INVERSE_PARAMS)
        cp.check_unknown_parameters(self)
        self.params = p
        if inverse is None:
            from .runtime import InverseModelError, load_inverse
            path = p['weights'] or None
            try:
                inverse = load_inverse(path)
            except InverseModelError as exc:
                raise cp.NodeParameterError(
                    f"parameter 'weights' = {p['weights']!r} is not allowed: {exc}") from None
            source = path or 'shipped Elman weights'
            if getattr(inverse, 'state_model', None) is not None:
                source += " with the damper's state model"
        else:
            source = type(inverse).__name__
        self.inverse = inverse
        self.inverse.reset()
        i_max = p['current_max_A'] or float(getattr(inverse, 'current_max_A', 0.0) or 0.0)
        if i_max <= 0:
            raise cp.NodeParameterError(
                "parameter 'current_max_A' = 0.0 is not allowed: the model stores no I_max; "
                'give it (A) in (0, 100]')
        self.current_max_A = i_max
        self._start_answering(('s', 'f'), Vector3Stamped, t.CURRENT_COMMAND, p)
        self._sub_s = transport.create_subscription(
            self, Vector3Stamped, t.DAMPER_STATE, self._guard(t.DAMPER_STATE, self._on_state),
            t.control_qos())
        self._sub_f = transport.create_subscription(
            self, WrenchStamped, t.FORCE_REQUEST, self._guard(t.FORCE_REQUEST, self._on_request),
            t.control_qos())
        self.get_logger().info(f'inverse model: {source}; I_max {i_max:g} A')

    def _on_state(self, data: bytes) -> None:
        state = self._decode_state(data)
        if state is not None:
            self._offer('s', state[0], state[1:3])

    def _on_request(self, data: bytes) -> None:
        stamp, f = wire.decode_wrench_force_z(data)
        if not t.within(f, t.LIMITS['force_N']):
            self.dropped += 1
            self._refusals.refuse(t.FORCE_REQUEST, f'dropped wrench.force.z = {f!r} N: NaN, '
                                  f"inf or beyond +-{t.LIMITS['force_N']:g} N")
            return
        self._offer('f', stamp, f)

    def _reset_state(self) -> None:
        self.inverse.reset()

    def _answer(self, stamp: int, values: Any) -> Any:
        stroke, rate = values['s']
        request = values['f']
        current = self.inverse.predict_one(stroke, rate, request)
        if not (current == current):  # NaN
            return None
        return wire.encode_vector3_stamped(stamp, min(max(current, 0.0), self.current_max_A),
                                           request, 0.0)


def main(args: list[str] | None = None) -> int:
    return runner.run_node('inverse_node', lambda context: InverseNode(context=context), args,
                           realtime_options=True, help_params=lambda: INVERSE_PARAMS,
                           description=__doc__.strip().splitlines()[0])


if __name__ == '__main__':
    sys.exit(main())
