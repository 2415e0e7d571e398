"""The controller node: one control law between the plant's state and the damper.

``ros2 run mr_suspension_control controller_node --ros-args -p law:=fuzzy``

Subscribes ``body/velocity`` and ``damper/state``, pairs them by stamp and
calls the law of :mod:`mr_suspension_control.controllers` once per sample.
A force law (fuzzy, ours) publishes ``damper/force_request`` for the inverse
node; a current law (passive, skyhook) publishes ``damper/current_command``
directly (``y`` = NaN) and the inverse node stays idle. Every answer carries
the stamp of the sample it answers. Contract: :mod:`mr_damper_plant.contract`.

Gains default to the shipped grey-wolf-tuned file (``gains_yaml`` /
``gains_profile``, read by :mod:`.gains`); parameters given on the command
line or in a ``--params-file`` win. A whole sample whose stamp goes backwards
(or a realtime gap longer than ``reset_gap_s``) means the plant restarted: the
law is reset. A repeated sample (a lockstep plant resending) gets the cached
answer again. Bad values (``dropped``) and lone messages with stamps from the
past or the future (``unmatched``) are refused, counted and logged
(throttled). ``fault_drop_fraction`` / ``fault_delay_ms`` / ``fault_seed``
inject faults on the answers, for tests only (default off;
:class:`mr_damper_plant.contract.FaultInjector`).
"""
from __future__ import annotations

import math
import sys
from typing import Any

import numpy as np
from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from mr_damper_plant import contract as c
from mr_damper_plant.answering import ANSWERING_PARAMS, AnsweringNode
from mr_damper_plant.damper import BoucWenDamper
from mr_damper_plant.params import ParameterError, load_damper

from .controllers import make_controller
from .node_params import NODE_LAWS, tuned_defaults

__all__ = ['ControllerNode', 'main']

_POS = (1e-6, 1e4)


def _first_params() -> tuple[c.Param, ...]:
    return (
        c.Param('law', 'fuzzy', 'control law', choices=NODE_LAWS),
        c.Param('gains_yaml', '', "tuned gains file ('' = the shipped config/tuned_gains.yaml)"),
        c.Param('gains_profile', '', "profile of the gains file ('' = its default_profile)"),
        c.Param('damper_yaml', '', "damper parameter file ('' = the shipped one)"),
    )


def _gain_params(d: Any) -> tuple[c.Param, ...]:
    ratio = d.installation_ratio if d.installation_ratio is not None else 1.0
    return (
        c.Param('on_current_A', d.gain('skyhook', 'on_current_A'),
                'skyhook: current when V_s V_rel >= 0 (A)', range=(0.0, 100.0)),
        c.Param('K_a', d.gain('fuzzy', 'K_a'), 'fuzzy: body-velocity quantisation factor',
                range=_POS),
        c.Param('K_v', d.gain('fuzzy', 'K_v'), 'fuzzy: relative-velocity quantisation factor',
                range=_POS),
        c.Param('K_u', d.gain('fuzzy', 'K_u'), 'fuzzy: output scale factor', range=_POS),
        c.Param('skyhook_damping_N_s_per_m', d.gain('fuzzy', 'skyhook_damping_N_s_per_m'),
                'fuzzy: skyhook damping c_sky (N s/m)', range=(1e-3, 1e6)),
        c.Param('ours_skyhook_damping_N_s_per_m', d.gain('ours', 'skyhook_damping_N_s_per_m'),
                'ours: skyhook damping (N s/m)', range=(0.0, 1e6)),
        c.Param('ours_groundhook_damping_N_s_per_m',
                d.gain('ours', 'groundhook_damping_N_s_per_m'),
                'ours: groundhook damping (N s/m)', range=(0.0, 1e6)),
        c.Param('installation_ratio', float(ratio), "ours: the plant's damper installation ratio",
                range=(1e-3, 5.0)),
    ) + ANSWERING_PARAMS


