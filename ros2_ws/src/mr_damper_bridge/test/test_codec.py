# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""The CAN database and its end-to-end protection: CRC, counters, lengths, ids, ranges."""
import cantools
from mr_damper_bridge import codec as c
from mr_damper_bridge.slcan import frame_line, SlcanDevice
import pytest


@pytest.fixture(scope='module')
def k():
    return c.CanCodec()


def test_crc8_sae_j1850_check_value():
    # The catalogue check value of CRC-8/SAE-J1850 (poly 0x1D, init 0xFF, xorout 0xFF).
    assert c.crc8_j1850(b'123456789') == 0x4B
    assert c.crc8_j1850(b'') == 0x00


def test_shipped_dbc_has_the_frames_and_no_velocity_or_force(k):
    db = cantools.database.load_file(str(c.default_dbc_path()))
    names = {m.name for m in db.messages}
    assert {'DamperCommand', 'DamperStatus', 'CornerSensors'} <= names
    signals = {s.name for m in db.messages for s in m.signals}
    assert not any('veloc' in s.lower() or 'force' in s.lower() for s in signals)
    cmd = db.get_message_by_name('DamperCommand')
    assert cmd.get_signal_by_name('CurrentCmd').unit == 'mA'
    sensors = db.get_message_by_name('CornerSensors')
    for name in ('BodyAccel', 'WheelAccel', 'Stroke'):
        assert sensors.get_signal_by_name(name).length == 12  # a 12-bit converter


def test_round_trip_and_every_drop_reason(k):
    counts, counters = c.FrameCounts(), {}
    cid = k.ids[c.COMMAND]
    frames = [k.encode(c.COMMAND, {'Mode': 0, 'CurrentCmd': 750}, n) for n in range(3)]
    ok = k.check(cid, frames[0], counts, counters)
    assert ok == ('DamperCommand', {'CRC': frames[0][0], 'Counter': 0, 'Mode': 0,
                                    'CurrentCmd': 750})
    assert k.check(cid, frames[0], counts, counters) is None      # repeated counter
    assert counts.counter_repeated == 1
    assert k.check(cid, frames[2], counts, counters) is None      # 0 -> 2: skipped
    assert counts.counter_skipped == 1
    bad = bytearray(frames[1])
    bad[2] ^= 0x01                                                 # one bit flipped
    assert k.check(cid, bytes(bad), counts, counters) is None
    assert counts.crc_errors == 1
    assert k.check(cid, frames[2][:3], counts, counters) is None   # truncated
    assert counts.bad_length == 1
    assert k.check(0x7FF, frames[2], counts, counters) is None
    assert counts.unknown_id == 1
    # After the skip the receiver resynchronised on counter 2: 3 is accepted.
    assert k.check(cid, k.encode(c.COMMAND, {'CurrentCmd': 1}, 3), counts, counters)
    assert counts.dropped == 5 and counts.counter_errors == 2


def test_the_crc_covers_the_frame_id(k):
    # The same payload under another known id fails the CRC (E2E data id).
    data = k.encode(c.STATUS, {'CoilCurrent': 5}, 0)
    counts = c.FrameCounts()
    assert k.check(k.ids[c.SENSORS], data, counts, {}) is None
    assert counts.crc_errors == 1


def test_sensor_counts_out_of_range_are_dropped(k):
    counts, counters = c.FrameCounts(), {}
    sid = k.ids[c.SENSORS]
    good = {'BodyAccel': 2048, 'WheelAccel': 2048, 'Stroke': 2048}
    assert k.check(sid, k.encode(c.SENSORS, good, 0), counts, counters)
    assert k.physical(good) == pytest.approx((0.0, 0.0, 0.0), abs=1e-12)
    for n, (name, value) in enumerate((('BodyAccel', 4095), ('Stroke', 0)), start=1):
        assert k.check(sid, k.encode(c.SENSORS, {**good, name: value}, n), counts,
                       counters) is None
    assert counts.out_of_range == 2


def test_current_is_sent_in_whole_milliamperes():
    assert c.current_to_mA(0.0) == 0
    assert c.current_to_mA(0.4995) == 500
    assert c.current_to_mA(1.0) == 1000


