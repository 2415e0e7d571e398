# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
pyserial's ``unix://PATH`` URL: a serial line over a Unix stream socket (``virtual_ecu --unix``).

pyserial opens a URL ``scheme://...`` with the module ``protocol_<scheme>`` of a package
listed in ``serial.protocol_handler_packages``; :func:`register` lists this package once
(:mod:`.slcan_host` calls it when the bus is opened), so python-can's slcan interface
opens channel ``unix:///run/user/1000/ecu.sock`` as it opens ``socket://HOST:PORT``.
:class:`Serial` is pyserial's ``socket://`` port with the connection made on an
``AF_UNIX`` socket: reading, writing and closing are pyserial's own. Who may connect is
the socket file's permission (the ECU creates it with mode 0600, in a folder of its
owner's), checked by the kernel: no port of the loopback is open to every local user.
"""
from __future__ import annotations

import socket

import serial
from serial.serialutil import SerialException
from serial.urlhandler import protocol_socket

__all__ = ['Serial', 'register', 'socket_path', 'SCHEME', 'MAX_PATH_BYTES']

SCHEME = 'unix://'
#: The longest socket path the kernel takes (``sun_path`` is 108 bytes with its NUL).
MAX_PATH_BYTES = 107


def socket_path(url: str) -> str:
    """Return the path of a ``unix://PATH`` URL, or raise ValueError (one line) why not."""
    if not url.startswith(SCHEME):
        raise ValueError(f'{url!r} is no {SCHEME}PATH URL')
    path = url[len(SCHEME):]
    if not path.startswith('/'):
        raise ValueError(f'{url!r}: the socket path must be absolute ({SCHEME}/path/ecu.sock)')
    if len(path.encode()) > MAX_PATH_BYTES:
        raise ValueError(f'{url!r}: a socket path has at most {MAX_PATH_BYTES} bytes')
    return path


def register() -> None:
    """Let pyserial (and so python-can's slcan) open ``unix://`` URLs; once, idempotent."""
    if __package__ not in serial.protocol_handler_packages:
        serial.protocol_handler_packages.append(__package__)


class Serial(protocol_socket.Serial):
    """pyserial's socket port, connected to a Unix stream socket (see the module)."""

    def open(self) -> None:  # noqa: A003 - pyserial's method name
        """Connect to the socket of the URL; SerialException (one line) if that fails."""
        self.logger = None
        if self._port is None:
            raise SerialException('Port must be configured before it can be used.')
        if self.is_open:
            raise SerialException('Port is already open.')
        try:
            path = socket_path(self.portstr)
        except ValueError as exc:
            raise SerialException(str(exc)) from None
        sock = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        sock.settimeout(protocol_socket.POLL_TIMEOUT)
        try:
            sock.connect(path)
        except OSError as exc:
            sock.close()
            raise SerialException(f'Could not open port {self.portstr}: '
                                  f'{exc.strerror or exc}') from None
        sock.setblocking(False)  # pyserial's socket port reads with select
        self._socket = sock
        self._reconfigure_port()
        self.is_open = True
        if not self._dsrdtr:
            self._update_dtr_state()
        if not self._rtscts:
            self._update_rts_state()
        self.reset_input_buffer()
        self.reset_output_buffer()

    def from_url(self, url: str) -> str:
        """Return the socket path of ``url``."""
        try:
            return socket_path(url)
        except ValueError as exc:
            raise SerialException(str(exc)) from None
