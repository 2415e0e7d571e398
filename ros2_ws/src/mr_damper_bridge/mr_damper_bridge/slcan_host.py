# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
r"""
The host side of slcan: python-can's ``slcan`` bus with a reader that takes whole chunks.

python-can 4.6.1's :class:`can.interfaces.slcan.slcanBus` reads the serial line one byte
per ``read(1)`` call (each a ``select`` and a ``read`` system call): about 50 system calls
per 26-byte frame line, several frames per millisecond at 1 kHz. :class:`BulkSlcanBus` is
that bus with :meth:`_read` replaced: it reads everything the port holds in one call
(``read(in_waiting)``, at least one byte), keeps the rest of a chunk for the next call and
returns one line (``\r`` or ``\a`` included) at a time, as the original does. On
pyserial's ``socket://`` port (a networked serial server, ``virtual_ecu --tcp``) it asks the
socket itself for what it holds and turns Nagle's algorithm off (:func:`no_delay`).
Everything else (opening, the version request, bitrate, writing, frame parsing) is
python-can's own, so it talks to any slcan adapter the original talks to.
"""
from __future__ import annotations

import select
import socket
from typing import Optional

from can.interfaces.slcan import slcanBus
import serial

__all__ = ['BulkSlcanBus', 'take_line', 'no_delay']

_TERMINATORS = (0x0D, 0x07)  # \r (OK, end of a line), \a (error)


def take_line(buffer: bytearray) -> Optional[bytes]:
    r"""
    Remove and return the first complete line of ``buffer`` (terminator included).

    None when no ``\r`` or ``\a`` is in it yet (the bytes stay for the next chunk).
    """
    ends = [i for i in (buffer.find(b'\r'), buffer.find(b'\a')) if i >= 0]
    if not ends:
        return None
    end = min(ends) + 1
    line = bytes(buffer[:end])
    del buffer[:end]
    return line


class BulkSlcanBus(slcanBus):
    """python-can's slcan bus, reading the serial line in chunks (see the module)."""

    def __init__(self, *args, secret: bytes | None = None, **kwargs) -> None:
        # Set before python-can's constructor: its first slcan command answers the nonce.
        self._secret = secret
        self._pending = b''
        super().__init__(*args, **kwargs)
        self._buffer.extend(self._pending)
        no_delay(self.serialPortOrig)

    def _write(self, string: str) -> None:
        if self._secret is not None:
            secret, self._secret = self._secret, None
            self._authenticate(secret)
        super()._write(string)

    def _authenticate(self, secret: bytes) -> None:
        """Answer the ECU's nonce (:mod:`.line_auth`) before the first slcan command."""
        from .line_auth import answer_line, HANDSHAKE_S, HELLO
        port = self.serialPortOrig
        port.write(HELLO + b'\r')
        port.flush()
        deadline = serial.Timeout(HANDSHAKE_S)
        data = b''
        while b'\r' not in data:
            chunk = _read_chunk(port)
            data += chunk
            if not chunk and deadline.expired():
                raise serial.SerialException(
                    f'no handshake nonce from the ECU within {HANDSHAKE_S:g} s (is it '
                    'started with --secret-file?)')
        line, _, rest = data.partition(b'\r')
        if not (line.startswith(b'N') and len(line) == 33):
            raise serial.SerialException('the ECU sent no handshake nonce (is it started '
                                         'with --secret-file?)')
        self._pending = rest  # frames after the nonce: read once the bus is built
        port.write(answer_line(secret, line[1:]))
        port.flush()

    def _read(self, timeout: Optional[float]) -> Optional[str]:
        from can.exceptions import error_check
        deadline = serial.Timeout(timeout)
        with error_check('Could not read from serial device'):
            while True:
                line = take_line(self._buffer)
                if line is not None:
                    return line.decode()  # a non-ASCII byte raises, as python-can's does
                port = self.serialPortOrig
                chunk = _read_chunk(port)
                if chunk:
                    self._buffer.extend(chunk)
                    continue
                if deadline.expired():
                    return None


def _read_chunk(port) -> bytes:
    """
    Read what the port holds, at least one byte or nothing after the port's timeout.

    On a serial port ``read(in_waiting)``. On pyserial's ``socket://`` port ``in_waiting``
    is 0 or 1 (a ``select``), so that would read one byte per three system calls; there the
    socket (non-blocking, pyserial's own) is asked for all it has once it is readable.
    """
    sock = getattr(port, '_socket', None)
    if not isinstance(sock, socket.socket):
        return port.read(max(1, port.in_waiting))  # waits the port's timeout for 1
    timeout = port.timeout
    ready, _, _ = select.select([sock], [], [], timeout)
    if not ready:
        return b''
    try:
        chunk = sock.recv(4096)
    except BlockingIOError:
        return b''
    except OSError as exc:
        raise serial.SerialException(f'read failed: {exc}') from None
    if not chunk:  # the peer closed the connection (pyserial says the same)
        raise serial.SerialException('socket disconnected')
    return chunk


def no_delay(port) -> None:
    """
    Send each slcan line at once on pyserial's ``socket://`` port (it leaves Nagle on).

    With Nagle's algorithm a 6-byte command line waits for the ACK of the one before (up to
    the peer's delayed-ACK time, 40 ms on Linux): measured here at 1 kHz, 72 % stale
    commands with Nagle on and the byte-wise read of :func:`_read_chunk`'s socket case,
    45 % with only Nagle off. A serial port has no such thing; nothing to do there.
    """
    sock = getattr(port, '_socket', None)
    if isinstance(sock, socket.socket) and sock.family in (socket.AF_INET, socket.AF_INET6):
        sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
