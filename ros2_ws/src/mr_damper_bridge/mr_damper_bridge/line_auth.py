# Copyright 2026 mrsus maintainers
# SPDX-License-Identifier: Apache-2.0
"""
The optional shared-secret handshake of the virtual ECU's TCP line (HMAC-SHA256).

The host's first line, before any slcan command, is ``H`` (hello: a serial port
discards what came before it opened); the ECU answers ``N<32 hex digits>`` (a fresh
random nonce), the host ``A<64 hex digits>``: HMAC-SHA256 of the nonce under the
secret (every line ends in a carriage return). A wrong or missing answer
within :data:`HANDSHAKE_S` closes the connection. It proves the host knows the
secret, so another local user cannot take the line; it does not encrypt the frames,
and the frames' CRC stays integrity, not authenticity (a real CAN bus is protected by
its gateway and SecOC-style MACs; see the package README). The secret lives in a file
readable by its owner only.
"""
from __future__ import annotations

import hashlib
import hmac
import os
from pathlib import Path
import secrets
import stat

__all__ = ['read_secret', 'nonce_line', 'answer_line', 'check_answer', 'HANDSHAKE_S',
           'HELLO']

#: Time the host has for the whole handshake (s).
HANDSHAKE_S = 2.0
#: The host's first line.
HELLO = b'H'
_MAX_SECRET_BYTES = 4096


def read_secret(path: str | Path) -> bytes:
    """
    Return the secret in ``path``, or raise ValueError (one line) saying why not.

    The file must be a regular file of 16 to 4096 bytes that no one but its owner may
    read or write (mode 0600 or stricter), as ssh asks of a private key.
    """
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK)
    except OSError as exc:
        raise ValueError(f'secret file {str(path)!r}: {exc.strerror}') from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ValueError(f'secret file {str(path)!r} is not a regular file')
        if info.st_mode & 0o077:
            raise ValueError(f'secret file {str(path)!r} is readable by others (mode '
                             f'{stat.S_IMODE(info.st_mode):o}): chmod 600 it')
        data = os.read(fd, _MAX_SECRET_BYTES + 1).strip()
    finally:
        os.close(fd)
    if not 16 <= len(data) <= _MAX_SECRET_BYTES:
        raise ValueError(f'secret file {str(path)!r} must hold 16 to {_MAX_SECRET_BYTES} '
                         f'bytes, has {len(data)} (e.g. head -c 32 /dev/urandom | base64)')
    return data


def nonce_line() -> tuple[bytes, bytes]:
    """Return (nonce, the line the ECU sends)."""
    nonce = secrets.token_hex(16).encode()
    return nonce, b'N' + nonce + b'\r'


def answer_line(secret: bytes, nonce: bytes) -> bytes:
    """Return the host's answer line to ``nonce``."""
    return b'A' + hmac.new(secret, nonce, hashlib.sha256).hexdigest().encode() + b'\r'


def check_answer(secret: bytes, nonce: bytes, line: bytes) -> bool:
    """Return whether ``line`` (with or without its carriage return) answers ``nonce``."""
    return hmac.compare_digest(line.rstrip(b'\r'), answer_line(secret, nonce).rstrip(b'\r'))