class ControllerNode(AnsweringNode):
    """The controller as a node. Extra kwargs go to ``Node`` (context, parameter_overrides)."""

    hardware_id = 'mr_suspension_control'
    pair_label = 'body/velocity + damper/state'

    def __init__(self, node_name: str = 'controller_node', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        first = c.declare_parameters(self, _first_params())
        try:
            defaults = tuned_defaults(c.existing_file('gains_yaml', first['gains_yaml']),
                                      first['gains_profile'] or None)
        except ParameterError as exc:
            raise c.NodeParameterError(f"parameter 'gains_yaml'/'gains_profile': {exc}") from None
        p = {**first, **c.declare_parameters(self, _gain_params(defaults))}
        c.check_unknown_parameters(self)
        self.params = p
        try:
            damper = BoucWenDamper(load_damper(c.existing_file('damper_yaml', p['damper_yaml'])))
        except ParameterError as exc:
            raise c.NodeParameterError(f"parameter 'damper_yaml': {exc}") from None
        self.current_max_A = damper.current_max_A
        law = p['law']
        gains: dict[str, float] = {}
        if law == 'skyhook':
            if p['on_current_A'] > self.current_max_A:
                raise c.NodeParameterError(
                    f"parameter 'on_current_A' = {p['on_current_A']!r} is not allowed: in "
                    f'[0.0, {self.current_max_A}] (I_max of the damper)')
            gains = {'on_current_A': p['on_current_A']}
        elif law == 'fuzzy':
            gains = {k: p[k] for k in ('K_a', 'K_v', 'K_u', 'skyhook_damping_N_s_per_m')}
        elif law == 'ours':
            gains = {'skyhook_damping_N_s_per_m': p['ours_skyhook_damping_N_s_per_m'],
                     'groundhook_damping_N_s_per_m': p['ours_groundhook_damping_N_s_per_m'],
                     'installation_ratio': p['installation_ratio']}
        self.law = make_controller(law, damper, **gains)
        # Load the compiled law now: its first call would otherwise stall the first samples.
        self.law.compute(np.zeros(1), np.zeros(1), np.zeros(1), np.zeros(1))
        self.law.reset()
        self.gains = gains
        self.force_output = self.law.output == 'force'
        self._v = np.zeros(1)
        self._x = np.zeros(1)
        self._rate = np.zeros(1)
        self._f = np.zeros(1)
        if self.force_output:
            self._start_answering(('v', 's'), WrenchStamped, c.FORCE_REQUEST, p)
        else:
            self._start_answering(('v', 's'), Vector3Stamped, c.CURRENT_COMMAND, p)
        self._sub_v = self.create_subscription(TwistStamped, c.BODY_VELOCITY, self._on_velocity,
                                               c.control_qos(), raw=True)
        self._sub_s = self.create_subscription(Vector3Stamped, c.DAMPER_STATE, self._on_state,
                                               c.control_qos(), raw=True)
        self.get_logger().info(f'law {law} ({self.law.output} output) gains {gains}; defaults '
                               f'from {defaults.source}')

    # -- callbacks -------------------------------------------------------------------------
    def _on_velocity(self, data: bytes) -> None:
        stamp, v = c.decode_twist_linear_z(data)
        if not c.within(v, c.LIMITS['body_velocity_m_per_s']):
            self.dropped += 1
            self._refusals.refuse(c.BODY_VELOCITY, f'dropped twist.linear.z = {v!r} m/s: NaN, '
                                  f"inf or beyond +-{c.LIMITS['body_velocity_m_per_s']:g} m/s")
            return
        self._offer('v', stamp, v)

    def _on_state(self, data: bytes) -> None:
        state = self._decode_state(data)
        if state is not None:
            self._offer('s', state[0], state[1:])

    def _reset_state(self) -> None:
        self.law.reset()

    def _answer(self, stamp: int, values: Any) -> Any:
        self._v[0] = values['v']
        self._x[0], self._rate[0], self._f[0] = values['s']
        out = float(self.law.compute(self._v, self._x, self._rate, self._f)[0])
        if self.force_output:
            if not c.within(out, c.LIMITS['force_N']):
                return None
            return c.encode_wrench_force_z(stamp, out)
        if not math.isfinite(out):
            return None
        return c.encode_vector3_stamped(stamp, min(max(out, 0.0), self.current_max_A),
                                        math.nan, 0.0)

    def _report_extra(self) -> dict[str, Any]:
        return {'law': self.params['law'], 'output': self.law.output}


def main(args: list[str] | None = None) -> int:
    return c.run_node('controller_node', lambda context: ControllerNode(context=context), args)


if __name__ == '__main__':
    sys.exit(main())
