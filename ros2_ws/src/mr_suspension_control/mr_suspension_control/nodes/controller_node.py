# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The controller node: one control law between the plant's state and the damper.

``ros2 run mr_suspension_control controller_node --ros-args -p law:=fuzzy``

Subscribes ``body/velocity`` and ``damper/state``, pairs them by stamp and
calls the law of :mod:`mr_suspension_control.laws.controllers` once per sample.
A force law (fuzzy, band_skyhook) publishes ``damper/force_request`` for the inverse
node; a current law (passive, skyhook) publishes ``damper/current_command``
directly (``y`` = NaN) and the inverse node stays idle. Every answer carries
the stamp of the sample it answers. Contract: :mod:`mr_common.topics`.

Gains default to the shipped grey-wolf-tuned file (``gains_yaml`` /
``gains_profile``, read by :mod:`.gains`); parameters given on the command
line or in a ``--params-file`` win. A whole sample whose stamp goes backwards
(or a realtime gap longer than ``reset_gap_s``) means the plant restarted: the
law is reset. A repeated sample (a lockstep plant resending) gets the cached
answer again. Bad values (``dropped``) and lone messages with stamps from the
past or the future (``unmatched``) are refused, counted and logged
(throttled). ``fault_drop_fraction`` / ``fault_delay_ms`` / ``fault_seed``
inject faults on the answers, for tests only (default off;
:class:`mr_common.faults.FaultInjector`).
"""
from __future__ import annotations

import math
import sys
import time
from typing import Any

from geometry_msgs.msg import TwistStamped, Vector3Stamped, WrenchStamped
from mr_common import params as cp
from mr_common import runner
from mr_common import topics as t
from mr_common import transport
from mr_common import wire
from mr_common.answering import ANSWERING_PARAMS, AnsweringNode
from mr_damper_plant.params import load_damper, ParameterError
from mr_damper_plant.spencer import damper_for

from ..laws.gains import tuned_defaults
from ..laws.registry import ALIASES, get_law, LAWS, NODE_LAWS

__all__ = ['ControllerNode', 'main', 'gain_parameters']


def _first_params() -> tuple[cp.Param, ...]:
    return (
        cp.Param('law', 'fuzzy', 'control law (registry: mr_suspension_control.laws.registry)',
                 choices=NODE_LAWS + tuple(ALIASES)),
        cp.Param('gains_yaml', '', "tuned gains file ('' = the shipped config/tuned_gains.yaml)"),
        cp.Param('gains_profile', '', "profile of the gains file ('' = its default_profile)"),
        cp.Param('damper_yaml', '', "damper parameter file ('' = the shipped one)"),
    )


def gain_parameters(d: Any) -> tuple[cp.Param, ...]:
    """``<law>.<gain>`` for every gain of every node law, defaults from the gains file ``d``."""
    ratio = d.installation_ratio if d.installation_ratio is not None else 1.0
    # Gains may change while the node runs (ros2 param set): applied at the next sample.
    params = [cp.Param(LAWS[name].parameter_name(g.name), d.gain(name, g.name),
                       f'{name}: {g.description}', range=g.range, read_only=False)
              for name in NODE_LAWS for g in LAWS[name].gains]
    params.append(cp.Param('installation_ratio', float(ratio), "the plant's damper installation "
                           'ratio (laws that convert between body and damper)',
                           range=(1e-3, 5.0)))
    return tuple(params) + ANSWERING_PARAMS


class ControllerNode(AnsweringNode):
    """The controller as a node. Extra kwargs go to ``Node`` (context, parameter_overrides)."""

    hardware_id = 'mr_suspension_control'
    role = t.ROLE_CONTROLLER
    pair_label = 'body/velocity + damper/state'

    def __init__(self, node_name: str = 'controller_node', **kwargs: Any) -> None:
        super().__init__(node_name, **kwargs)
        first = cp.declare_parameters(self, _first_params())
        try:
            defaults = tuned_defaults(cp.existing_file('gains_yaml', first['gains_yaml']),
                                      first['gains_profile'] or None)
        except ParameterError as exc:
            raise cp.NodeParameterError(f"parameter 'gains_yaml'/'gains_profile': {exc}") from None
        p = {**first, **cp.declare_parameters(self, gain_parameters(defaults))}
        cp.check_unknown_parameters(self)
        self.params = p
        try:
            damper = damper_for(load_damper(cp.existing_file('damper_yaml', p['damper_yaml'])))
        except ParameterError as exc:
            raise cp.NodeParameterError(f"parameter 'damper_yaml': {exc}") from None
        self.current_max_A = damper.current_max_A
        law = get_law(p['law'])
        gains = {g: p[law.parameter_name(g)] for g in law.gain_names}
        if law.name == 'skyhook' and gains['on_current_A'] > self.current_max_A:
            raise cp.NodeParameterError(
                f"parameter '{law.parameter_name('on_current_A')}' = "
                f"{gains['on_current_A']!r} is not allowed: in [0.0, {self.current_max_A}] "
                '(I_max of the damper)')
        self._damper = damper
        self._entry = law
        self.law = law.make(damper, installation_ratio=p['installation_ratio'], **gains)
        # Load the compiled law now: its first call would otherwise stall the first samples.
        self.law.compute_one(0.0, 0.0, 0.0)
        self.law.reset()
        self.gains = gains
        self.gain_updates = 0
        self.gain_sets = 0       #: gain changes accepted (ros2 param set, Foxglove)
        self.gain_sets_merged = 0  #: of those, superseded before they were applied
        self._pending: dict[str, float] = {}
        # Live changes are applied at most once per diagnostics period: a law rebuilt at
        # every sample (parameter sets at 1 kHz) took stale commands from 6.6 % to 63 %.
        self._apply_period_ns = int(p['diagnostics_period_s'] * 1e9)
        self._applied_ns: int | None = None
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self.force_output = law.force
        if self.force_output:
            self._start_answering(('v', 's'), WrenchStamped, t.FORCE_REQUEST, p)
        else:
            self._start_answering(('v', 's'), Vector3Stamped, t.CURRENT_COMMAND, p)
        self._sub_v = transport.create_subscription(
            self, TwistStamped, t.BODY_VELOCITY, self._guard(t.BODY_VELOCITY, self._on_velocity),
            t.control_qos())
        self._sub_s = transport.create_subscription(
            self, Vector3Stamped, t.DAMPER_STATE, self._guard(t.DAMPER_STATE, self._on_state),
            t.control_qos())
        self.get_logger().info(f'law {law.name} ({law.output} output) gains {gains}; defaults '
                               f'from {defaults.source}')

    # -- callbacks -------------------------------------------------------------------------
    def _on_velocity(self, data: bytes) -> None:
        stamp, v = wire.decode_twist_linear_z(data)
        if not t.within(v, t.LIMITS['body_velocity_m_per_s']):
            self.dropped += 1
            self._refusals.refuse(t.BODY_VELOCITY, f'dropped twist.linear.z = {v!r} m/s: NaN, '
                                  f"inf or beyond +-{t.LIMITS['body_velocity_m_per_s']:g} m/s")
            return
        self._offer('v', stamp, v)

    def _on_state(self, data: bytes) -> None:
        state = self._decode_state(data)
        if state is not None:
            self._offer('s', state[0], state[1:])

    def _reset_state(self) -> None:
        self.law.reset()

    # -- live gains ------------------------------------------------------------------------
    def _on_set_parameters(self, params: list) -> Any:
        """Validate new gains (ranges are rclpy's, from the descriptors) and stage them."""
        from rcl_interfaces.msg import SetParametersResult
        staged = {}
        for param in params:
            law_name, _, gain = param.name.partition('.')
            if law_name not in LAWS or gain not in LAWS[law_name].gain_names:
                continue  # not a gain: rclpy's read-only and range checks apply
            value = param.value
            if isinstance(value, int) and not isinstance(value, bool):
                value = float(value)
            if not isinstance(value, float) or not math.isfinite(value):
                return SetParametersResult(successful=False,
                                           reason=f'{param.name} must be a finite number')
            if gain == 'on_current_A' and value > self.current_max_A:
                return SetParametersResult(
                    successful=False, reason=f'{param.name} = {value!r} is beyond I_max = '
                    f'{self.current_max_A:g} A of the damper')
            if law_name == self._entry.name:
                staged[gain] = value
        self.gain_sets += len(staged)
        self.gain_sets_merged += sum(1 for gain in staged if gain in self._pending)
        self._pending.update(staged)  # applied between two samples, in _answer
        return SetParametersResult(successful=True)

    def _apply_pending(self) -> None:
        now = time.monotonic_ns()
        if self._applied_ns is not None and now - self._applied_ns < self._apply_period_ns:
            return  # the newest value of each gain waits for the next period
        self._applied_ns = now
        gains = {**self.gains, **self._pending}
        self._pending = {}
        if gains == self.gains:
            return
        self.law = self._entry.make(self._damper,
                                    installation_ratio=self.params['installation_ratio'],
                                    **gains)
        self.gains = gains
        self.gain_updates += 1
        self.get_logger().info(f'gains now {gains} (update {self.gain_updates})')

    def _answer(self, stamp: int, values: Any) -> Any:
        if self._pending:
            self._apply_pending()
        stroke, rate, _force = values['s']
        out = self.law.compute_one(values['v'], stroke, rate)
        if self.force_output:
            if not t.within(out, t.LIMITS['force_N']):
                return None
            return wire.encode_wrench_force_z(stamp, out)
        if not math.isfinite(out):
            return None
        return wire.encode_vector3_stamped(stamp, min(max(out, 0.0), self.current_max_A),
                                           math.nan, 0.0)

    def _report_extra(self) -> dict[str, Any]:
        return {'law': self._entry.name, 'output': self.law.output,
                'gain_updates': self.gain_updates, 'gain_sets': self.gain_sets,
                'gain_sets_merged': self.gain_sets_merged,
                'gains_pending': len(self._pending),
                **{f'gain:{name}': value for name, value in self.gains.items()}}


def main(args: list[str] | None = None) -> int:
    return runner.run_node('controller_node', lambda context: ControllerNode(context=context),
                           args, realtime_options=True, help_params=parameters,
                           description=__doc__.strip().splitlines()[0])


def parameters() -> tuple[cp.Param, ...]:
    """Every parameter the node declares, with the shipped gains file's defaults."""
    return _first_params() + gain_parameters(tuned_defaults())


if __name__ == '__main__':
    sys.exit(main())
