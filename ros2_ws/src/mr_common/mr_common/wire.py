# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The bytes of the loop topics: stamps, and plain little-endian CDR packed with struct.

Packing the loop messages' CDR bytes directly (``encode_*`` / ``decode_*``) is
about 50 times cheaper than rclpy's conversion to Python objects. The layout:
the 4-byte encapsulation header, ``header.stamp`` (int32 sec, uint32 nanosec),
``header.frame_id`` (uint32 length incl. NUL, bytes, NUL), padding to 8 bytes
(counted after the encapsulation), then the float64 fields. The decoders read
any frame_id; another encapsulation falls back to rclpy deserialisation.
:func:`raw_codec_ok` checks the encoders against rclpy once; if it fails,
encoders return message objects instead (``publish()`` takes either).
"""
from __future__ import annotations

from functools import lru_cache
import struct
from typing import Any, Callable

from builtin_interfaces.msg import Time as TimeMsg
from geometry_msgs.msg import AccelStamped, TwistStamped, Vector3Stamped, WrenchStamped
from rosgraph_msgs.msg import Clock

__all__ = ['NS_PER_S', 'stamp_ns', 'set_stamp', 'ns_to_time', 'decode_vector3_stamped',
           'decode_twist_linear_z', 'decode_wrench_force_z', 'encode_vector3_stamped',
           'encode_twist_linear_z', 'encode_accel_linear_z', 'encode_wrench_force_z',
           'encode_clock', 'decode_clock', 'raw_codec_ok', 'MalformedMessage', 'guarded',
           'deserialize', 'encode_twist', 'encode_accel', 'decode_twist', 'decode_accel',
           'decode_header_stamp']

NS_PER_S = 1_000_000_000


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


class MalformedMessage(ValueError):
    """Bytes that are not a message of the expected type (truncated, garbage, wrong type)."""


def guarded(callback: Callable[[bytes], None], on_malformed: Callable[[MalformedMessage], None]
            ) -> Callable[[bytes], None]:
    """
    Wrap a raw subscription callback: a :class:`MalformedMessage` goes to ``on_malformed``.

    One unreadable message must never end a node: it is dropped, counted and logged by
    the caller's ``on_malformed``; every other exception still propagates.
    """
    def receive(data: bytes) -> None:
        try:
            callback(data)
        except MalformedMessage as exc:
            on_malformed(exc)
    return receive


def deserialize(data: bytes, msg_type: type) -> Any:
    """Return rclpy's deserialisation of ``data``; :class:`MalformedMessage` if it fails."""
    from rclpy.serialization import deserialize_message
    try:
        return deserialize_message(data, msg_type)
    except Exception as exc:  # noqa: BLE001 - rclpy raises RMWError, RuntimeError, ...
        raise MalformedMessage(f'{len(data)} bytes are not a {msg_type.__name__} '
                               f'({" ".join(str(exc).split())[:120]})') from None


def _decode(data: bytes, msg_type: type, count: int, fields: Callable[[Any], tuple]
            ) -> tuple[int, tuple[float, ...]]:
    offset = _doubles_offset(data, count)
    if offset < 0:
        msg = deserialize(data, msg_type)
        return stamp_ns(msg.header.stamp), fields(msg)
    sec, nanosec = _HEAD.unpack_from(data, 4)[:2]
    return sec * NS_PER_S + nanosec, _FLOATS[count].unpack_from(data, offset)


# What the encoders above write (an empty frame_id): one unpack reads all of it. Any other
# layout (a frame_id, other encapsulation options) takes the general path of _decode.
_SIZE3, _SIZE6 = _PACK3.size, _PACK6.size


def decode_vector3_stamped(data: bytes) -> tuple[int, float, float, float]:
    """(stamp ns, x, y, z) of a serialised Vector3Stamped (damper/state, current_command)."""
    if len(data) == _SIZE3 and data[0] == 0 and data[1] == 1:
        _, sec, nanosec, length, _, x, y, z = _PACK3.unpack(data)
        if length == 1:
            return sec * NS_PER_S + nanosec, x, y, z
    stamp, (x, y, z) = _decode(data, Vector3Stamped, 3,
                               lambda m: (m.vector.x, m.vector.y, m.vector.z))
    return stamp, x, y, z


def decode_twist_linear_z(data: bytes) -> tuple[int, float]:
    """(stamp ns, twist.linear.z) of a serialised TwistStamped (body/velocity)."""
    if len(data) == _SIZE6 and data[0] == 0 and data[1] == 1:
        _, sec, nanosec, length, _, _, _, vz, _, _, _ = _PACK6.unpack(data)
        if length == 1:
            return sec * NS_PER_S + nanosec, vz
    stamp, values = _decode(data, TwistStamped, 6,
                            lambda m: (0.0, 0.0, m.twist.linear.z, 0.0, 0.0, 0.0))
    return stamp, values[2]


