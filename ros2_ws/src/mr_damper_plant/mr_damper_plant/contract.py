"""The topic contract of the mrsus graph, and the plumbing every node shares.

This is the one module that says what travels between the nodes (DESIGN.md
section 2). The plant, inverse, controller and recorder nodes, the graph
runner, the recording reader and a hardware bridge all take names, types,
field mapping and QoS from here. It lives in ``mr_damper_plant`` because the
plant and inverse packages must not depend on ``mr_suspension_control``.

Topics (relative names, so one namespace per wheel corner works)
-----------------------------------------------------------------

=========================  ===============================  ===================  ==========================================
topic                      type                             from -> to           fields (SI units)
=========================  ===============================  ===================  ==========================================
``body/velocity``          geometry_msgs/TwistStamped       plant -> controller  ``twist.linear.z`` sprung-mass velocity, m/s, up +
``damper/state``           geometry_msgs/Vector3Stamped     plant -> controller, ``x`` stroke x_b - x_w (m, times the installation
                                                            inverse              ratio), ``y`` stroke rate (m/s), ``z`` damper force (N)
``damper/force_request``   geometry_msgs/WrenchStamped      controller -> inv.   ``wrench.force.z`` desired damper force (N)
``damper/current_command`` geometry_msgs/Vector3Stamped     inverse or           ``x`` coil current (A) in [0, I_max]; ``y`` the
                                                            controller -> plant  force it answers (N), NaN for a current law
``body/acceleration``      geometry_msgs/AccelStamped       plant -> recorder    ``accel.linear.z`` sprung-mass acceleration, m/s^2
``wheel/dynamic_load``     geometry_msgs/WrenchStamped      plant -> recorder    ``wrench.force.z`` k_t (x_w - x_r), N
``/clock``                 rosgraph_msgs/Clock              plant (lockstep)     simulated time, after every step
``diagnostics``            diagnostic_msgs/DiagnosticArray  every node           loop statistics and drop counters (below)
=========================  ===============================  ===================  ==========================================

Rules
-----
* **Stamps.** The plant stamps the four state topics of sample k alike
  (lockstep: simulated time k dt; realtime: the ROS clock when sample k was
  taken). Every answer (force request, current command) carries in
  ``header.stamp`` the stamp of the state sample it answers, so the plant
  measures the round trip and counts stale commands, and a hardware bridge
  can do the same.
* **Current laws skip the inverse.** Passive and skyhook compute a current:
  the controller publishes it directly on ``damper/current_command`` (``x``
  the current, ``y`` NaN) and the inverse node stays idle. Force laws (fuzzy,
  ours) publish ``damper/force_request``; the inverse answers on
  ``damper/current_command`` with ``y`` = the request.
* **Bad inputs are dropped, counted, never passed on.** A message with a NaN
  or inf in any of its contract fields, or a value outside :data:`LIMITS`
  (for a current command: ``x`` outside [0, I_max]), is dropped; the
  receiver counts it in its diagnostics (``dropped``) and keeps looping.
  ``y`` of a current command is informational and may be NaN; the plant
  checks ``x`` only. Each refusal is also logged, at most once a second per
  topic and reason, with the count so far (:class:`Refusals`).
* **Stamps from the past or the future.** A current command that answers no
  awaited sample is ignored and counted (``late``). A state or request whose
  stamp pairs with nothing (from the past, or more than ``reset_gap_s``
  ahead) is dropped when the next sample completes and counted
  (``unmatched``); it never resets the node.
* **A plant restart** shows as a whole sample (every input topic) whose stamp
  goes backwards, or (realtime) a gap of more than the receiver's
  ``reset_gap_s``; controller and inverse then reset their state (Elman
  context, filters).
* **Fault injection (tests only).** Controller and inverse take
  ``fault_drop_fraction``, ``fault_delay_ms`` and ``fault_seed``
  (:class:`FaultInjector`; default off): they drop that fraction of their
  answers (seeded draws) and/or hold each answer that long before
  publishing, without blocking their callbacks. Diagnostics then carry
  ``fault_dropped``, ``fault_delayed`` and ``fault_max_in_flight``.
* **Diagnostics** (DESIGN.md leaves the choice open; this is it):
  ``diagnostic_msgs/DiagnosticArray`` on ``diagnostics``, one
  ``DiagnosticStatus`` per node, ``hardware_id`` = the node's package,
  ``name`` = the node's fully qualified name, ``message`` ``waiting``,
  ``running`` or ``complete``, ``values`` string key/values. The plant publishes, about once
  a second and once at the end (``complete`` = ``true``): ``mode``,
  ``loop_rate_hz``, ``dt_s``, ``steps``, ``achieved_rate_hz``, ``rtt_p50_ms``,
  ``rtt_p99_ms``, ``rtt_max_ms``, ``stale``, ``stale_fraction``, ``fallback``,
  ``commands``, ``dropped``, ``late``, ``resent``, ``interrupted``,
  ``installation_ratio``, ``road``, ``speed_m_per_s``, ``seed``, and
  ``published:<topic>`` (resolved topic name) for each of its topics.
  ``stale`` counts the steps taken with a current that does not answer the
  sample just before (realtime: late or missing; both modes: fail-safe
  steps), ``fallback`` the fail-safe steps, ``late`` commands that answer no
  awaited sample. The plant logs ``peers matched; running`` when sample 0
  goes out. Controller and inverse publish ``answered``, ``dropped``,
  ``unmatched``, ``bad_output``, ``resets``, ``repeats`` (and the
  ``fault_*`` counts below).
* **Lockstep resends.** A lockstep plant that has no answer after half of
  ``lockstep_timeout_ms`` publishes ``body/velocity`` and ``damper/state`` of
  the same sample again; controller and inverse answer such a repeat from
  their cache (their state is not stepped twice). Readers of a recording
  keep one sample per stamp.
* **Hardware bridge.** It replaces the plant node: publishes the four state
  topics stamped per sample, takes ``damper/current_command``, holds the
  last current and falls back to a fail-safe current on its own watchdog.

QoS
---
Every contract topic is RELIABLE. Publishers keep the last
:data:`PUBLISH_DEPTH` samples with TRANSIENT_LOCAL durability, so a recorder
that joins a moment late still gets the start of a run; the loop's own
subscriptions are VOLATILE, depth :data:`CONTROL_DEPTH` (they only want the
newest); the recorder subscribes TRANSIENT_LOCAL, depth
:data:`RECORD_DEPTH`. ``/clock`` follows the same profile; a best-effort
``/clock`` subscriber (``use_sim_time``) is compatible with it.

Plumbing
--------
The rest of the module is what every node needs and is not physics:
parameter declaration with descriptors, ranges and one-line errors
(:func:`declare_parameters`; misspelt names refused by
:func:`check_unknown_parameters`), the spin loop that stays responsive to SIGINT
and SIGTERM with the EventsExecutor (:func:`spin_until_done`), a ``main``
wrapper (:func:`run_node`), a join of messages by stamp with restart and
repeat detection (:class:`StampJoin`), counting publishers, the
diagnostics message builder, and the packing of the loop messages' CDR bytes
(``encode_*``/``decode_*``: plain little-endian CDR with struct, about 50
times cheaper than rclpy's conversion to Python objects; checked against
rclpy once by :func:`raw_codec_ok`, with rclpy's own conversion as the
fallback).
"""
from __future__ import annotations