def test_slcan_device_parses_frames_and_counts_garbage():
    dev = SlcanDevice()
    frames, reply = dev.feed(b'S6\rO\rV\r')
    assert frames == [] and reply == b'\r\rV1013\r' and dev.is_open and dev.bitrate == 500_000
    line = frame_line(0x110, bytes([1, 2, 3, 4]))
    assert line == b't110401020304\r'
    frames, _ = dev.feed(line[:5])          # split across reads
    frames2, _ = dev.feed(line[5:])
    assert frames == [] and frames2 == [(0x110, bytes([1, 2, 3, 4]))]
    _, reply = dev.feed(b't11040102\r')      # truncated: dlc 4, two bytes
    assert reply == b'\a' and dev.garbage == 1
    _, reply = dev.feed(b'\xff\xfegarbage\r')
    assert reply == b'\a' and dev.garbage == 2
    dev.feed(b'x' * 100)                     # no terminator at all
    assert dev.garbage == 3
    frames, _ = dev.feed(b'C\r' + line)      # closed: frames are refused
    assert frames == [] and not dev.is_open


def test_bulk_slcan_reader_returns_one_line_at_a_time_like_python_can():
    """Lines split anywhere across chunks come out whole, terminator included, in order."""
    import os
    import pty

    from mr_damper_bridge.slcan_host import BulkSlcanBus, take_line

    buffer = bytearray(b't1232AABB\rt12')
    assert take_line(buffer) == b't1232AABB\r' and buffer == bytearray(b't12')
    assert take_line(buffer) is None and buffer == bytearray(b't12')
    buffer += b'\a\rV1013\r'
    assert [take_line(buffer) for _ in range(3)] == [b't12\a', b'\r', b'V1013\r']
    assert take_line(buffer) is None and not buffer

    # Through a pseudo-terminal, as the bridge reads a USB adapter: the bus's own reader.
    host, device = pty.openpty()
    bus = BulkSlcanBus.__new__(BulkSlcanBus)  # the reader only: no adapter to open
    import serial
    bus.serialPortOrig = serial.serial_for_url(os.ttyname(device), timeout=0.001)
    bus._buffer = bytearray()
    try:
        os.write(host, b't1232AABBt45')  # a line cut short: nothing complete yet
        assert bus._read(0.05) is None
        os.write(host, b'6\r\x07t7891CC\r')  # the rest, then an error byte and another line
        assert bus._read(0.5) == 't1232AABBt456\r'
        assert bus._read(0.5) == '\a'
        assert bus._read(0.5) == 't7891CC\r'
        assert bus._read(0.05) is None
    finally:
        bus.serialPortOrig.close()
        os.close(host)
        os.close(device)


def test_bulk_slcan_reader_takes_whole_chunks_from_a_socket_url_and_sends_at_once():
    """socket:// (virtual_ecu --tcp): chunks, not bytes; Nagle off; a closed peer is an error."""
    import socket
    import time

    from mr_damper_bridge.slcan_host import _read_chunk, BulkSlcanBus, no_delay
    import serial

    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(('127.0.0.1', 0))
    server.listen(1)
    url = f'socket://127.0.0.1:{server.getsockname()[1]}'
    bus = BulkSlcanBus.__new__(BulkSlcanBus)  # the reader only: no adapter to open
    bus.serialPortOrig = serial.serial_for_url(url, timeout=0.01)
    bus._buffer = bytearray()
    peer, _ = server.accept()
    try:
        no_delay(bus.serialPortOrig)  # what BulkSlcanBus.__init__ does
        sock = bus.serialPortOrig._socket
        assert sock.getsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY) == 1
        peer.sendall(b't1232AABB\rt4561CC\rt78')
        time.sleep(0.05)
        chunk = _read_chunk(bus.serialPortOrig)  # in_waiting says 1 here; all 23 come
        assert chunk == b't1232AABB\rt4561CC\rt78'
        assert _read_chunk(bus.serialPortOrig) == b''  # nothing after the timeout
        bus._buffer += chunk
        peer.sendall(b'91DD\r')
        assert [bus._read(0.5) for _ in range(3)] == ['t1232AABB\r', 't4561CC\r', 't7891DD\r']
        peer.close()
        with pytest.raises(serial.SerialException, match='disconnected'):
            for _ in range(50):  # the close arrives at once on the loopback
                _read_chunk(bus.serialPortOrig)
    finally:
        bus.serialPortOrig.close()
        server.close()
