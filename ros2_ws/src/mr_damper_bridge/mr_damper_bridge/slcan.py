# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
r"""
The serial-line CAN protocol (Lawicel slcan), device side, free of ROS.

What a USB CAN adapter running slcan firmware does with the bytes a host
writes: commands end with ``\r``; ``O`` opens the channel, ``C`` closes it,
``S0``..``S8`` set the bitrate, ``V``/``v``/``N`` ask for versions and the
serial number, ``t<id:3><dlc:1><data>`` (``T<id:8>...``) sends a standard
(extended) frame. The adapter answers ``\r`` (OK) or ``\a`` (error).
:class:`SlcanDevice` parses a byte stream into those items, counts what it
cannot parse (garbage, truncated lines) and never raises on bad input.
"""
from __future__ import annotations

from dataclasses import dataclass

__all__ = ['SlcanDevice', 'frame_line', 'OK', 'ERROR', 'MAX_LINE']

OK, ERROR = b'\r', b'\a'
#: Longest line kept before it is discarded as garbage (an extended frame is 27 bytes).
MAX_LINE = 64
_BITRATES = {str(i): r for i, r in enumerate(
    (10_000, 20_000, 50_000, 100_000, 125_000, 250_000, 500_000, 800_000, 1_000_000))}


def frame_line(frame_id: int, data: bytes, extended: bool = False) -> bytes:
    r"""Format the slcan line of one frame, ``\r`` included."""
    head = f'T{frame_id:08X}' if extended else f't{frame_id:03X}'
    return (head + f'{len(data):d}' + bytes(data).hex().upper() + '\r').encode('ascii')


@dataclass
class SlcanDevice:
    """State of the adapter side: open or not, bitrate, parse counters."""

    version: bytes = b'V1013\r'
    serial: bytes = b'NMRSU\r'
    is_open: bool = False
    bitrate: int = 500_000
    garbage: int = 0
    lines: int = 0

    def __post_init__(self) -> None:
        self._buffer = bytearray()

    def feed(self, data: bytes) -> tuple[list[tuple[int, bytes]], bytes]:
        """Parse host bytes: (frames received [(id, data)], reply bytes to write back)."""
        frames: list[tuple[int, bytes]] = []
        reply = bytearray()
        buf = self._buffer
        buf.extend(data)
        while True:
            end = buf.find(b'\r')
            if end < 0:
                if len(buf) > MAX_LINE:  # no terminator in sight: garbage
                    self.garbage += 1
                    buf.clear()
                break
            line = bytes(buf[:end])
            del buf[:end + 1]
            self.lines += 1
            frame, answer = self._line(line)
            if frame is not None:
                frames.append(frame)
            reply += answer
        return frames, bytes(reply)

    def _line(self, line: bytes) -> tuple[tuple[int, bytes] | None, bytes]:
        try:
            text = line.decode('ascii')
        except UnicodeDecodeError:
            self.garbage += 1
            return None, ERROR
        if not text:
            return None, OK
        head = text[0]
        if head == 'O' or head == 'L':
            self.is_open = True
            return None, OK
        if head == 'C':
            self.is_open = False
            return None, OK
        if head == 'S' and text[1:] in _BITRATES:
            self.bitrate = _BITRATES[text[1:]]
            return None, OK
        if head in 'Vv':
            return None, self.version
        if head == 'N':
            return None, self.serial
        if head in 'tT':
            width = 3 if head == 't' else 8
            try:
                frame_id = int(text[1:1 + width], 16)
                dlc = int(text[1 + width], 16)
                payload = bytes.fromhex(text[2 + width:])
            except (ValueError, IndexError):
                self.garbage += 1
                return None, ERROR
            if len(text[1:1 + width]) != width or dlc > 8 or len(payload) != dlc:
                self.garbage += 1  # a truncated or padded line
                return None, ERROR
            if not self.is_open:
                return None, ERROR
            return (frame_id, payload), b''
        self.garbage += 1
        return None, ERROR