import math
import random
import struct
import sys
import time
from collections import deque
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any, Callable, Iterable, Mapping, Sequence

from builtin_interfaces.msg import Time as TimeMsg
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import AccelStamped, TwistStamped, Vector3Stamped, WrenchStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

__all__ = [
    'BODY_VELOCITY', 'DAMPER_STATE', 'FORCE_REQUEST', 'CURRENT_COMMAND', 'BODY_ACCELERATION',
    'WHEEL_LOAD', 'CLOCK', 'DIAGNOSTICS', 'Topic', 'TOPICS', 'TOPIC_BY_NAME', 'PLANT_TOPICS',
    'type_name', 'PUBLISH_DEPTH', 'CONTROL_DEPTH', 'RECORD_DEPTH', 'publisher_qos',
    'control_qos', 'record_qos', 'LIMITS', 'within', 'stamp_ns', 'set_stamp', 'ns_to_time',
    'NodeParameterError', 'Param', 'declare_parameters', 'StampJoin', 'CountingPublisher',
    'diagnostic_status', 'diagnostic_array', 'status_values', 'spin_until_done', 'run_node',
    'NS_PER_S', 'COMPLETE_KEY', 'PUBLISHED_PREFIX', 'raw_codec_ok', 'FaultInjector',
    'FAULT_PARAMS', 'Refusals', 'check_unknown_parameters', 'decode_vector3_stamped',
    'decode_twist_linear_z', 'decode_wrench_force_z', 'encode_vector3_stamped',
    'encode_twist_linear_z', 'encode_accel_linear_z', 'encode_wrench_force_z', 'encode_clock',
]

NS_PER_S = 1_000_000_000

# -- names -----------------------------------------------------------------------------------
BODY_VELOCITY = 'body/velocity'
DAMPER_STATE = 'damper/state'
FORCE_REQUEST = 'damper/force_request'
CURRENT_COMMAND = 'damper/current_command'
BODY_ACCELERATION = 'body/acceleration'
WHEEL_LOAD = 'wheel/dynamic_load'
CLOCK = '/clock'
DIAGNOSTICS = 'diagnostics'

