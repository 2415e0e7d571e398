# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
Diagnostics: the ``DiagnosticStatus`` each node publishes, and throttled refusal logs.

What ``rqt_robot_monitor`` and ``diagnostic_aggregator`` expect (a shipped analyzer:
``config/diagnostic_aggregator.yaml`` of ``mr_suspension_control``): every node publishes
on the absolute :data:`DIAGNOSTICS_TOPIC` (corner nodes too), one status per component
with a stable ``name`` ``mrsus/<namespace or 'graph'>/<role>`` (:func:`status_name`, the
node's own name in ``values[node]``), ``hardware_id`` the device (``simulation``, or the
ECU's channel for a hardware bridge: ``slcan:/dev/pts/3``, ``tcp:127.0.0.1:PORT``,
``unix:PATH``: :func:`device_id`), a ``message`` that states the cause (``12.4 % stale
commands in the last 1.0 s``, ``no command for 8.0 s``: :func:`cause_message`, from the
change of the node's counters since its previous report; a node's own finding first,
``ECU silent 140 ms; ...``) and ``values`` as strings: the loop statistics rounded to
what they mean (``*_ms`` to the microsecond, ``*_hz`` to 0.1 Hz, ``*_fraction`` to
0.01 %, ``*_A`` to 0.1 mA), the unit in each key name, ``n/a`` where there is no
number yet (never ``nan``), :data:`ROLE_KEY` the node's role in the contract, so readers
find the plant by role.
"""
from __future__ import annotations

import math
import time
from typing import Any, Iterable, Mapping

from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

__all__ = ['COMPLETE_KEY', 'PUBLISHED_PREFIX', 'ROLE_KEY', 'Refusals', 'diagnostic_status',
           'diagnostic_array', 'status_values', 'DIAGNOSTICS_TOPIC', 'NODE_KEY', 'SIMULATION',
           'NOT_AVAILABLE', 'status_name', 'device_id', 'format_value', 'value_number',
           'cause_message', 'level_of']

#: Diagnostics key that marks the plant's final report.
COMPLETE_KEY = 'complete'
#: Prefix of the plant's per-topic published counts in its diagnostics.
PUBLISHED_PREFIX = 'published:'
#: Diagnostics key of the node's role in the contract (:data:`~mr_common.topics.ROLES`).
ROLE_KEY = 'role'


class Refusals:
    """
    Log refused inputs: at most once per ``period_s`` per key, with the count so far.

    The counters the diagnostics carry stay in the nodes; this only makes the
    refusal visible in the log without flooding it at 1 kHz.
    """

    def __init__(self, logger: Any, period_s: float = 1.0) -> None:
        self.logger = logger
        self.period_ns = int(period_s * 1e9)
        self.counts: dict[str, int] = {}
        self._last: dict[str, int] = {}

    def refuse(self, key: str, text: str) -> None:
        n = self.counts[key] = self.counts.get(key, 0) + 1
        now = time.monotonic_ns()
        last = self._last.get(key)
        if last is None or now - last >= self.period_ns:
            self._last[key] = now
            self.logger.warning(f'{key}: {text} ({n} so far)')


#: The topic every node reports on, absolute (what an aggregator and rqt subscribe to).
DIAGNOSTICS_TOPIC = '/diagnostics'
#: Diagnostics key of the node's fully qualified name (the status name is per component).
NODE_KEY = 'node'
#: ``hardware_id`` of a simulated component.
SIMULATION = 'simulation'
#: Written for a number that does not exist yet (no round trip measured, ...).
NOT_AVAILABLE = 'n/a'
#: Our packages: a status from one of them with no device names the simulation.
_PACKAGES = ('mr_damper_plant', 'mr_inverse_model', 'mr_suspension_control', 'mr_common')
#: Decimals kept per unit suffix of a key: 1 us, 0.1 Hz, 0.01 %, 0.1 mA (the rest is exact).
_DECIMALS = (('_ms', 3), ('_hz', 1), ('_fraction', 4), ('_A', 4))
#: The previous report of each node (by its fully qualified name), for the period's causes.
_PREVIOUS: dict[str, tuple[float, dict[str, Any]]] = {}


def status_name(node_name: str, role: str = '') -> str:
    """
    Return the stable status name ``mrsus/<namespace or 'graph'>/<role>`` of a node.

    ``node_name`` is the node's fully qualified name (``/front_left/controller_node``);
    without a ``role`` the node's own name stands for it.
    """
    namespace, _, base = node_name.rstrip('/').rpartition('/')
    return f"mrsus/{namespace.strip('/') or 'graph'}/{role or base}"


def device_id(hardware_id: str) -> str:
    """
    Return the ``hardware_id`` naming the device.

    ``simulation`` for one of our packages (what the nodes passed before); a hardware
    bridge's ``mr_damper_bridge:<interface>:<channel>`` becomes the ECU's channel
    ``<interface>:<channel>`` (``slcan:/dev/pts/3``, ``socketcan:can0``), slcan on
    pyserial's ``socket://HOST:PORT`` (``virtual_ecu --tcp``) ``tcp:HOST:PORT``, on a Unix
    socket ``unix://PATH`` (``virtual_ecu --unix``) ``unix:PATH``.
    """
    if not hardware_id or hardware_id in _PACKAGES:
        return SIMULATION
    if hardware_id.startswith('mr_damper_bridge:'):
        interface, _, channel = hardware_id[len('mr_damper_bridge:'):].partition(':')
        if channel.startswith('socket://'):
            return 'tcp:' + channel[len('socket://'):]
        if channel.startswith('unix://'):
            return 'unix:' + channel[len('unix://'):]
        return f"{interface}:{channel or '(no channel)'}"
    return hardware_id


def format_value(key: str, value: Any) -> str:
    """Return one diagnostics value as its string: rounded by its key's unit, ``n/a`` for NaN."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        if not math.isfinite(value):
            return NOT_AVAILABLE if value != value else ('inf' if value > 0 else '-inf')
        for suffix, decimals in _DECIMALS:
            if key.endswith(suffix):
                return repr(round(value, decimals))
        return repr(value)
    return str(value)


