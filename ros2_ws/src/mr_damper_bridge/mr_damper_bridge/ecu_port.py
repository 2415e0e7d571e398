# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The virtual ECU's end of its serial line: a pseudo-terminal, a TCP port or a Unix socket.

One rule for the two socket lines (:class:`EcuPort`): one client at a time (a second
connection is accepted, closed at once and counted; the first keeps the line), and with
a secret the client must first answer an HMAC-SHA256 challenge (:mod:`.line_auth`).

pty
    Mode 0600: its owner's only, as udev gives an adapter a group.
TCP
    The loopback only (``socket://127.0.0.1:PORT``): every local user can connect, so
    the secret is what keeps the line its owner's.
Unix socket
    ``unix://PATH``: the socket file is created with mode 0600 (the umask is set around
    ``bind``, so it never exists with more), and the kernel lets only its owner connect.
    An existing path is never removed unless it is a socket that no one serves (a crashed
    ECU's); a regular file, a link or a served socket is refused (:func:`unix_path_problem`).
    The ECU removes its own socket file when it closes the line, and only if it is still
    the one it created.
"""
from __future__ import annotations

import errno
import os
import socket
import stat
import sys
import time
import tty

from .protocol_unix import MAX_PATH_BYTES, SCHEME

__all__ = ['EcuPort', 'unix_path_problem']


def _say(text: str) -> None:
    print(f'virtual_ecu: {text}', file=sys.stderr, flush=True)


def unix_path_problem(path: str) -> str | None:
    """Return why ``--unix PATH`` cannot be served (one line), or None."""
    if not path.startswith('/') or '\0' in path:
        return f'--unix {path!r}: the socket path must be absolute, without NUL'
    if len(os.fsencode(path)) > MAX_PATH_BYTES:
        return f'--unix {path}: a socket path has at most {MAX_PATH_BYTES} bytes'
    if not os.path.isdir(os.path.dirname(path)):
        return f'--unix {path}: no folder {os.path.dirname(path)!r}'
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        return None
    if not stat.S_ISSOCK(info.st_mode):
        return (f'--unix {path} exists and is not a socket: it is never removed; choose '
                'another path')
    if not _stale(path):
        return (f'--unix {path}: another process serves that socket (or it is not ours to '
                'connect to); choose another path')
    return None  # a crashed ECU's socket: replaced


def _stale(path: str) -> bool:
    """Say whether no process listens on the socket at ``path`` (connection refused)."""
    probe = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    probe.settimeout(1.0)
    try:
        probe.connect(path)
    except ConnectionRefusedError:
        return True
    except OSError:  # another user's socket (EACCES), a full backlog: not ours to remove
        return False
    finally:
        probe.close()
    return False


def _listen_unix(path: str) -> tuple[socket.socket, tuple[int, int]]:
    """Listen on a new socket file at ``path`` of mode 0600; return it and its (dev, inode)."""
    try:
        info = os.lstat(path)
    except FileNotFoundError:
        pass
    else:
        if stat.S_ISSOCK(info.st_mode):  # stale (unix_path_problem); bind replaces nothing
            os.unlink(path)
    server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
    old = os.umask(0o177)  # the file is born 0600: no moment with more
    try:
        server.bind(path)  # EADDRINUSE on any existing file: nothing is overwritten
    except OSError:
        server.close()
        raise
    finally:
        os.umask(old)
    info = os.lstat(path)
    return server, (info.st_dev, info.st_ino)


class EcuPort:
    """
    The ECU's end of the serial line: a pty master or one socket client at a time.

    Parameters
    ----------
    tcp_port : int
        > 0: listen on this port of the loopback.
    secret : bytes or None
        Socket lines: the shared secret a client must prove (:mod:`.line_auth`).
    unix_path : str
        Not empty: listen on a Unix socket at this path (mode 0600).

    """

    def __init__(self, tcp_port: int = 0, secret: bytes | None = None,
                 unix_path: str = '') -> None:
        self.server = None
        self.slave = -1
        self.fd = -1
        self.secret = secret
        self.refused = 0        # connections refused: another client has the line
        self.failed_auth = 0    # connections that did not answer the challenge
        self._nonce = b''       # the challenge of the client not yet authenticated
        self._awaiting = b''    # what that client must send next: b'H' (hello), b'A'
        self._auth_until = 0.0
        self._auth_buffer = b''
        self._unix: tuple[str, tuple[int, int]] | None = None
        if unix_path:
            self.server, identity = _listen_unix(unix_path)
            self._unix = (unix_path, identity)
            self.path = SCHEME + unix_path
        elif tcp_port:
            self.server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            self.server.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self.server.bind(('127.0.0.1', tcp_port))  # the loopback only
            self.path = f'socket://127.0.0.1:{tcp_port}'
        else:
            self.fd, self.slave = os.openpty()
            tty.setraw(self.slave)  # no echo even before the host configures the line
            os.fchmod(self.slave, 0o600)  # its owner's only, as udev gives an adapter a group
            os.set_blocking(self.fd, False)
            self.path = os.ttyname(self.slave)
        if self.server is not None:
            self.server.listen(1)
            self.server.setblocking(False)
        self.tx_dropped = 0

    def close(self) -> None:
        """Close the line; remove the Unix socket file if it is still the one created here."""
        if self._unix is not None:
            path, identity = self._unix
            self._unix = None
            try:
                info = os.lstat(path)
                if stat.S_ISSOCK(info.st_mode) and (info.st_dev, info.st_ino) == identity:
                    os.unlink(path)
            except OSError:
                pass  # gone already
        for fd in (self.fd, self.slave):
            if fd >= 0:
                os.close(fd)
        self.fd = self.slave = -1
        if self.server is not None:
            self.server.close()
            self.server = None

    def fds(self) -> list[int]:
        """Return the descriptors to wait on: the line's and the listener's."""
        return [f for f in (self.fd, self.server.fileno() if self.server else -1) if f >= 0]

    @property
    def authenticated(self) -> bool:
        """Say whether a client holds the line and has answered the challenge (if any)."""
        return self.fd >= 0 and not self._awaiting

    def _accept(self) -> None:
        from .line_auth import HANDSHAKE_S
        conn, _ = self.server.accept()
        if self.fd >= 0:  # the line is taken: the first client keeps it
            self.refused += 1
            conn.close()
            _say('refused a second client (the line is in use)')
            return
        conn.setblocking(False)
        if conn.family == socket.AF_INET:
            # each frame line goes out at once, as on a serial line (no Nagle batching)
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        self.fd = conn.detach()
        if self.secret is not None:
            self._awaiting = b'H'
            self._auth_until = time.monotonic() + HANDSHAKE_S
            self._auth_buffer = b''

    def _drop_client(self) -> None:
        os.close(self.fd)
        self.fd = -1
        self._nonce = self._awaiting = b''

    def check_handshake(self) -> None:
        """Close a client that has not answered the challenge in time."""
        if self._awaiting and time.monotonic() > self._auth_until:
            self.failed_auth += 1
            _say('a client did not answer the challenge in time; closed')
            self._drop_client()

    def read(self, ready: list[int]) -> bytes:
        """Return the slcan bytes that came (b'' for a connection or handshake event)."""
        if self.server is not None and self.server.fileno() in ready:
            self._accept()
            return b''
        if self.fd < 0 or self.fd not in ready:
            return b''
        try:
            data = os.read(self.fd, 4096)
        except BlockingIOError:
            return b''
        except OSError:
            data = b''
        if not data and self.server is not None:  # the client went away
            self._drop_client()
            return b''
        if self._awaiting:
            return self._handshake(data)
        return data

    def _handshake(self, data: bytes) -> bytes:
        """Take the client's hello, send the nonce, check the answer (:mod:`.line_auth`)."""
        from .line_auth import check_answer, HELLO, nonce_line
        self._auth_buffer += data
        while self._awaiting:
            if b'\r' not in self._auth_buffer:
                if len(self._auth_buffer) <= 256:
                    return b''
                self._auth_buffer = b'x\r'  # no handshake line is that long: fails below
            line, _, self._auth_buffer = self._auth_buffer.partition(b'\r')
            if self._awaiting == b'H' and line == HELLO:
                self._nonce, challenge = nonce_line()
                os.write(self.fd, challenge)
                self._awaiting = b'A'
            elif self._awaiting == b'A' and check_answer(self.secret, self._nonce, line):
                self._awaiting = self._nonce = b''
            else:
                self.failed_auth += 1
                _say('a client gave a wrong answer to the challenge; closed')
                self._drop_client()
                return b''
        rest, self._auth_buffer = self._auth_buffer, b''
        return rest

    def write(self, data: bytes) -> None:
        """Send ``data`` to the client; dropped and counted if nobody reads."""
        if self.fd < 0 or not data or self._awaiting:
            return
        try:
            os.write(self.fd, data)
        except BlockingIOError:
            self.tx_dropped += 1  # nobody reads: drop, as an adapter's full buffer does
        except OSError as exc:
            if exc.errno in (errno.EIO, errno.EPIPE, errno.ECONNRESET):
                self.tx_dropped += 1
            else:
                raise
