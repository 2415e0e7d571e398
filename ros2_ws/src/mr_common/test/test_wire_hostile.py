# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""Whatever bytes arrive, a decoder returns a message's fields or raises MalformedMessage."""
import struct

from geometry_msgs.msg import Vector3Stamped
from hypothesis import given, settings
from hypothesis import strategies as st
from mr_common import wire
import pytest
from rclpy.serialization import serialize_message

DECODERS = (wire.decode_vector3_stamped, wire.decode_twist_linear_z,
            wire.decode_wrench_force_z, wire.decode_clock)


def _valid() -> bytes:
    msg = Vector3Stamped()
    msg.header.frame_id = 'body'
    msg.vector.x, msg.vector.y, msg.vector.z = 0.1, 0.2, 0.3
    return serialize_message(msg)


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=256))
def test_arbitrary_bytes_never_raise_anything_but_malformed(data):
    for decode in DECODERS:
        try:
            decode(data)
        except wire.MalformedMessage:
            pass


@settings(max_examples=200, deadline=None)
@given(st.integers(0, 200), st.binary(min_size=0, max_size=8))
def test_truncated_and_extended_real_messages(cut, tail):
    data = _valid()
    for piece in (data[:cut], data + tail):
        try:
            stamp, x, y, z = wire.decode_vector3_stamped(piece)
        except wire.MalformedMessage:
            continue
        assert isinstance(stamp, int)


def test_structured_but_wrong_cdr_is_malformed():
    huge_string = b'\x00\x01\x00\x00' + struct.pack('<iII', 1, 2, 0xFFFFFFFF) + b'abc'
    for data in (b'', b'\x00', huge_string, _valid()[:17]):
        with pytest.raises(wire.MalformedMessage):
            wire.decode_vector3_stamped(data)


def test_guarded_drops_malformed_and_keeps_other_errors():
    seen = []

    def callback(data):
        if data == b'bug':
            raise KeyError('a programming error must still surface')
        wire.decode_vector3_stamped(data)

    receive = wire.guarded(callback, seen.append)
    receive(b'garbage')
    assert len(seen) == 1 and isinstance(seen[0], wire.MalformedMessage)
    with pytest.raises(KeyError):
        receive(b'bug')