#: Diagnostics key that marks the plant's final report.
COMPLETE_KEY = 'complete'
#: Prefix of the plant's per-topic published counts in its diagnostics.
PUBLISHED_PREFIX = 'published:'


def type_name(msg_type: type) -> str:
    """'pkg/msg/Type' of a generated message class (the form MCAP schemas need)."""
    module = msg_type.__module__.split('.')  # e.g. geometry_msgs.msg._twist_stamped
    return f'{module[0]}/msg/{msg_type.__name__}'


@dataclass(frozen=True)
class Topic:
    """One contract topic: relative name, message class, who talks, what the fields mean."""

    name: str
    msg_type: type
    source: str
    sinks: tuple[str, ...]
    fields: str

    @property
    def type_name(self) -> str:
        return type_name(self.msg_type)


TOPICS: tuple[Topic, ...] = (
    Topic(BODY_VELOCITY, TwistStamped, 'plant', ('controller',),
          'twist.linear.z: sprung-mass vertical velocity (m/s, up positive)'),
    Topic(DAMPER_STATE, Vector3Stamped, 'plant', ('controller', 'inverse'),
          'x: stroke (m); y: stroke rate (m/s); z: damper force resisting extension (N)'),
    Topic(FORCE_REQUEST, WrenchStamped, 'controller', ('inverse',),
          'wrench.force.z: desired damper force (N)'),
    Topic(CURRENT_COMMAND, Vector3Stamped, 'inverse or controller', ('plant',),
          'x: coil current (A, in [0, I_max]); y: force it answers (N) or NaN'),
    Topic(BODY_ACCELERATION, AccelStamped, 'plant', ('recorder',),
          'accel.linear.z: sprung-mass vertical acceleration (m/s^2)'),
    Topic(WHEEL_LOAD, WrenchStamped, 'plant', ('recorder',),
          'wrench.force.z: dynamic tyre load k_t (x_w - x_r) (N)'),
    Topic(CLOCK, Clock, 'plant (lockstep)', ('any',), 'clock: simulated time'),
    Topic(DIAGNOSTICS, DiagnosticArray, 'every node', ('recorder',),
          'status[]: one per node; values: loop statistics and drop counters'),
)
TOPIC_BY_NAME: dict[str, Topic] = {t.name: t for t in TOPICS}
#: The topics the plant publishes each sample (in publish order).
PLANT_TOPICS = (BODY_VELOCITY, DAMPER_STATE, BODY_ACCELERATION, WHEEL_LOAD)

# -- QoS -------------------------------------------------------------------------------------
#: Samples a publisher keeps for reliable delivery and for a late-joining recorder (1 s at 1 kHz).
PUBLISH_DEPTH = 1000
#: Queue of the loop's own subscriptions.
CONTROL_DEPTH = 10
#: Queue of the recorder's subscriptions.
RECORD_DEPTH = 1000


def publisher_qos() -> QoSProfile:
    """Every contract publisher: reliable, transient local, last :data:`PUBLISH_DEPTH`."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=PUBLISH_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.TRANSIENT_LOCAL)


def control_qos() -> QoSProfile:
    """The loop's subscriptions: reliable, volatile, last :data:`CONTROL_DEPTH`."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=CONTROL_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=DurabilityPolicy.VOLATILE)