def value_number(values: Mapping[str, str], key: str, default: float = math.nan) -> float:
    """Return a diagnostics value as a float (``n/a``, absent or not a number: ``default``)."""
    try:
        return float(values[key])
    except (KeyError, TypeError, ValueError):
        return default


def _int(values: Mapping[str, Any], key: str) -> int:
    try:
        return int(values.get(key, 0))
    except (TypeError, ValueError):
        return 0


def _loop_cause(values: Mapping[str, Any], before: Mapping[str, Any]) -> str:
    """Return the cause of a loop's level (plant or bridge) over the period since ``before``."""
    dt = value_number({'dt_s': values.get('dt_s')}, 'dt_s', 0.0)
    steps = _int(values, 'steps')
    period_steps = steps - _int(before, 'steps')
    period_s = period_steps * dt
    startup = _int(values, 'startup_fallback') - _int(before, 'startup_fallback')
    fallback = _int(values, 'fallback') - _int(before, 'fallback') - startup
    stale = _int(values, 'stale') - _int(before, 'stale') - startup
    if period_steps <= 0:
        return f'{steps} steps, no step in the last period'
    share = 100.0 * stale / period_steps
    text = f'{share:.1f} % stale commands in the last {period_s:.1f} s'
    if fallback > 0:
        text = (f'{fallback} fail-safe steps (no fresh command in time) and ' + text)
    return text