def decode_wrench_force_z(data: bytes) -> tuple[int, float]:
    """(stamp ns, wrench.force.z) of a serialised WrenchStamped (force_request, tyre load)."""
    if len(data) == _SIZE6 and data[0] == 0 and data[1] == 1:
        _, sec, nanosec, length, _, _, _, fz, _, _, _ = _PACK6.unpack(data)
        if length == 1:
            return sec * NS_PER_S + nanosec, fz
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


def encode_twist(stamp: int, lx: float, ly: float, lz: float, ax: float, ay: float,
                 az: float) -> Any:
    """Encode a TwistStamped with all six fields (linear x y z, angular x y z)."""
    sec, nanosec = divmod(stamp, NS_PER_S)
    if _RAW[0]:
        return _PACK6.pack(_ENCAP_LE, sec, nanosec, 1, 0, lx, ly, lz, ax, ay, az)
    msg = TwistStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    lin, ang = msg.twist.linear, msg.twist.angular
    lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = lx, ly, lz, ax, ay, az
    return msg


def encode_accel(stamp: int, lx: float, ly: float, lz: float, ax: float, ay: float,
                 az: float) -> Any:
    """Encode an AccelStamped with all six fields (linear x y z, angular x y z)."""
    sec, nanosec = divmod(stamp, NS_PER_S)
    if _RAW[0]:
        return _PACK6.pack(_ENCAP_LE, sec, nanosec, 1, 0, lx, ly, lz, ax, ay, az)
    msg = AccelStamped()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, nanosec
    lin, ang = msg.accel.linear, msg.accel.angular
    lin.x, lin.y, lin.z, ang.x, ang.y, ang.z = lx, ly, lz, ax, ay, az
    return msg


def _six(vector_pair: Any) -> tuple[float, ...]:
    lin, ang = vector_pair.linear, vector_pair.angular
    return (lin.x, lin.y, lin.z, ang.x, ang.y, ang.z)


def decode_twist(data: bytes) -> tuple[int, tuple[float, ...]]:
    """(stamp ns, (linear x y z, angular x y z)) of a serialised TwistStamped."""
    return _decode(data, TwistStamped, 6, lambda m: _six(m.twist))


def decode_accel(data: bytes) -> tuple[int, tuple[float, ...]]:
    """(stamp ns, (linear x y z, angular x y z)) of a serialised AccelStamped."""
    return _decode(data, AccelStamped, 6, lambda m: _six(m.accel))


def encode_clock(stamp: int) -> Any:
    sec, nanosec = divmod(stamp, NS_PER_S)
    if _RAW[0]:
        return _PACK_CLOCK.pack(_ENCAP_LE, sec, nanosec)
    return Clock(clock=TimeMsg(sec=sec, nanosec=nanosec))


_PACK_CLOCK = struct.Struct('<4siI')
_STAMP = {1: struct.Struct('<iI'), 0: struct.Struct('>iI')}  # CDR little / big endian


def decode_header_stamp(data: bytes) -> int:
    """
    Return ``header.stamp`` (ns) of any serialised message that begins with a Header.

    Every stamped contract message does (and ``DiagnosticArray``); :class:`MalformedMessage`
    when the bytes are too short, not plain CDR or the stamp is not a time.
    """
    layout = _STAMP.get(data[1]) if len(data) >= 12 and data[0] == 0 else None
    if layout is None:
        raise MalformedMessage(f'{len(data)} bytes do not begin with a CDR header stamp')
    sec, nanosec = layout.unpack_from(data, 4)
    if sec < 0 or nanosec >= NS_PER_S:
        raise MalformedMessage(f'header stamp {sec} s {nanosec} ns is not a time')
    return sec * NS_PER_S + nanosec


def decode_clock(data: bytes) -> int:
    """Return the nanoseconds of a serialised rosgraph_msgs/Clock (MalformedMessage if not)."""
    if len(data) < _PACK_CLOCK.size or data[0] != 0 or data[1] != 1:
        return stamp_ns(deserialize(data, Clock).clock)
    _, sec, nanosec = _PACK_CLOCK.unpack_from(data)
    return sec * NS_PER_S + nanosec


_RAW = [True]


@lru_cache(maxsize=1)
def raw_codec_ok() -> bool:
    """
    Check the encoders and decoders against rclpy's own (de)serialisation, once.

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
        tw6 = deserialize_message(encode_twist(stamp, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0),
                                  TwistStamped)
        ac6 = deserialize_message(encode_accel(stamp, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0),
                                  AccelStamped)
        ok = (stamp_ns(v.header.stamp) == stamp and (v.vector.x, v.vector.y, v.vector.z)
              == (0.25, -1.5, 3e3) and t.twist.linear.z == -0.75 and a.accel.linear.z == 9.5
              and w.wrench.force.z == 123.0 and t.twist.angular.z == 0.0
              and stamp_ns(k.clock) == stamp
              and _six(tw6.twist) == _six(ac6.accel) == (1.0, 2.0, 3.0, 4.0, 5.0, 6.0))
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