def record_qos(transient_local: bool = True) -> QoSProfile:
    """The recorder's subscriptions: reliable, last :data:`RECORD_DEPTH`, transient local
    (volatile to record a source that offers only volatile)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=RECORD_DEPTH,
                      reliability=ReliabilityPolicy.RELIABLE,
                      durability=(DurabilityPolicy.TRANSIENT_LOCAL if transient_local
                                  else DurabilityPolicy.VOLATILE))


# -- value checks ----------------------------------------------------------------------------
#: Largest magnitude a receiver accepts per quantity; beyond it (or NaN/inf) a message is dropped.
LIMITS: dict[str, float] = {
    'body_velocity_m_per_s': 20.0,
    'stroke_m': 1.0,
    'stroke_rate_m_per_s': 20.0,
    'force_N': 1.0e5,
}
#: Tolerance on the [0, I_max] check of a current command (rounding in a bridge).
CURRENT_TOLERANCE_A = 1e-9


def within(value: float, limit: float) -> bool:
    """True for a finite value with |value| <= limit (False for NaN and inf)."""
    return -limit <= value <= limit


# -- stamps ----------------------------------------------------------------------------------
def stamp_ns(stamp: TimeMsg) -> int:
    """builtin_interfaces/Time as integer nanoseconds."""
    return stamp.sec * NS_PER_S + stamp.nanosec


def set_stamp(stamp: TimeMsg, ns: int) -> None:
    """Write integer nanoseconds into a builtin_interfaces/Time in place."""
    sec, nanosec = divmod(int(ns), NS_PER_S)
    stamp.sec = sec
    stamp.nanosec = nanosec


def ns_to_time(ns: int) -> TimeMsg:
    msg = TimeMsg()
    set_stamp(msg, ns)
    return msg


# -- wire format of the loop topics ---------------------------------------------------------
# The loop moves five small messages per sample. rclpy's conversion of a message to and from
# Python objects costs ~6 us to publish and ~12 us to take each (measured); packing the CDR
# bytes with struct costs ~0.2 us. So the nodes publish bytes and take raw bytes, through the
# encoders and decoders below, for the four geometry_msgs types of the loop. The layout is
# plain little-endian CDR (XCDR1, what rmw_fastrtps writes): encapsulation 00 01 00 00, then
# header.stamp (int32 sec, uint32 nanosec), header.frame_id (uint32 length incl. NUL, bytes,
# NUL), padding to 8 bytes (counted after the encapsulation), then the float64 fields. The
# decoders read any frame_id; another encapsulation falls back to rclpy deserialisation.
# raw_codec_ok() checks the encoders against rclpy once; if it fails, encoders return
# message objects instead (publish() takes either).
_ENCAP_LE = b'\x00\x01\x00\x00'
_HEAD = struct.Struct('<iII')                 # sec, nanosec, frame_id length
_PACK3 = struct.Struct('<4siIIB3x3d')         # empty frame_id, 3 doubles (Vector3Stamped)
_PACK6 = struct.Struct('<4siIIB3x6d')         # empty frame_id, 6 doubles (Twist/Accel/Wrench)
_FLOATS = {3: struct.Struct('<3d'), 6: struct.Struct('<6d')}


def _doubles_offset(data: bytes, count: int) -> int:
    """Offset of the float64 block after the header, or -1 if not plain little-endian CDR."""
    if len(data) < 20 or data[0] != 0 or data[1] != 1:
        return -1
    length = _HEAD.unpack_from(data, 4)[2]
    offset = 4 + ((12 + length + 7) & ~7)
    return offset if len(data) >= offset + 8 * count else -1


def _decode(data: bytes, msg_type: type, count: int, fields: Callable[[Any], tuple]
            ) -> tuple[int, tuple[float, ...]]:
    offset = _doubles_offset(data, count)
    if offset < 0:
        from rclpy.serialization import deserialize_message
        msg = deserialize_message(data, msg_type)
        return stamp_ns(msg.header.stamp), fields(msg)
    sec, nanosec = _HEAD.unpack_from(data, 4)[:2]
    return sec * NS_PER_S + nanosec, _FLOATS[count].unpack_from(data, offset)


def decode_vector3_stamped(data: bytes) -> tuple[int, float, float, float]:
    """(stamp ns, x, y, z) of a serialised Vector3Stamped (damper/state, current_command)."""
    stamp, (x, y, z) = _decode(data, Vector3Stamped, 3,
                               lambda m: (m.vector.x, m.vector.y, m.vector.z))
    return stamp, x, y, z


def decode_twist_linear_z(data: bytes) -> tuple[int, float]:
    """(stamp ns, twist.linear.z) of a serialised TwistStamped (body/velocity)."""
    stamp, values = _decode(data, TwistStamped, 6,
                            lambda m: (0.0, 0.0, m.twist.linear.z, 0.0, 0.0, 0.0))
    return stamp, values[2]


def decode_wrench_force_z(data: bytes) -> tuple[int, float]:
    """(stamp ns, wrench.force.z) of a serialised WrenchStamped (force_request, tyre load)."""
    stamp, values = _decode(data, WrenchStamped, 6,
                            lambda m: (0.0, 0.0, m.wrench.force.z, 0.0, 0.0, 0.0))
    return stamp, values[2]


def encode_vector3_stamped(stamp: int, x: float, y: float, z: float) -> Any:
    sec, nanosec = divmod(stamp, NS_PER_S)
    if _RAW[0]:
        return _PACK3.pack(_ENCAP_LE, sec, nanosec, 1, 0, x, y, z)
    msg = Vector3Stamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.vector.x, msg.vector.y, msg.vector.z = x, y, z
    return msg


def encode_twist_linear_z(stamp: int, vz: float) -> Any:
    sec, nanosec = divmod(stamp, NS_PER_S)
    if _RAW[0]:
        return _PACK6.pack(_ENCAP_LE, sec, nanosec, 1, 0, 0.0, 0.0, vz, 0.0, 0.0, 0.0)
    msg = TwistStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.twist.linear.z = vz
    return msg


def encode_accel_linear_z(stamp: int, az: float) -> Any:
    sec, nanosec = divmod(stamp, NS_PER_S)
    if _RAW[0]:
        return _PACK6.pack(_ENCAP_LE, sec, nanosec, 1, 0, 0.0, 0.0, az, 0.0, 0.0, 0.0)
    msg = AccelStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.accel.linear.z = az
    return msg


def encode_wrench_force_z(stamp: int, fz: float) -> Any:
    sec, nanosec = divmod(stamp, NS_PER_S)
    if _RAW[0]:
        return _PACK6.pack(_ENCAP_LE, sec, nanosec, 1, 0, 0.0, 0.0, fz, 0.0, 0.0, 0.0)
    msg = WrenchStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    msg.wrench.force.z = fz
    return msg


def encode_clock(stamp: int) -> Any:
    sec, nanosec = divmod(stamp, NS_PER_S)
    if _RAW[0]:
        return _PACK_CLOCK.pack(_ENCAP_LE, sec, nanosec)
    return Clock(clock=TimeMsg(sec=sec, nanosec=nanosec))


_PACK_CLOCK = struct.Struct('<4siI')
_RAW = [True]


@lru_cache(maxsize=1)
def raw_codec_ok() -> bool:
    """Check the encoders and decoders against rclpy's own (de)serialisation, once.

    On failure the encoders fall back to message objects (decoders to rclpy).
    """
    from rclpy.serialization import deserialize_message, serialize_message
    stamp = 1_234 * NS_PER_S + 567_890
    try:
        v = deserialize_message(encode_vector3_stamped(stamp, 0.25, -1.5, 3e3), Vector3Stamped)
        t = deserialize_message(encode_twist_linear_z(stamp, -0.75), TwistStamped)
        a = deserialize_message(encode_accel_linear_z(stamp, 9.5), AccelStamped)
        w = deserialize_message(encode_wrench_force_z(stamp, 123.0), WrenchStamped)
        k = deserialize_message(encode_clock(stamp), Clock)
        ok = (stamp_ns(v.header.stamp) == stamp and (v.vector.x, v.vector.y, v.vector.z)
              == (0.25, -1.5, 3e3) and t.twist.linear.z == -0.75 and a.accel.linear.z == 9.5
              and w.wrench.force.z == 123.0 and t.twist.angular.z == 0.0
              and stamp_ns(k.clock) == stamp)
        msg = Vector3Stamped()
        msg.header.frame_id = 'frame_of_any_length'
        msg.header.stamp.sec, msg.header.stamp.nanosec = 7, 8
        msg.vector.x, msg.vector.y, msg.vector.z = 1.0, 2.0, 3.0
        ok = ok and decode_vector3_stamped(serialize_message(msg)) == (7 * NS_PER_S + 8,
                                                                       1.0, 2.0, 3.0)
        tw = TwistStamped()
        tw.header.frame_id = 'ab'
        tw.twist.linear.z = 4.0
        ok = ok and decode_twist_linear_z(serialize_message(tw)) == (0, 4.0)
    except Exception:  # noqa: BLE001 - any mismatch: use rclpy's conversion
        ok = False
    _RAW[0] = ok
    return ok


# -- parameters ------------------------------------------------------------------------------
class NodeParameterError(ValueError):
    """A node parameter is invalid; the message is one line naming it and what is allowed."""


@dataclass(frozen=True)
class Param:
    """A node parameter: name, default (its type is the parameter's type), description, and
    either a numeric range (inclusive) or a tuple of allowed strings."""

    name: str
    default: Any
    description: str
    range: tuple[float, float] | None = None
    choices: tuple[str, ...] | None = None
    read_only: bool = True

    def descriptor(self) -> ParameterDescriptor:
        desc = ParameterDescriptor(name=self.name, description=self.description,
                                   read_only=self.read_only)
        if self.range is not None:
            lo, hi = self.range
            if isinstance(self.default, bool):
                raise TypeError(f'{self.name}: a bool parameter takes no range')
            if isinstance(self.default, int):
                desc.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=0)]
            else:
                desc.floating_point_range = [FloatingPointRange(from_value=float(lo),
                                                                to_value=float(hi), step=0.0)]
            desc.additional_constraints = f'in [{lo}, {hi}]'
        if self.choices is not None:
            desc.additional_constraints = 'one of: ' + ', '.join(self.choices)
        return desc

    def allowed(self) -> str:
        if self.choices is not None:
            return 'one of [' + ', '.join(self.choices) + ']'
        if self.range is not None:
            return f'in [{self.range[0]}, {self.range[1]}]'
        return f'a {type(self.default).__name__}'


_TYPE_WORDS = {bool: 'a bool', int: 'an integer', float: 'a double', str: 'a string'}


def declare_parameters(node: Any, params: Sequence[Param]) -> dict[str, Any]:
    """Declare ``params`` on ``node`` with descriptors; return {name: value}.

    An integer given for a double parameter (``-p rate:=500``) is taken as a
    double. Anything else that does not fit raises :class:`NodeParameterError`
    with one line: ``parameter 'NAME' = VALUE is not allowed: ALLOWED``.
    """
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
    from rclpy.parameter import Parameter

    overrides = getattr(node, '_parameter_overrides', {})
    values: dict[str, Any] = {}
    for p in params:
        given = overrides.get(p.name)
        if (given is not None and isinstance(p.default, float)
                and given.type_ == Parameter.Type.INTEGER):
            overrides[p.name] = Parameter(p.name, Parameter.Type.DOUBLE, float(given.value))
            given = overrides[p.name]
        try:
            value = node.declare_parameter(p.name, p.default, p.descriptor()).value
        except InvalidParameterTypeException:
            shown = given.value if given is not None else '?'
            raise NodeParameterError(
                f"parameter '{p.name}' = {shown!r} is not allowed: expected "
                f"{_TYPE_WORDS.get(type(p.default), type(p.default).__name__)}, "
                f"{p.allowed()}") from None
        except InvalidParameterValueException:
            shown = given.value if given is not None else p.default
            raise NodeParameterError(
                f"parameter '{p.name}' = {shown!r} is not allowed: {p.allowed()}") from None
        if isinstance(value, float) and not math.isfinite(value):
            raise NodeParameterError(
                f"parameter '{p.name}' = {value!r} is not allowed: a finite number "
                f"{p.allowed()}")
        if p.choices is not None and value not in p.choices:
            raise NodeParameterError(
                f"parameter '{p.name}' = {value!r} is not allowed: {p.allowed()}")
        values[p.name] = value
    return values


def existing_file(name: str, value: str, what: str = 'file') -> Path | None:
    """'' -> None (use the shipped default); else the path, which must exist."""
    if value == '':
        return None
    path = Path(value).expanduser()
    if not path.is_file():
        raise NodeParameterError(
            f"parameter '{name}' = {value!r} is not allowed: no such {what}; pass the path of "
            f"an existing {what} or '' for the shipped one")
    return path


# -- joining messages by stamp ---------------------------------------------------------------
@dataclass
class Joined:
    """What :meth:`StampJoin.offer` completed: a new sample, or a repeat of the last one."""

    stamp_ns: int
    values: dict[str, Any]
    repeat: bool = False
    restarted: bool = False


@dataclass
class StampJoin:
    """Pair messages of several topics that carry the same stamp (one per slot).

    :meth:`offer` returns a :class:`Joined` when every slot holds a value for
    the stamp just offered. A *whole sample* (every slot) older than the last
    completed one means the source restarted (``restarted``; what was pending
    is dropped); in realtime a jump forward of more than ``reset_gap_ns`` is a
    restart too. A lone message with a stamp from the past or the far future
    (more than ``reset_gap_ns`` ahead) pairs with nothing: it waits in
    ``pending`` until the next sample completes, is then dropped and counted
    in ``unmatched``, and never resets the node. (A source that sends whole
    samples with older stamps is, by the contract, a restarted plant.)
    A stamp equal to the last completed one, offered again on every slot, is a
    ``repeat`` (a lockstep plant resends a state it got no answer for): the
    node republishes its cached answer instead of stepping its model twice.
    """

    slots: tuple[str, ...]
    reset_gap_ns: int | None = None
    keep: int = 32
    last_ns: int | None = None
    pending: dict[int, dict[str, Any]] = field(default_factory=dict)
    repeats: dict[str, Any] = field(default_factory=dict)
    restarts: int = 0
    #: Messages dropped because they paired with nothing (stamps from the past or future).
    unmatched: int = 0

    def clear(self) -> None:
        self.pending.clear()
        self.repeats.clear()
        self.last_ns = None

    def _discard(self, stamps: list[int]) -> None:
        pending = self.pending
        for s in stamps:
            self.unmatched += len(pending.pop(s))

    def offer(self, slot: str, ns: int, value: Any) -> Joined | None:
        last = self.last_ns
        if last is not None and ns == last:
            self.repeats[slot] = value
            if len(self.repeats) == len(self.slots):
                values = dict(self.repeats)
                self.repeats.clear()
                return Joined(ns, values, repeat=True)
            return None
        pending = self.pending
        entry = pending.get(ns)
        if entry is None:
            entry = pending[ns] = {}
            if len(pending) > self.keep:
                self._discard([min(pending)])
                if ns not in pending:
                    return None
        entry[slot] = value
        if len(entry) < len(self.slots):
            return None
        del pending[ns]
        restarted = False
        if last is not None and (ns < last or (self.reset_gap_ns is not None
                                               and ns - last > self.reset_gap_ns)):
            # A whole sample older than the last one (or after a long gap): the source
            # started again; what is pending belongs to the old run.
            restarted = True
            self.restarts += 1
            self._discard(list(pending))
        elif pending:
            horizon = None if self.reset_gap_ns is None else ns + self.reset_gap_ns
            self._discard([s for s in pending if s < ns or (horizon is not None
                                                             and s > horizon)])
        self.last_ns = ns
        self.repeats.clear()
        return Joined(ns, entry, restarted=restarted)


# -- publishing ------------------------------------------------------------------------------
class CountingPublisher:
    """A publisher that counts what it published (the recorder's 'none lost' check)."""

    __slots__ = ('publisher', 'count', 'topic_name', '_publish')

    def __init__(self, node: Any, msg_type: type, topic: str, qos: QoSProfile | None = None
                 ) -> None:
        self.publisher = node.create_publisher(msg_type, topic,
                                               publisher_qos() if qos is None else qos)
        self.count = 0
        self.topic_name = self.publisher.topic_name
        self._publish = self.publisher.publish

    def publish(self, msg: Any) -> None:
        self._publish(msg)
        self.count += 1

    def wait_for_all_acked(self, timeout_s: float) -> bool:
        from rclpy.duration import Duration
        return self.publisher.wait_for_all_acked(Duration(nanoseconds=int(timeout_s * 1e9)))


#: Parameters of :class:`FaultInjector` (controller and inverse nodes; tests only).
FAULT_PARAMS = (
    Param('fault_drop_fraction', 0.0, 'TEST ONLY: drop this fraction of the answers (seeded '
          'random draws); 0 = off', range=(0.0, 1.0)),
    Param('fault_delay_ms', 0.0, 'TEST ONLY: publish every answer this long after it was '
          'computed (ms), without blocking; 0 = off', range=(0.0, 10000.0)),
    Param('fault_seed', 0, 'TEST ONLY: seed of the drop draws', range=(0, 2 ** 31 - 1)),
)


class FaultInjector:
    """Test-only faults on a node's answers: drop a fraction, delay each by a fixed time.

    ``publish(msg)`` replaces the node's publish call. A dropped answer is
    counted and never sent; a delayed one waits in a queue that a steady-clock
    timer (created here, before spinning) empties when its time has come, so
    the node's callbacks never block. The draws come from ``random.Random(seed)``
    in the order of the answers, so a lockstep run drops the same samples
    every time.
    """

    def __init__(self, node: Any, publish: Callable[[Any], None], drop_fraction: float = 0.0,
                 delay_ms: float = 0.0, seed: int = 0) -> None:
        self.drop_fraction = float(drop_fraction)
        self.delay_ns = int(round(delay_ms * 1e6))
        self.active = self.drop_fraction > 0 or self.delay_ns > 0
        self.dropped = 0
        self.delayed = 0
        self.max_in_flight = 0
        self._publish = publish
        self._rng = random.Random(seed)
        self._queue: deque[tuple[int, Any]] = deque()
        self._timer = None
        if self.delay_ns > 0:
            from rclpy.clock import Clock, ClockType
            period = min(1e-3, self.delay_ns * 1e-9 / 2)
            self._timer = node.create_timer(period, self._release,
                                            clock=Clock(clock_type=ClockType.STEADY_TIME))
        if self.active:
            node.get_logger().warning(
                f'FAULT INJECTION (test only): dropping {100 * self.drop_fraction:g} % of the '
                f'answers (seed {seed}), delaying each by {delay_ms:g} ms')

    def publish(self, msg: Any) -> None:
        if self.drop_fraction > 0 and self._rng.random() < self.drop_fraction:
            self.dropped += 1
            return
        if self.delay_ns <= 0:
            self._publish(msg)
            return
        self._queue.append((time.monotonic_ns() + self.delay_ns, msg))
        self.delayed += 1
        if len(self._queue) > self.max_in_flight:
            self.max_in_flight = len(self._queue)

    def _release(self) -> None:
        queue = self._queue
        if not queue:
            return
        now = time.monotonic_ns()
        while queue and queue[0][0] <= now:
            self._publish(queue.popleft()[1])

    def report(self) -> dict[str, int]:
        return {'fault_dropped': self.dropped, 'fault_delayed': self.delayed,
                'fault_max_in_flight': self.max_in_flight}


class Refusals:
    """Log refused inputs: at most once per ``period_s`` per key, with the count so far.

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


def check_unknown_parameters(node: Any) -> None:
    """Refuse parameter overrides (``-p``, ``--params-file``) the node does not declare.

    Call after every parameter is declared. A misspelt name would otherwise be
    ignored silently and the default used.
    """
    declared = set(node._parameters)
    unknown = sorted(name for name in getattr(node, '_parameter_overrides', {})
                     if name not in declared and not name.startswith('qos_overrides.'))
    if unknown:
        raise NodeParameterError(
            f'parameter(s) {unknown} given but {node.get_name()} has no such parameter; '
            f'it takes: {", ".join(sorted(declared))}')


def _format(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ('nan' if value != value else
                                                         ('inf' if value > 0 else '-inf'))
    return str(value)


def diagnostic_status(name: str, hardware_id: str, values: Mapping[str, Any],
                      message: str = 'running', level: int = 0) -> DiagnosticStatus:
    """One node's status with ``values`` as string key/values."""
    return DiagnosticStatus(level=bytes([level]), name=name, message=message,
                            hardware_id=hardware_id,
                            values=[KeyValue(key=str(k), value=_format(v))
                                    for k, v in values.items()])


def diagnostic_array(stamp: TimeMsg, statuses: Iterable[DiagnosticStatus]) -> DiagnosticArray:
    msg = DiagnosticArray()
    msg.header.stamp = stamp
    msg.status = list(statuses)
    return msg


def status_values(status: DiagnosticStatus) -> dict[str, str]:
    """The key/values of a status as a dict of strings."""
    return {kv.key: kv.value for kv in status.values}


# -- spinning and main -----------------------------------------------------------------------
def spin_until_done(executor: Any, done: Any, context: Any, slice_s: float = 0.2,
                    stop: Any = None) -> None:
    """Spin ``executor`` until the future ``done`` (or ``stop``) completes or the context ends.

    Spins in short slices: ``EventsExecutor.spin()`` does not return on SIGINT
    or SIGTERM (measured: it keeps running, busy), while Python runs signal
    handlers between slices and inside callbacks.
    """
    while context.ok() and not done.done() and not (stop is not None and stop.done()):
        executor.spin_until_future_complete(done, timeout_sec=slice_s)


def run_node(prog: str, build: Callable[[Any], Any], args: Sequence[str] | None = None) -> int:
    """``main`` of a node process (ros2/examples style): init, build, spin, clean up.

    ``build(context)`` returns the node, which must have a ``done`` future and
    may have ``finish()`` (called on every way out, e.g. to close a file) and
    ``exit_code``. SIGINT and SIGTERM end the spin loop gracefully: the
    handlers, installed before ``rclpy.init``, only set a flag, so no
    KeyboardInterrupt lands in the middle of a callback (a half-written MCAP
    chunk); the exit status is then 0. KeyboardInterrupt and
    ExternalShutdownException are still handled. A
    :class:`NodeParameterError` (or another ``ValueError``/``OSError`` raised
    while building), and ROS arguments rcl cannot parse (a malformed
    ``--params-file``), print one line ``PROG: error: ...`` on stderr and
    return 2.
    """
    import signal

    import rclpy
    from rclpy.context import Context
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.task import Future

    stop = Future()

    def on_signal(signum: int, _frame: Any) -> None:
        if stop.done():
            raise KeyboardInterrupt  # a second signal: stop at once
        stop.set_result(signum)

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGINT, signal.SIGTERM)}
    context = Context()
    node = None
    executor = None
    code = 0
    try:
        try:
            rclpy.init(args=list(sys.argv if args is None else args), context=context)
        except RuntimeError as exc:  # rclpy's RCLError: a malformed --params-file or argument
            text = _one_line(exc)
            if 'params file' in text:
                text = text.split(' at /', 1)[0]  # drop rcl's source locations
            print(f'{prog}: error: cannot read the ROS arguments: {text}', file=sys.stderr,
                  flush=True)
            return 2
        try:
            node = build(context)
        except (NodeParameterError, ValueError, OSError) as exc:
            print(f'{prog}: error: {_one_line(exc)}', file=sys.stderr, flush=True)
            return 2
        executor = EventsExecutor(context=context)
        executor.add_node(node)
        spin_until_done(executor, node.done, context, stop=stop)
        code = int(getattr(node, 'exit_code', 0))
    except (KeyboardInterrupt, ExternalShutdownException):
        code = int(getattr(node, 'exit_code', 0)) if node is not None else 0
    finally:
        try:
            if node is not None:
                finish = getattr(node, 'finish', None)
                if finish is not None:
                    try:
                        finish()
                    except Exception as exc:  # noqa: BLE001 - report, still shut down
                        print(f'{prog}: error while finishing: {_one_line(exc)}',
                              file=sys.stderr, flush=True)
                        code = code or 1
                node.destroy_node()
            if executor is not None:
                executor.shutdown()
            try:
                rclpy.try_shutdown(context=context)
            except Exception:  # noqa: BLE001 - already shut down
                pass
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
    return code


def _one_line(exc: BaseException) -> str:
    return ' '.join(str(exc).split()) or type(exc).__name__