def _answer_cause(values: Mapping[str, Any], before: Mapping[str, Any], period_s: float
                  ) -> str:
    """Return what an answering node (controller, inverse) did and refused in the period."""
    delta = {key: _int(values, key) - _int(before, key)
             for key in ('answered', 'dropped', 'malformed', 'bad_output', 'unmatched')}
    text = f"{delta['answered']} answers in the last {period_s:.1f} s"
    refused = delta['dropped'] + delta['malformed'] + delta['bad_output']
    if refused:
        text += (f"; {refused} refused ({delta['dropped']} out of range, "
                 f"{delta['malformed']} unreadable, {delta['bad_output']} unusable answers)")
    if delta['unmatched']:
        text += f"; {delta['unmatched']} inputs that paired with nothing"
    return text


def cause_message(node_name: str, values: Mapping[str, Any], message: str, level: int,
                  now_s: float | None = None) -> str:
    """
    Return a status message that states the cause of the node's level.

    A node's own specific message (anything but ``running``, ``complete`` and
    ``waiting``) is kept; for those three the cause comes from the change of the node's
    counters since its previous report (remembered per ``node_name``): a loop's stale
    commands and fail-safe steps, an answering node's refusals.
    """
    now_s = time.monotonic() if now_s is None else now_s
    before_s, before = _PREVIOUS.get(node_name, (None, {}))
    _PREVIOUS[node_name] = (now_s, dict(values))
    if any(_int(values, key) < _int(before, key) for key in ('steps', 'answered')):
        before_s, before = None, {}  # a new node of the same name: its counters restarted
    if message not in ('running', 'complete', 'waiting'):
        return message
    if message == 'waiting':
        return "waiting for the loop's other nodes"
    if 'steps' in values and 'stale' in values:
        steps, dt = _int(values, 'steps'), value_number(values, 'dt_s', 0.0)
        if steps > 0 and _int(values, 'commands') == 0:
            return ('complete: ' if message == 'complete' else '') + (
                f'no command for {steps * dt:.1f} s')
        if message == 'complete':
            share = 100.0 * value_number({'f': values.get('stale_fraction')}, 'f', 0.0)
            return (f"complete: {_int(values, 'steps')} steps, {share:.1f} % stale commands"
                    + ('' if level == 0 else f'; worst level {("OK", "WARN", "ERROR")[level]}'))
        return _loop_cause(values, before)
    if 'answered' in values:
        period_s = now_s - before_s if before_s is not None else 0.0
        return ('complete: ' if message == 'complete' else '') + _answer_cause(
            values, before, period_s)
    return message


def diagnostic_status(name: str, hardware_id: str, values: Mapping[str, Any],
                      message: str = 'running', level: int = 0,
                      finding: str = '') -> DiagnosticStatus:
    """
    Return one node's status with ``values`` as string key/values (see the module).

    A ``name`` that is a node's fully qualified name (``/...``) becomes its stable status
    name (:func:`status_name`, by ``values[role]``) and is kept in ``values[node]``;
    ``hardware_id`` goes through :func:`device_id` and ``message`` through
    :func:`cause_message`. ``finding``, the node's own cause of its level (``ECU silent
    140 ms``), comes first, then the loop's: ``ECU silent 140 ms; 12.4 % stale commands
    in the last 1.0 s``.
    """
    out = dict(values)
    if name.startswith('/'):
        message = cause_message(name, out, message, level)
        out.setdefault(NODE_KEY, name)
        name = status_name(name, str(out.get(ROLE_KEY, '')))
    if finding:
        message = f'{finding}; {message}'
    return DiagnosticStatus(level=bytes([level]), name=name, message=message,
                            hardware_id=device_id(hardware_id),
                            values=[KeyValue(key=str(k), value=format_value(str(k), v))
                                    for k, v in out.items()])


def diagnostic_array(stamp: TimeMsg, statuses: Iterable[DiagnosticStatus]) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = list(statuses)
    return msg


def status_values(status: DiagnosticStatus) -> dict[str, str]:
    """Return the key/values of a status as a dict of strings."""
    return {kv.key: kv.value for kv in status.values}


def level_of(status: DiagnosticStatus) -> int:
    """Return a status's level as an int (rclpy gives ``bytes`` of length 1)."""
    level = status.level
    return level[0] if isinstance(level, (bytes, bytearray)) else int(level)
